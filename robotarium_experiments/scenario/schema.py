"""The scenario schema: pydantic models of every section, with their defaults.

Every field has a default, so an empty file is the paper's experiment with the speeds as
printed. The models are strict: no string is coerced to a number, no number to a bool, floats
must be finite, unknown fields are refused. Cross-field checks raise `FieldProblems`, one
message per problem at its own path.
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

from coverage_policies.domain import PAPER_RESOLUTION
from coverage_policies.policies import PAPER_SPEED_RATIOS, PAPER_TOP_SPEED
from coverage_policies.runs import (
    DEFAULT_MAX_STEPS,
    DEFAULT_TOLERANCE,
    INITIAL_HEIGHT,
    INITIAL_SPACING,
    INITIAL_WIDTH,
)
from robotarium_experiments.errors import Location, raise_problems
from robotarium_sim.constants import ARENA, MAX_LINEAR_VELOCITY, TIME_STEP

#: The policies a scenario may name (tests keep it in step with `POLICIES`).
PolicyName = Literal["lloyd", "temporal", "power"]

#: Backends that run the emulated testbed (robot bodies, barrier certificate, safety checks).
TESTBED_BACKENDS: tuple[str, ...] = ("pybullet", "kinematic")

PosFloat = Annotated[float, Field(gt=0)]
NonNegFloat = Annotated[float, Field(ge=0)]
PosInt = Annotated[int, Field(ge=1)]
NonNegInt = Annotated[int, Field(ge=0)]
Pair = Annotated[list[float], Field(min_length=2, max_length=2)]
Matrix2 = Annotated[list[Pair], Field(min_length=2, max_length=2)]
Pose = Annotated[list[float], Field(min_length=3, max_length=3)]

#: Names of scenarios and sweeps (they name directories): letters, digits, ``._-``.
NAME_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9._-]*$"


def repeated(field: str, values: list[Any]) -> list[tuple[Location, str]]:
    """A problem at ``(field, i)`` for each value listed again at index ``i``."""
    return [
        ((field, i), f"{value!r} is listed twice")
        for i, value in enumerate(values)
        if value in values[:i]
    ]


class StrictModel(BaseModel):
    """A closed, strict, finite model: the base of the scenario and sweep schemas."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class InitialSpec(StrictModel):
    """Initial poses: an explicit list, or a seeded lattice generator."""

    poses: list[Pose] | None = None
    spacing: PosFloat = INITIAL_SPACING
    width: PosFloat = INITIAL_WIDTH
    height: PosFloat = INITIAL_HEIGHT
    seed: NonNegInt | None = None


class RobotsSpec(StrictModel):
    """The team: how many, their maximum speeds and gains, where they start."""

    count: PosInt | None = None
    speed_ratios: Annotated[list[PosFloat], Field(min_length=1)] | None = None
    speeds: Annotated[list[PosFloat], Field(min_length=1)] | None = None
    top_speed: PosFloat = PAPER_TOP_SPEED
    speed_scale: PosFloat = 1.0
    gains: Annotated[list[PosFloat], Field(min_length=1)] | None = None
    initial: InitialSpec = Field(default_factory=InitialSpec)

    @model_validator(mode="after")
    def _check(self) -> RobotsSpec:
        problems: list[tuple[Location, str]] = []
        if self.speeds is not None and self.speed_ratios is not None:
            problems.append((("speeds",), "give speeds or speed_ratios, not both"))
        poses = self.initial.poses
        if poses is not None and self.count is not None and len(poses) != self.count:
            problems.append(
                (
                    ("initial", "poses"),
                    f"has {len(poses)} poses but count is {self.count}",
                )
            )
        raise_problems(problems)
        return self

    @property
    def number(self) -> int:
        """The robot count: ``count``, else the number of explicit poses, of speeds, of speed
        ratios, else the paper's 10."""
        if self.count is not None:
            return self.count
        if self.initial.poses is not None:
            return len(self.initial.poses)
        if self.speeds is not None:
            return len(self.speeds)
        if self.speed_ratios is not None:
            return len(self.speed_ratios)
        return len(PAPER_SPEED_RATIOS)


class DomainSpec(StrictModel):
    """An axis-aligned rectangle, metres."""

    xmin: float = ARENA[0]
    xmax: float = ARENA[1]
    ymin: float = ARENA[2]
    ymax: float = ARENA[3]

    @model_validator(mode="after")
    def _check(self) -> DomainSpec:
        problems: list[tuple[Location, str]] = []
        if not self.xmin < self.xmax:
            problems.append((("xmax",), f"must be > xmin = {self.xmin}, got {self.xmax}"))
        if not self.ymin < self.ymax:
            problems.append((("ymax",), f"must be > ymin = {self.ymin}, got {self.ymax}"))
        raise_problems(problems)
        return self

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.xmax, self.ymin, self.ymax)


class DensitySpec(StrictModel):
    """phi: the paper's (23), a Gaussian mixture, or uniform."""

    kind: Literal["paper", "gaussian_mixture", "uniform"] = "paper"
    #: kind ``paper`` only: Sigma = 0.3 I read as a covariance (as printed; the default) or
    #: as a standard deviation of 0.3 m (DESIGN.md 4(d)).
    sigma_reading: Literal["covariance", "standard_deviation"] | None = None
    weights: Annotated[list[NonNegFloat], Field(min_length=1)] | None = None
    means: list[Pair] | None = None
    covariances: list[Matrix2] | None = None

    @property
    def reading(self) -> str | None:
        """The Sigma reading of a ``paper`` density (None for other kinds)."""
        if self.kind != "paper":
            return None
        return self.sigma_reading or "covariance"

    @model_validator(mode="after")
    def _check(self) -> DensitySpec:
        problems: list[tuple[Location, str]] = []
        if self.kind != "paper" and self.sigma_reading is not None:
            problems.append((("sigma_reading",), f"only for kind 'paper', not {self.kind!r}"))
        params = ("weights", "means", "covariances")
        if self.kind != "gaussian_mixture":
            for name in params:
                if getattr(self, name) is not None:
                    problems.append(
                        ((name,), f"only for kind 'gaussian_mixture', not {self.kind!r}")
                    )
            raise_problems(problems)
            return self
        for name in params:
            if getattr(self, name) is None:
                problems.append(((name,), "required when kind is 'gaussian_mixture'"))
        raise_problems(problems)
        assert self.weights is not None and self.means is not None
        assert self.covariances is not None
        k = len(self.weights)
        if not sum(self.weights) > 0:
            problems.append((("weights",), "must not all be 0"))
        for name in ("means", "covariances"):
            got = len(getattr(self, name))
            if got != k:
                problems.append(((name,), f"has {got} entries but weights has {k}"))
        for i, cov in enumerate(self.covariances):
            (a, b), (c, d) = cov
            if abs(b - c) > 1e-12 * max(abs(a), abs(b), abs(c), abs(d)):
                problems.append((("covariances", i), f"must be symmetric, got {cov}"))
            elif not (a > 0 and a * d - b * c > 0):
                problems.append((("covariances", i), f"must be positive definite, got {cov}"))
        raise_problems(problems)
        return self


class PartitionSpec(StrictModel):
    """How cells and their moments are computed."""

    method: Literal["grid", "exact"] = "grid"
    resolution: Annotated[list[PosInt], Field(min_length=2, max_length=2)] = Field(
        default_factory=lambda: list(PAPER_RESOLUTION)
    )


class PoliciesSpec(StrictModel):
    """The controllers compared, and their shared settings."""

    names: Annotated[list[PolicyName], Field(min_length=1)] = Field(
        default_factory=lambda: ["lloyd", "temporal", "power"]
    )
    saturate: bool = True
    power_weights: Literal["speed", "scaled", "explicit"] = "speed"
    power_weight_max: PosFloat | None = None
    power_weight_values: Annotated[list[PosFloat], Field(min_length=1)] | None = None

    @model_validator(mode="after")
    def _check(self) -> PoliciesSpec:
        problems: list[tuple[Location, str]] = []
        problems += repeated("names", self.names)
        explicit = self.power_weights == "explicit"
        if explicit and self.power_weight_values is None:
            problems.append((("power_weight_values",), "required when power_weights is 'explicit'"))
        if not explicit and self.power_weight_values is not None:
            problems.append((("power_weight_values",), "only when power_weights is 'explicit'"))
        if self.power_weight_max is not None and self.power_weights != "scaled":
            problems.append((("power_weight_max",), "only when power_weights is 'scaled'"))
        raise_problems(problems)
        return self


class BackendSpec(StrictModel):
    """Where the policies run: the PyBullet testbed, its exact-unicycle twin, or the paper's
    ideal single integrator."""

    kind: Literal["pybullet", "kinematic", "ideal"] = "pybullet"
    policy_point: Literal["centre", "projected"] = "centre"
    angular_velocity_limit: PosFloat = math.pi
    substeps: PosInt | None = None
    solver_iterations: PosInt | None = None

    @model_validator(mode="after")
    def _check(self) -> BackendSpec:
        problems: list[tuple[Location, str]] = []
        for name in ("substeps", "solver_iterations"):
            if getattr(self, name) is not None and self.kind != "pybullet":
                problems.append(((name,), f"only for kind 'pybullet', not {self.kind!r}"))
        raise_problems(problems)
        return self


#: Barrier gains when ``barrier.gain`` is omitted: the cubic SI certificate's and the linear
#: body-safe certificate's (1/s).
DEFAULT_BARRIER_GAINS = {"si_with_boundary": 100.0, "body_safe": 5.0}


class BarrierSpec(StrictModel):
    """The barrier certificate of testbed runs (the ideal backend has none).

    ``si_with_boundary``: rps' single-integrator certificate with walls at the projected
    points, the SI-to-unicycle mapping, then the commands scaled to the wheel limit.
    ``body_safe``: the mapping, then ``create_body_safe_unicycle_certificate`` (bodies, the
    testbed's collision rule, walls and the wheel limits in one QP; no scaling after it).
    """

    kind: Literal["si_with_boundary", "body_safe"] = "si_with_boundary"
    gain: PosFloat | None = None
    safety_radius: PosFloat = 0.17
    magnitude_limit: PosFloat = MAX_LINEAR_VELOCITY
    projection_distance: PosFloat = 0.05
    boundary: DomainSpec | None = None
    recovery_speed: PosFloat = 0.05
    safety_margin: NonNegFloat = 0.005
    liveness: bool = True

    @property
    def resolved_gain(self) -> float:
        """``gain``, or the kind's default when omitted."""
        return DEFAULT_BARRIER_GAINS[self.kind] if self.gain is None else self.gain

    @property
    def body_safe_keywords(self) -> dict[str, Any]:
        """Keywords of ``create_body_safe_unicycle_certificate`` beyond the gain and boundary
        (whatever ``kind`` is: the response runs' certificate reads them too)."""
        return {
            "recovery_speed": self.recovery_speed,
            "safety_margin": self.safety_margin,
            "liveness": self.liveness,
        }

    def body_safe_options(self) -> dict[str, Any] | None:
        """:attr:`body_safe_keywords` for kind ``body_safe``, None for the SI kind."""
        return self.body_safe_keywords if self.kind == "body_safe" else None

    @model_validator(mode="after")
    def _check(self) -> BarrierSpec:
        problems: list[tuple[Location, str]] = []
        # safety_radius and magnitude_limit are not read by kind 'body_safe' (its distance
        # comes from the body and the collision rule, its speed limit from the wheels), nor
        # recovery_speed, safety_margin and liveness by the SI kind; all stay in the schema so
        # that a dumped scenario validates again.
        if self.kind == "body_safe" and self.gain is not None and self.gain * TIME_STEP >= 1.0:
            problems.append(
                (
                    ("gain",),
                    f"kind 'body_safe' needs gain * {TIME_STEP} s < 1 (a linear class-K gain "
                    f"in 1/s, default 5), got {self.gain:g}",
                )
            )
        raise_problems(problems)
        return self


class StopSpec(StrictModel):
    """When a policy's run ends."""

    tolerance: PosFloat = DEFAULT_TOLERANCE
    max_steps: PosInt = DEFAULT_MAX_STEPS


class TargetsSpec(StrictModel):
    """The targets the final formations are scored on."""

    counts: list[PosInt] = Field(default_factory=lambda: [1000, 10_000, 100_000])
    sets_of_100: NonNegInt = 3
    seed: NonNegInt | None = None
    #: The density the targets (and response events) are drawn from; null: the policies'
    #: ``density``. The paper's mixed reading: controllers on (23) as printed, targets drawn
    #: with a standard deviation of 0.3 m.
    density: DensitySpec | None = None

    @model_validator(mode="after")
    def _check(self) -> TargetsSpec:
        problems: list[tuple[Location, str]] = []
        problems += repeated("counts", self.counts)
        if not self.counts and not self.sets_of_100:
            problems.append((("counts",), "no targets: give counts or sets_of_100 > 0"))
        raise_problems(problems)
        return self


#: Response run modes: events one at a time, or a Poisson stream.
ResponseMode = Literal["single", "stream"]


class ResponseSpec(StrictModel):
    """Response runs from each final formation: events serviced on the testbed (issue 6)."""

    modes: Annotated[list[ResponseMode], Field(min_length=1)] = Field(
        default_factory=lambda: ["single"]
    )
    events: PosInt = 200
    stream_events: PosInt = 100
    rate: PosFloat | None = None
    rule: Literal["owner", "fastest"] = "owner"
    capture_radius: PosFloat = 0.05
    dwell: NonNegFloat = 1.0
    wall_margin: NonNegFloat = 0.1
    backend: Literal["pybullet", "kinematic"] = "pybullet"
    #: The responders drive through this unicycle certificate: ``body_safe`` (bodies, wheel
    #: limits as constraints; measured better on paper_response.yaml, README) or rps 1.x's
    #: ``unicycle_with_boundary`` (projected points, then scaled to the wheel limit).
    certificate: Literal["body_safe", "unicycle_with_boundary"] = "body_safe"
    seed: NonNegInt | None = None
    max_time: PosFloat | None = None

    @model_validator(mode="after")
    def _check(self) -> ResponseSpec:
        problems: list[tuple[Location, str]] = []
        problems += repeated("modes", self.modes)
        if "stream" in self.modes and self.rate is None:
            problems.append((("rate",), "required when modes contains 'stream'"))
        raise_problems(problems)
        return self


class OutputsSpec(StrictModel):
    """What a run writes besides results.json, scenario.yaml, provenance.json, tables."""

    figures: bool = True
    video: bool = False
    trajectories: bool = True
    cost_history_points: PosInt = 1000
    video_policy: PolicyName | list[PolicyName] | None = None
    video_compare: bool = True
    video_every: PosInt = 5
    video_fps: PosInt = 30
    camera_renderer: Literal["auto", "osmesa", "egl", "tiny"] = "auto"


class Scenario(StrictModel):
    """A scenario file."""

    name: Annotated[str, Field(pattern=NAME_PATTERN, max_length=100)] | None = None
    description: str = ""
    seed: NonNegInt = 0
    robots: RobotsSpec = Field(default_factory=RobotsSpec)
    domain: DomainSpec = Field(default_factory=DomainSpec)
    density: DensitySpec = Field(default_factory=DensitySpec)
    partition: PartitionSpec = Field(default_factory=PartitionSpec)
    policies: PoliciesSpec = Field(default_factory=PoliciesSpec)
    backend: BackendSpec = Field(default_factory=BackendSpec)
    barrier: BarrierSpec = Field(default_factory=BarrierSpec)
    stop: StopSpec = Field(default_factory=StopSpec)
    targets: TargetsSpec = Field(default_factory=TargetsSpec)
    outputs: OutputsSpec = Field(default_factory=OutputsSpec)
    response: ResponseSpec | None = None

    @model_validator(mode="after")
    def _check(self) -> Scenario:
        problems: list[tuple[Location, str]] = []
        video = self.outputs.video_policy
        if isinstance(video, str) and video not in self.policies.names:
            problems.append((("outputs", "video_policy"), f"{video!r} is not in policies.names"))
        elif isinstance(video, list):
            if not video:
                problems.append((("outputs", "video_policy"), "must name at least one policy"))
            seen: set[str] = set()
            for i, name in enumerate(video):
                if name not in self.policies.names:
                    problems.append(
                        (("outputs", "video_policy", i), f"{name!r} is not in policies.names")
                    )
                elif name in seen:
                    problems.append((("outputs", "video_policy", i), f"{name!r} is listed twice"))
                seen.add(name)
        if self.backend.kind in TESTBED_BACKENDS or self.response is not None:
            xmin, xmax, ymin, ymax = ARENA
            d = self.domain
            # Response runs always drive robot bodies, whatever the coverage backend.
            where = (
                f"on the testbed (backend.kind {self.backend.kind!r})"
                if self.backend.kind in TESTBED_BACKENDS
                else "for the response runs on the testbed"
            )
            if d.xmin < xmin or d.xmax > xmax or d.ymin < ymin or d.ymax > ymax:
                problems.append(
                    (
                        ("domain",),
                        f"must lie inside the arena {ARENA} {where}, got {d.as_tuple()}",
                    )
                )
        raise_problems(problems)
        return self

    @property
    def run_name(self) -> str:
        """The name, or ``"scenario"`` if none was resolved."""
        return self.name or "scenario"
