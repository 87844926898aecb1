"""A validated scenario resolved into the arrays and objects a run uses, nothing run yet.

`build_plan` does every check that needs numbers rather than types (lattice capacity, poses
inside the domain, overlapping robots), so that a scenario that passes it can only fail at run
time for reasons outside the file. Randomness: the initial poses come from
``default_rng([seed, 0])`` and the targets from ``default_rng([seed, 1])`` unless the scenario
gives ``robots.initial.seed`` / ``targets.seed`` (then ``default_rng(that seed)``). The events
of the response runs come from ``default_rng([seed, 2])`` (or ``default_rng(response.seed)``),
split by ``Generator.spawn(2)`` into one child per mode (see `draw_response_events`), so the
single-event points do not change when the stream is added or dropped, and the reverse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from itertools import cycle, islice

import numpy as np

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import GaussianMixture, Uniform
from coverage_policies.domain import Domain
from coverage_policies.policies import (
    PAPER_SPEED_RATIOS,
    CoveragePolicy,
    CoverageSettings,
    get_policy,
)
from robotarium_experiments.resources import check_resources
from robotarium_experiments.response_plan import (
    response_problems,
)
from robotarium_experiments.scenario import (
    TESTBED_BACKENDS,
    BarrierSpec,
    DensitySpec,
    Scenario,
    ScenarioError,
)
from robotarium_sim.backends.kinematic import discs_overlapping
from robotarium_sim.constants import ARENA, MAX_LINEAR_VELOCITY, TIME_STEP

#: Streams of the scenario seed (``default_rng([seed, stream])``).
POSES_STREAM = 0
TARGETS_STREAM = 1
RESPONSE_STREAM = 2


@dataclass(frozen=True, eq=False)
class Plan:
    """What a run needs, resolved from a `Scenario`.

    Attributes
    ----------
    scenario : the validated scenario (name resolved).
    settings : the policies' shared `CoverageSettings` (speeds, gains, density, ...).
    initial_poses : (3, N) starting poses ``[x; y; theta]``, the same for every policy.
    policies : the `CoveragePolicy` objects compared, in the scenario's order.
    warnings : things that are allowed but worth saying (e.g. a speed above the testbed's).
    """

    scenario: Scenario
    settings: CoverageSettings
    initial_poses: FloatArray
    policies: tuple[CoveragePolicy, ...]
    warnings: tuple[str, ...] = field(default_factory=tuple)
    #: The density targets and response events are drawn from (``targets.density``; by
    #: default the policies' own, ``settings.density``).
    targets_density: object | None = None

    @property
    def target_density(self) -> object:
        """The density targets and response events are drawn from."""
        return self.settings.density if self.targets_density is None else self.targets_density

    @property
    def speeds(self) -> FloatArray:
        """(N,) maximum speeds v_i, m/s."""
        return self.settings.speeds

    @property
    def gains(self) -> FloatArray:
        """(N,) gains k_i, 1/s."""
        assert self.settings.gains is not None
        return self.settings.gains

    @property
    def number_of_robots(self) -> int:
        return self.settings.number_of_robots

    @property
    def dt(self) -> float:
        """Control step, s (the testbed's, also for the ideal backend)."""
        return TIME_STEP

    @property
    def testbed(self) -> bool:
        """True when the policies run on the emulated Robotarium."""
        return self.scenario.backend.kind in TESTBED_BACKENDS

    @property
    def paper_setting(self) -> bool:
        """True when the published Tables I and II are a like-for-like reference: the paper's
        ten speed ratios (any common scale), density (23) and the arena."""
        sc = self.scenario
        r = np.array(PAPER_SPEED_RATIOS, dtype=float)
        return (
            self.number_of_robots == r.size
            and np.allclose(self.speeds / self.speeds.max(), r / r.max(), rtol=1e-9)
            and sc.density.kind == "paper"
            and (sc.targets.density is None or sc.targets.density.kind == "paper")
            and sc.domain.as_tuple() == ARENA
        )

    def targets_rng(self) -> np.random.Generator:
        """A fresh generator for the targets (the same draws every call)."""
        seed = self.scenario.targets.seed
        if seed is not None:
            return np.random.default_rng(seed)
        return np.random.default_rng([self.scenario.seed, TARGETS_STREAM])

    def response_rng(self) -> np.random.Generator:
        """A fresh parent generator for the response events (the same draws every call)."""
        spec = self.scenario.response
        if spec is not None and spec.seed is not None:
            return np.random.default_rng(spec.seed)
        return np.random.default_rng([self.scenario.seed, RESPONSE_STREAM])

    def video_policies(self) -> list[str]:
        """The policies whose runs ``--video`` renders one by one (top-down, camera and
        response videos): ``outputs.video_policy`` (one name or a list), by default the
        temporal one if compared, else the first."""
        chosen = self.scenario.outputs.video_policy
        if isinstance(chosen, str):
            return [chosen]
        if chosen:
            return list(chosen)
        names = self.scenario.policies.names
        return ["temporal" if "temporal" in names else names[0]]

    def video_policy(self) -> str:
        """The first of `video_policies`."""
        return self.video_policies()[0]


def _cycle(values: list[float], n: int) -> FloatArray:
    """``values`` repeated cyclically (or cut) to ``n`` entries."""
    return np.array(list(islice(cycle(values), n)), dtype=float)


def resolve_speeds(scenario: Scenario) -> tuple[FloatArray, FloatArray]:
    """(speeds (N,), gains (N,)) of the scenario.

    ``speeds`` given: v_i = speed_scale speeds_i; else v_i = speed_scale top_speed r_i / max r
    (the paper's v_i = 0.15 r_i min(1/r) at top_speed 0.15). Gains: the list given, else the
    paper's k_i = v_i / max v (= r_i / max r). Lists shorter or longer than the count are
    repeated cyclically or cut.
    """
    robots = scenario.robots
    n = robots.number
    if robots.speeds is not None:
        base = _cycle(robots.speeds, n)
    else:
        ratios = _cycle(list(robots.speed_ratios or PAPER_SPEED_RATIOS), n)
        base = robots.top_speed * ratios / ratios.max()
    speeds = robots.speed_scale * base
    gains = _cycle(robots.gains, n) if robots.gains is not None else base / base.max()
    return speeds, gains


def build_density(spec: DensitySpec, where: str = "density") -> object:
    """The density object of ``spec`` (``where`` names it in errors)."""
    if spec.kind == "paper":
        from coverage_policies.policies import PAPER_DENSITIES

        # The shared object of that reading, so the cached grid partitioner is reused.
        return PAPER_DENSITIES[spec.reading or "covariance"]
    if spec.kind == "uniform":
        return Uniform(1.0)
    try:
        return GaussianMixture(spec.weights, spec.means, spec.covariances)
    except ValueError as error:
        raise ScenarioError([f"{where}: {error}"]) from None


def build_initial_poses(scenario: Scenario, domain: Domain) -> FloatArray:
    """(3, N) starting poses: the explicit list, or the seeded lattice centred on the domain."""
    from robotarium_sim.utilities.misc import generate_initial_conditions

    init = scenario.robots.initial
    n = scenario.robots.number
    if init.poses is not None:
        return np.array(init.poses, dtype=float).T.copy()
    problems = []
    if init.width > domain.width:
        problems.append(
            f"robots.initial.width: must be <= the domain's width {domain.width:g}, "
            f"got {init.width:g}"
        )
    if init.height > domain.height:
        problems.append(
            f"robots.initial.height: must be <= the domain's height {domain.height:g}, "
            f"got {init.height:g}"
        )
    if problems:
        raise ScenarioError(problems)
    seed = init.seed
    rng = np.random.default_rng(seed if seed is not None else [scenario.seed, POSES_STREAM])
    try:
        poses = generate_initial_conditions(
            n, spacing=init.spacing, width=init.width, height=init.height, rng=rng
        )
    except ValueError as error:
        raise ScenarioError([f"robots.initial: {error}"]) from None
    centre = np.array([0.5 * (domain.xmin + domain.xmax), 0.5 * (domain.ymin + domain.ymax)])
    poses[:2] += centre[:, None]
    return poses


def _check_poses(scenario: Scenario, poses: FloatArray, domain: Domain) -> list[str]:
    problems = []
    inside = domain.contains(poses[:2].T)
    for i in np.flatnonzero(~inside):
        problems.append(
            f"robots.initial.poses[{i}]: ({poses[0, i]:g}, {poses[1, i]:g}) is outside the "
            f"domain {domain.as_tuple()}"
        )
    if scenario.backend.kind in TESTBED_BACKENDS:
        for i, j in discs_overlapping(poses[:2]):
            d = math.hypot(*(poses[:2, i] - poses[:2, j]))
            problems.append(
                f"robots.initial.poses[{j}]: overlaps robot {i} (centres {d:.3f} m apart, "
                "robots are 0.11 m wide)"
            )
    return problems


def _speed_problems(scenario: Scenario, speeds: FloatArray) -> list[str]:
    """No robot faster than the GRITSbot's 0.2 m/s, on any backend: the ideal model would
    credit it with a speed the robot does not have, the testbed would cap it."""
    fast = np.flatnonzero(speeds > MAX_LINEAR_VELOCITY + 1e-12)
    if not fast.size:
        return []
    robots = scenario.robots
    field = "robots.speeds" if robots.speeds is not None else "robots.top_speed"
    scale = "" if robots.speed_scale == 1.0 else f" (speed_scale {robots.speed_scale:g})"
    return [
        f"{field}: robots {fast.tolist()} would drive at up to {speeds.max():.4g} m/s{scale}, "
        f"above the robot's {MAX_LINEAR_VELOCITY} m/s"
    ]


def _warnings(scenario: Scenario, speeds: FloatArray, poses: FloatArray) -> list[str]:
    out = []
    if scenario.backend.kind in TESTBED_BACKENDS:
        barrier = scenario.barrier
        if barrier.kind == "body_safe":
            out += _body_safe_start_warnings(barrier, poses)
            return out
        limit = barrier.magnitude_limit
        if limit < speeds.max() - 1e-12:
            out.append(
                f"barrier.magnitude_limit {limit:g} m/s is below the top speed "
                f"{speeds.max():.4g} m/s"
            )
        ahead = poses[:2] + barrier.projection_distance * np.vstack(
            [np.cos(poses[2]), np.sin(poses[2])]
        )
        close = discs_overlapping(ahead, barrier.safety_radius)
        if len(close):
            out.append(
                f"{len(close)} pair(s) of robots start closer than barrier.safety_radius "
                f"{barrier.safety_radius:g} m (first {close[0].tolist()}): the "
                "certificate cannot hold its constraint at the start"
            )
    return out


def _body_safe_start_warnings(barrier: BarrierSpec, poses: FloatArray) -> list[str]:
    """Pairs whose covering discs start inside the body-safe certificate's distance."""
    from robotarium_sim.utilities.barrier_certificates import (
        create_body_safe_unicycle_certificate,
    )

    certificate = create_body_safe_unicycle_certificate(safety_margin=barrier.safety_margin)
    ahead = poses[:2] + certificate.covering_offset * np.vstack(
        [np.cos(poses[2]), np.sin(poses[2])]
    )
    close = discs_overlapping(ahead, certificate.safety_radius)
    if not len(close):
        return []
    return [
        f"{len(close)} pair(s) of robots start closer than the body-safe certificate's "
        f"{certificate.safety_radius:.4g} m between covering discs (first {close[0].tolist()}): "
        f"it drives them apart at barrier.recovery_speed {barrier.recovery_speed:g} m/s first"
    ]


def build_plan(scenario: Scenario, *, force: bool = False) -> Plan:
    """Resolve ``scenario``; `ScenarioError` for anything that would fail a run.

    First of all, before any per-robot array exists, the run's memory estimate is checked
    against this machine (`check_resources`; ``force`` skips that check).
    """
    check_resources(scenario, force=force)
    speeds, gains = resolve_speeds(scenario)
    n = speeds.size
    problems: list[str] = _speed_problems(scenario, speeds)
    if scenario.backend.kind == "ideal" and np.any(TIME_STEP * gains > 1):
        problems.append(
            f"robots.gains: the ideal backend's Euler step needs dt k_i <= 1 (k_i <= "
            f"{1 / TIME_STEP:.4g} 1/s), got max {gains.max():g}"
        )
    pol = scenario.policies
    if pol.power_weight_values is not None:
        power_weights: object = _cycle(pol.power_weight_values, n)
    else:
        power_weights = "scaled" if pol.power_weights == "scaled" else "speed"
    density = build_density(scenario.density)
    targets_spec = scenario.targets.density
    targets_density = (
        None if targets_spec is None else build_density(targets_spec, "targets.density")
    )
    domain = Domain(*scenario.domain.as_tuple())
    poses = build_initial_poses(scenario, domain)
    problems += _check_poses(scenario, poses, domain)
    problems += response_problems(scenario)
    if problems:
        raise ScenarioError(problems)
    try:
        settings = CoverageSettings(
            speeds=speeds,
            gains=gains,
            density=density,
            domain=domain,
            method=scenario.partition.method,
            resolution=tuple(scenario.partition.resolution),  # type: ignore[arg-type]
            saturate=pol.saturate,
            power_weights=power_weights,  # type: ignore[arg-type]
            power_weight_max=pol.power_weight_max,
        )
    except (TypeError, ValueError) as error:
        raise ScenarioError([f"scenario: {error}"]) from None
    return Plan(
        scenario=scenario,
        settings=settings,
        initial_poses=poses,
        policies=tuple(get_policy(name) for name in pol.names),
        warnings=tuple(_warnings(scenario, speeds, poses)),
        targets_density=targets_density,
    )
