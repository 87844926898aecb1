"""Scenario files: the pydantic schema, the strict YAML loader and ``--set`` overrides.

A scenario holds everything a run depends on; every field has a default, so an empty file is
the paper's experiment with the speeds as printed. `load_scenario` reads and validates a file
and raises `ScenarioError` listing every problem as ``dotted.path[index]: what is wrong``.

The loader is YAML 1.1 (PyYAML's SafeLoader) with two changes: duplicate keys in a mapping are
errors (PyYAML would keep the last one silently), and numbers such as ``1e5`` without a dot are
floats, as in YAML 1.2 (1.1 reads them as strings). The schema is strict: no string is coerced
to a number, no number to a bool, and floats must be finite.
"""

from __future__ import annotations

import difflib
import math
import re
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Annotated, Any, Literal, get_args, get_origin

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from coverage_policies.domain import PAPER_RESOLUTION
from coverage_policies.policies import PAPER_SPEED_RATIOS, PAPER_TOP_SPEED
from coverage_policies.runs import (
    DEFAULT_MAX_STEPS,
    DEFAULT_TOLERANCE,
    INITIAL_HEIGHT,
    INITIAL_SPACING,
    INITIAL_WIDTH,
)
from robotarium_experiments.errors import ProblemsError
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


class ScenarioError(ProblemsError):
    """A scenario that cannot be run; ``problems`` holds one message per problem.

    Each message reads ``path: what is wrong``, the path dotted with list indices in
    brackets (``robots.speeds[3]: must be > 0``).
    """


class _Problems(ValueError):
    """Raised inside a validator: problems at paths relative to the model validated."""

    def __init__(self, problems: Sequence[tuple[tuple[str | int, ...], str]]) -> None:
        self.problems = list(problems)
        super().__init__("; ".join(message for _, message in self.problems))


def _raise(problems: list[tuple[tuple[str | int, ...], str]]) -> None:
    if problems:
        raise _Problems(problems)


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


# -- the schema -------------------------------------------------------------------------------


class InitialSpec(_Model):
    """Initial poses: an explicit list, or a seeded lattice generator."""

    poses: list[Pose] | None = None
    spacing: PosFloat = INITIAL_SPACING
    width: PosFloat = INITIAL_WIDTH
    height: PosFloat = INITIAL_HEIGHT
    seed: NonNegInt | None = None


class RobotsSpec(_Model):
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
        problems: list[tuple[tuple[str | int, ...], str]] = []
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
        _raise(problems)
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


class DomainSpec(_Model):
    """An axis-aligned rectangle, metres."""

    xmin: float = ARENA[0]
    xmax: float = ARENA[1]
    ymin: float = ARENA[2]
    ymax: float = ARENA[3]

    @model_validator(mode="after")
    def _check(self) -> DomainSpec:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        if not self.xmin < self.xmax:
            problems.append((("xmax",), f"must be > xmin = {self.xmin}, got {self.xmax}"))
        if not self.ymin < self.ymax:
            problems.append((("ymax",), f"must be > ymin = {self.ymin}, got {self.ymax}"))
        _raise(problems)
        return self

    def as_tuple(self) -> tuple[float, float, float, float]:
        return (self.xmin, self.xmax, self.ymin, self.ymax)


class DensitySpec(_Model):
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
        problems: list[tuple[tuple[str | int, ...], str]] = []
        if self.kind != "paper" and self.sigma_reading is not None:
            problems.append((("sigma_reading",), f"only for kind 'paper', not {self.kind!r}"))
        params = ("weights", "means", "covariances")
        if self.kind != "gaussian_mixture":
            for name in params:
                if getattr(self, name) is not None:
                    problems.append(
                        ((name,), f"only for kind 'gaussian_mixture', not {self.kind!r}")
                    )
            _raise(problems)
            return self
        for name in params:
            if getattr(self, name) is None:
                problems.append(((name,), "required when kind is 'gaussian_mixture'"))
        _raise(problems)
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
        _raise(problems)
        return self


class PartitionSpec(_Model):
    """How cells and their moments are computed."""

    method: Literal["grid", "exact"] = "grid"
    resolution: Annotated[list[PosInt], Field(min_length=2, max_length=2)] = Field(
        default_factory=lambda: list(PAPER_RESOLUTION)
    )


class PoliciesSpec(_Model):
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
        problems: list[tuple[tuple[str | int, ...], str]] = []
        seen: set[str] = set()
        for i, name in enumerate(self.names):
            if name in seen:
                problems.append((("names", i), f"{name!r} is listed twice"))
            seen.add(name)
        explicit = self.power_weights == "explicit"
        if explicit and self.power_weight_values is None:
            problems.append((("power_weight_values",), "required when power_weights is 'explicit'"))
        if not explicit and self.power_weight_values is not None:
            problems.append((("power_weight_values",), "only when power_weights is 'explicit'"))
        if self.power_weight_max is not None and self.power_weights != "scaled":
            problems.append((("power_weight_max",), "only when power_weights is 'scaled'"))
        _raise(problems)
        return self


class BackendSpec(_Model):
    """Where the policies run: the PyBullet testbed, its exact-unicycle twin, or the paper's
    ideal single integrator."""

    kind: Literal["pybullet", "kinematic", "ideal"] = "pybullet"
    policy_point: Literal["centre", "projected"] = "centre"
    angular_velocity_limit: PosFloat = math.pi
    substeps: PosInt | None = None
    solver_iterations: PosInt | None = None

    @model_validator(mode="after")
    def _check(self) -> BackendSpec:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        for name in ("substeps", "solver_iterations"):
            if getattr(self, name) is not None and self.kind != "pybullet":
                problems.append(((name,), f"only for kind 'pybullet', not {self.kind!r}"))
        _raise(problems)
        return self


#: Barrier gains when ``barrier.gain`` is omitted: the cubic SI certificate's and the linear
#: body-safe certificate's (1/s).
DEFAULT_BARRIER_GAINS = {"si_with_boundary": 100.0, "body_safe": 5.0}


class BarrierSpec(_Model):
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

    def body_safe_options(self) -> dict[str, Any] | None:
        """Keywords of ``create_body_safe_unicycle_certificate`` beyond the gain and boundary
        (None for the SI kind)."""
        if self.kind != "body_safe":
            return None
        return {
            "recovery_speed": self.recovery_speed,
            "safety_margin": self.safety_margin,
            "liveness": self.liveness,
        }

    @model_validator(mode="after")
    def _check(self) -> BarrierSpec:
        problems: list[tuple[tuple[str | int, ...], str]] = []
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
        _raise(problems)
        return self


class StopSpec(_Model):
    """When a policy's run ends."""

    tolerance: PosFloat = DEFAULT_TOLERANCE
    max_steps: PosInt = DEFAULT_MAX_STEPS


class TargetsSpec(_Model):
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
        problems: list[tuple[tuple[str | int, ...], str]] = []
        seen: set[int] = set()
        for i, count in enumerate(self.counts):
            if count in seen:
                problems.append((("counts", i), f"{count} is listed twice"))
            seen.add(count)
        if not self.counts and not self.sets_of_100:
            problems.append((("counts",), "no targets: give counts or sets_of_100 > 0"))
        _raise(problems)
        return self


#: Response run modes: events one at a time, or a Poisson stream.
ResponseMode = Literal["single", "stream"]


class ResponseSpec(_Model):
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
    seed: NonNegInt | None = None
    max_time: PosFloat | None = None

    @model_validator(mode="after")
    def _check(self) -> ResponseSpec:
        problems: list[tuple[tuple[str | int, ...], str]] = []
        seen: set[str] = set()
        for i, mode in enumerate(self.modes):
            if mode in seen:
                problems.append((("modes", i), f"{mode!r} is listed twice"))
            seen.add(mode)
        if "stream" in self.modes and self.rate is None:
            problems.append((("rate",), "required when modes contains 'stream'"))
        _raise(problems)
        return self


class OutputsSpec(_Model):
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


class Scenario(_Model):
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
        problems: list[tuple[tuple[str | int, ...], str]] = []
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
        _raise(problems)
        return self

    @property
    def run_name(self) -> str:
        """The name, or ``"scenario"`` if none was resolved."""
        return self.name or "scenario"


# -- error formatting -------------------------------------------------------------------------


def format_path(loc: Iterable[str | int]) -> str:
    """``("robots", "speeds", 3)`` -> ``"robots.speeds[3]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            # A key a file may hold but no field has (blank, a newline): quoted, so the message
            # stays one readable line.
            text = str(part)
            plain = text and text.isprintable() and not any(c.isspace() for c in text)
            name = text if plain else repr(part)
            out += f".{name}" if out else name
    return out or "scenario"


def _model_at(loc: Sequence[str | int]) -> type[BaseModel] | None:
    """The schema model a location points into (None if it is not a section)."""
    model: type[BaseModel] = Scenario
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        sub = _section_type(field.annotation)
        if sub is None:
            return None
        model = sub
    return model


def _section_type(annotation: Any) -> type[BaseModel] | None:
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) is not None:
        for arg in get_args(annotation):
            found = _section_type(arg)
            if found is not None:
                return found
    return None


_TYPE_WORDS = {
    "int_type": "an integer",
    "int_from_float": "an integer",
    "float_type": "a number",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "model_type": "a mapping",
    "dict_type": "a mapping",
}


def _describe(value: Any) -> str:
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _message(error: dict[str, Any]) -> tuple[tuple[str | int, ...], str]:
    loc = tuple(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "extra_forbidden":
        model = _model_at(loc[:-1])
        hint = ""
        if model is not None:
            close = difflib.get_close_matches(str(loc[-1]), list(model.model_fields), n=1)
            if close:
                hint = f" (did you mean {close[0]!r}?)"
        return loc, f"unknown field{hint}"
    if kind == "missing":
        return loc, "required"
    if kind == "finite_number":
        return loc, f"must be a finite number, got {_describe(value)}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(kind, "<=")
        bound = next(iter(ctx.values()))
        text = f"{bound:g}" if isinstance(bound, (int, float)) else str(bound)
        return loc, f"must be {op} {text}, got {_describe(value)}"
    if kind in _TYPE_WORDS:
        return loc, f"must be {_TYPE_WORDS[kind]}, got {_describe(value)}"
    if kind == "literal_error":
        return loc, f"must be {ctx.get('expected')}, got {_describe(value)}"
    if kind in ("too_short", "too_long"):
        size = "at least" if kind == "too_short" else "at most"
        n = ctx.get("min_length" if kind == "too_short" else "max_length")
        return loc, f"must have {size} {n} items, got {ctx.get('actual_length')}"
    if kind == "string_pattern_mismatch":
        return loc, f"must match {ctx.get('pattern')}, got {_describe(value)}"
    msg = str(error.get("msg", kind))
    msg = msg.removeprefix("Value error, ")
    return loc, msg[:1].lower() + msg[1:]


def format_validation_error(error: ValidationError) -> list[str]:
    """One ``path: message`` line per problem pydantic found, in file order."""
    lines: list[str] = []
    for item in error.errors():
        cause = (item.get("ctx") or {}).get("error")
        if item["type"] == "value_error" and isinstance(cause, _Problems):
            base = tuple(item["loc"])
            for sub, message in cause.problems:
                lines.append(f"{format_path(base + tuple(sub))}: {message}")
            continue
        loc, message = _message(item)
        lines.append(f"{format_path(loc)}: {message}")
    return lines


# -- the YAML loader --------------------------------------------------------------------------

# YAML 1.2 floats ("1e5", "2.5E-3") that YAML 1.1 leaves as strings; PyYAML's own float
# resolver still handles the dotted forms, .inf and .nan.
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate mapping keys and reads ``1e5`` as a float."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        # `get_single_data` reports every duplicate with its path first; this is the backstop
        # for documents built another way (a duplicate must never pass silently).
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else id(key_node)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise DuplicateKeyError(
                    f"{key}: duplicate key at line {line} (first at line {seen[key]})"
                )
            seen[key] = line
        return super().construct_mapping(node, deep=deep)

    def get_single_data(self) -> Any:
        node = self.get_single_node()
        if node is None:
            return None
        duplicates = list(_find_duplicates(node, ()))
        if duplicates:
            raise DuplicateKeyError("\n".join(duplicates))
        return self.construct_document(node)


# YAML 1.2 booleans: only true and false. PyYAML's YAML 1.1 resolver also reads yes, no, on,
# off, y and n as booleans (`figures: yes`); here they stay strings, which the schema refuses
# where a bool is wanted ("must be true or false, got 'yes'").
StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789"))


class DuplicateKeyError(yaml.YAMLError):
    """A mapping in the file repeats a key (one line per repetition)."""


def _find_duplicates(
    node: yaml.Node, path: tuple[str | int, ...], seen: set[int] | None = None
) -> Iterable[str]:
    seen = set() if seen is None else seen
    if id(node) in seen:  # an alias of a node already walked (possibly recursive)
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        first: dict[str, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else str(key_node)
            line = key_node.start_mark.line + 1
            if key in first:
                where = format_path((*path, key))
                yield f"{where}: duplicate key at line {line} (first at line {first[key]})"
            else:
                first[key] = line
            yield from _find_duplicates(value_node, (*path, key), seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            yield from _find_duplicates(item, (*path, i), seen)


def parse_yaml(text: str) -> Any:
    """Parse YAML text with `StrictLoader`; `ScenarioError` on a syntax error or duplicate key."""
    try:
        return yaml.load(text, Loader=StrictLoader)  # a SafeLoader: plain data only
    except DuplicateKeyError as error:
        raise ScenarioError(str(error).splitlines()) from None
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError([f"YAML syntax error{where}: {error.problem}"]) from None
    except yaml.YAMLError as error:
        raise ScenarioError([f"YAML error: {error}"]) from None


# -- overrides --------------------------------------------------------------------------------

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[[0-9]+\])*)$")


def parse_override(text: str) -> tuple[list[str | int], Any]:
    """``"robots.speeds[3]=0.2"`` -> ``(["robots", "speeds", 3], 0.2)``; the value is YAML."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError([f"--set {text!r}: expected key=value, e.g. robots.count=5"])
    path: list[str | int] = []
    for segment in key.split("."):
        match = _SEGMENT.match(segment)
        if match is None:
            raise ScenarioError([f"--set {key}: bad key segment {segment!r}"])
        path.append(match.group(1))
        path.extend(int(i) for i in re.findall(r"\[([0-9]+)\]", match.group(2)))
    try:
        value = parse_yaml(raw)
    except ScenarioError as error:
        raise ScenarioError([f"--set {key}: bad value {raw!r}: {error}"]) from None
    return path, value


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """``data`` with each ``key=value`` of ``overrides`` set in turn (a new dict).

    Keys are dotted paths through the schema's sections (``stop.max_steps``) with optional
    list indices (``robots.speeds[3]``); a key that names no field of the schema, or indexes
    past the end of a list, is an error naming it.
    """
    import copy

    out = copy.deepcopy(data)
    problems: list[str] = []
    for text in overrides:
        try:
            path, value = parse_override(text)
            _set_path(out, path, value)
        except ScenarioError as error:
            problems.extend(error.problems)
    if problems:
        raise ScenarioError(problems)
    return out


def _set_path(data: dict[str, Any], path: list[str | int], value: Any) -> None:
    key = format_path(path)
    model: type[BaseModel] | None = Scenario
    node: Any = data
    for depth, part in enumerate(path):
        last = depth == len(path) - 1
        where = format_path(path[:depth]) if depth else "the scenario"
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ScenarioError(
                    [f"--set {key}: index {part} is past the end of {where} ({size} items)"]
                )
            if last:
                node[part] = value
            else:
                node = node[part]
            continue
        if model is None or part not in model.model_fields:
            valid = sorted(model.model_fields) if model is not None else []
            close = difflib.get_close_matches(part, valid, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            if model is None:
                raise ScenarioError([f"--set {key}: {where} is a value, not a section"])
            raise ScenarioError([f"--set {key}: {where} has no field {part!r}{hint}"])
        if not isinstance(node, dict):
            raise ScenarioError([f"--set {key}: {where} is not a mapping in the file"])
        if last:
            node[part] = value
            return
        field_model = _section_type(model.model_fields[part].annotation)
        if field_model is not None and (part not in node or node[part] is None):
            node[part] = {}
        model = field_model
        node = node.get(part)


# -- loading ----------------------------------------------------------------------------------


def validate_data(data: Any, *, default_name: str | None = None) -> Scenario:
    """Validate parsed YAML; `ScenarioError` with one line per problem."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError([f"scenario: must be a mapping of sections, got {_describe(data)}"])
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as error:
        raise ScenarioError(format_validation_error(error)) from None
    if scenario.name is None and default_name is not None:
        name = re.sub(r"[^A-Za-z0-9._-]", "_", default_name) or "scenario"
        scenario = scenario.model_copy(update={"name": name})
    return scenario


#: Scenario and sweep files larger than this are refused before parsing, bytes. The bundled
#: ones are about 3 kB; nothing a scenario can say needs a megabyte.
MAX_FILE_BYTES = 1 << 20


def read_limited_text(path: Path, limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of ``path`` if it holds at most ``limit`` bytes (reading no more than
    ``limit + 1``, so ``/dev/zero`` or a huge file costs nothing); `ScenarioError` otherwise."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as error:
        raise ScenarioError([f"cannot read: {error}"]) from None
    if len(data) > limit:
        raise ScenarioError(
            [f"is larger than {limit:,} bytes (the limit for a scenario or sweep file): refused "
             "before parsing"]
        )  # fmt: skip
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ScenarioError([f"cannot read: {error}"]) from None


def read_scenario_data(path: str | Path) -> Any:
    """The parsed YAML of a scenario file; `ScenarioError` if missing or unreadable.

    Messages do not repeat the file name; the caller prefixes it."""
    p = Path(path)
    if not p.exists():
        raise ScenarioError(["scenario file not found"])
    if p.is_dir():
        raise ScenarioError(["is a directory, not a scenario file"])
    return parse_yaml(read_limited_text(p))


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read, override and validate a scenario file.

    Parameters
    ----------
    path : the YAML file; its stem is the name when the file gives none.
    overrides : ``key=value`` strings applied before validation (`apply_overrides`).

    Raises
    ------
    ScenarioError
        Every problem found, one message each.
    """
    data = read_scenario_data(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError([f"scenario: must be a mapping of sections, got {_describe(data)}"])
    data = apply_overrides(data, overrides)
    return validate_data(data, default_name=Path(path).stem)


def dump_scenario(scenario: Scenario) -> str:
    """The scenario with every default filled in, as YAML that loads back to it."""
    data = scenario.model_dump(mode="json")
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, width=100, allow_unicode=True)


class _Dumper(yaml.SafeDumper):
    """Block-style sections, flow-style lists (``[2.0, 3.0]``, poses one per line)."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=True)


_Dumper.add_representer(list, _represent_list)
