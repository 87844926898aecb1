"""Coverage runs: the ideal single-integrator model and the emulated Robotarium.

Both runs evaluate the policy at every step, stop at convergence (every robot within
``tolerance`` of its own cell's centroid) or after ``max_steps``, and log the positions, the
policy's own cost (the same cells as the control, so the log costs nothing extra) and the
distances to the centroids. Logs use the coverage layout (rows, ``(N, 2)`` per step); the
testbed is fed and read in its own columns ``(2, N)`` / ``(3, N)``.

The testbed never imports this module; this module imports the testbed (lazily, in
`run_testbed`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.policies import CoveragePolicy, CoverageSettings, PolicyStep, get_policy
from robotarium_sim.constants import TIME_STEP
from robotarium_sim.validation import count, real

if TYPE_CHECKING:
    from collections.abc import Mapping

    from robotarium_sim.safety import SafetyReport


#: Convergence: every ||p_i - c_i|| below this, metres.
DEFAULT_TOLERANCE = 0.005
#: Step limit of a run (about 11 minutes of testbed time at 0.033 s).
DEFAULT_MAX_STEPS = 20_000

#: `initial_poses` defaults: lattice pitch (m) and the centred area it fills (m). 0.3 m keeps
#: the projected points (0.05 m ahead) more than the barrier's 0.17 m apart; 2.7 x 1.5 keeps
#: them more than 0.085 m (half the safety radius) inside the arena's walls.
INITIAL_SPACING = 0.3
INITIAL_WIDTH = 2.7
INITIAL_HEIGHT = 1.5


@dataclass(frozen=True, eq=False)
class RunResult:
    """The log of one coverage run.

    Attributes
    ----------
    policy : the policy's registry name.
    positions : (steps + 1, N, 2) positions at every evaluation, m (robot centres on the
        testbed).
    costs : (steps + 1,) the policy's own cost at each of them (H, H_p or H_v).
    distances : (steps + 1, N) ||p_i - c_i|| at each of them, m.
    velocities : (steps, N, 2) the policy's commanded velocities (before any barrier), m/s.
    centroids : (N, 2) centroids at the final positions.
    converged : True if the run stopped because max_i ||p_i - c_i|| < tolerance.
    steps : control steps taken.
    dt : step length, s.
    tolerance : the convergence tolerance, m.
    wall_time : seconds of computer time the run took.
    headings : (steps + 1, N) robot headings (testbed runs), else None.
    safety : the testbed's `SafetyReport` at the end (testbed runs), else None.
    barrier_failures : certificate calls that braked (testbed runs), else 0.
    """

    policy: str
    positions: FloatArray
    costs: FloatArray
    distances: FloatArray
    velocities: FloatArray
    centroids: FloatArray
    converged: bool
    steps: int
    dt: float
    tolerance: float
    wall_time: float
    headings: FloatArray | None = None
    safety: SafetyReport | None = None
    barrier_failures: int = 0

    @property
    def final_positions(self) -> FloatArray:
        """(N, 2)"""
        return self.positions[-1]

    @property
    def duration(self) -> float:
        """Simulated time, s."""
        return self.steps * self.dt


class _Log:
    """Accumulates per-step records; arrays at the end."""

    def __init__(self) -> None:
        self.positions: list[FloatArray] = []
        self.costs: list[float] = []
        self.distances: list[FloatArray] = []
        self.velocities: list[FloatArray] = []
        self.headings: list[FloatArray] = []

    def record(self, p: FloatArray, step: PolicyStep) -> None:
        self.positions.append(p.copy())
        self.costs.append(step.cost)
        self.distances.append(step.distances)

    def result(
        self,
        policy: str,
        last: PolicyStep,
        *,
        converged: bool,
        steps: int,
        dt: float,
        tolerance: float,
        started: float,
        **extra: Any,
    ) -> RunResult:
        """The finished run; ``extra`` holds the testbed's fields."""
        n = last.centroids.shape[0]
        return RunResult(
            policy=policy,
            positions=np.array(self.positions),
            costs=np.array(self.costs),
            distances=np.array(self.distances),
            velocities=np.array(self.velocities).reshape(steps, n, 2),
            centroids=last.centroids,
            converged=converged,
            steps=steps,
            dt=float(dt),
            tolerance=float(tolerance),
            wall_time=time.perf_counter() - started,
            **extra,
        )


def _check_run_args(tolerance: float, max_steps: int, dt: float) -> None:
    real("tolerance", tolerance, positive=True)
    count("max_steps", max_steps)
    real("dt", dt, positive=True)


def run_ideal(
    policy: str | CoveragePolicy,
    settings: CoverageSettings,
    positions: ArrayLike,
    *,
    dt: float = TIME_STEP,
    tolerance: float = DEFAULT_TOLERANCE,
    max_steps: int = DEFAULT_MAX_STEPS,
) -> RunResult:
    """The paper's model: ``p_i' = u_i`` integrated by explicit Euler, no bodies, no barrier.

    Parameters
    ----------
    policy : a registry name ("lloyd", "power", "temporal") or a `CoveragePolicy`.
    settings : speeds, gains, density, ...
    positions : (N, 2) initial positions (coverage rows), inside the domain.
    dt : Euler step, s; the testbed's 0.033 by default.
    tolerance : stop when max_i ||p_i - c_i|| < tolerance, m (default 0.005).
    max_steps : stop after this many steps in any case.

    Every Euler step moves p_i a fraction ``dt k_hat_i <= dt k_i`` of the way to its centroid,
    so while ``dt k_i <= 1`` the positions stay in the (convex) domain.
    """
    pol = get_policy(policy)
    _check_run_args(tolerance, max_steps, dt)
    p = np.array(positions, dtype=float)
    n = settings.number_of_robots
    if p.shape != (n, 2):
        raise ValueError(f"positions must have shape ({n}, 2), got shape {p.shape}")
    start = time.perf_counter()
    log = _Log()
    steps = 0
    while True:
        out = pol.step(p, settings)
        log.record(p, out)
        converged = bool(out.distances.max() < tolerance)
        if converged or steps >= max_steps:
            break
        log.velocities.append(out.velocities)
        p = p + dt * out.velocities
        steps += 1
    return log.result(
        pol.name, out, converged=converged, steps=steps, dt=dt, tolerance=tolerance, started=start
    )


def initial_poses(
    n: int,
    rng: np.random.Generator | int,
    *,
    spacing: float = INITIAL_SPACING,
    width: float = INITIAL_WIDTH,
    height: float = INITIAL_HEIGHT,
) -> FloatArray:
    """Seeded starting poses ``(3, N)`` (testbed columns ``[x; y; theta]``).

    The rule of `robotarium_sim.utilities.misc.generate_initial_conditions`: ``n`` distinct
    points of a lattice of pitch ``spacing`` centred on the origin within ``width x height``,
    drawn without replacement, with headings uniform in ``[-pi, pi)``. Any two robots are at
    least ``spacing`` apart. The defaults suit the barrier (see `INITIAL_SPACING`).
    """
    from robotarium_sim.utilities.misc import generate_initial_conditions

    if rng is None:
        raise ValueError("rng must be a numpy.random.Generator or an integer seed, got None")
    return generate_initial_conditions(n, spacing=spacing, width=width, height=height, rng=rng)


def run_testbed(
    policy: str | CoveragePolicy,
    settings: CoverageSettings,
    poses: ArrayLike | None = None,
    *,
    rng: np.random.Generator | int | None = None,
    backend: Literal["pybullet", "kinematic"] = "pybullet",
    backend_options: Mapping[str, Any] | None = None,
    tolerance: float = DEFAULT_TOLERANCE,
    max_steps: int = DEFAULT_MAX_STEPS,
    barrier_gain: float = 100.0,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
    boundary_points: ArrayLike | None = None,
    projection_distance: float = 0.05,
    angular_velocity_limit: float = math.pi,
    policy_point: Literal["centre", "projected"] = "centre",
    barrier_kind: Literal["si_with_boundary", "body_safe"] = "si_with_boundary",
    body_safe_options: Mapping[str, Any] | None = None,
) -> RunResult:
    """The policy on the emulated Robotarium, the standard rps pattern.

    Each step: ``x = get_poses()`` ``(3, N)``; the policy at the robots' centres
    (``policy_point="centre"``, default) or at the points ``projection_distance`` ahead
    (``"projected"``, as the rps coverage examples do) gives ``dxi`` ``(2, N)``; that
    velocity is applied to the projected points, certified by
    ``create_single_integrator_barrier_certificate_with_boundary`` at the projected points,
    mapped by ``si_to_uni_dyn`` of ``create_si_to_uni_mapping``, scaled so that no wheel
    exceeds its limit (curvature kept) and sent with ``set_velocities``; then ``step()``.
    With ``barrier_kind="body_safe"`` the velocity is mapped first and the unicycle command
    certified by ``create_body_safe_unicycle_certificate`` (bodies, the testbed's collision
    rule, walls and the wheel limits in one QP) and sent as certified, with no scaling after
    the certificate (which would void its guarantee).

    Parameters
    ----------
    policy, settings : as `run_ideal`.
    poses : (3, N) starting poses; None draws them with `initial_poses` from ``rng``.
    rng : Generator or seed for the starting poses (required when ``poses`` is None).
    backend, backend_options : the Robotarium's physics.
    tolerance, max_steps : the stop rule of `run_ideal` (distances from the point the policy
        is evaluated at).
    barrier_gain, safety_radius, magnitude_limit, boundary_points : the barrier certificate's
        parameters (rps defaults; the boundary defaults to the settings' domain).
    projection_distance, angular_velocity_limit : the SI-to-unicycle mapping's.
    policy_point : where the policy is evaluated, see above.
    barrier_kind : ``"si_with_boundary"`` (default) or ``"body_safe"``, see above; the
        body-safe certificate takes ``barrier_gain`` (its linear gain, 1/s) and the boundary,
        not ``safety_radius`` or ``magnitude_limit``.
    body_safe_options : further keywords of ``create_body_safe_unicycle_certificate``
        (``recovery_speed``, ``safety_margin``, ``liveness``).

    The logged positions are those the policy was evaluated at; ``headings`` the robots'
    headings; ``safety`` the Robotarium's `SafetyReport` at the end.

    With the centre as the policy point the fixed point p_i = c_i is approached slowly at the
    end: a unicycle closes the sideways part of the error only by turning, so the last few
    millimetres can take long; a step limit is the practical stop there.
    """
    # Long for its signature and docstring (every knob of the rps pattern); the parts are below.
    from robotarium_sim.robotarium import Robotarium
    from robotarium_sim.utilities.transformations import create_si_to_uni_mapping

    pol = get_policy(policy)
    if barrier_kind not in ("si_with_boundary", "body_safe"):
        raise ValueError(
            f"barrier_kind must be 'si_with_boundary' or 'body_safe', got {barrier_kind!r}"
        )
    _check_run_args(tolerance, max_steps, TIME_STEP)
    if policy_point not in ("centre", "projected"):
        raise ValueError(f"policy_point must be 'centre' or 'projected', got {policy_point!r}")
    n = settings.number_of_robots
    start_poses = _start_poses(poses, rng, n)
    barrier = _testbed_barrier(
        barrier_kind,
        settings.domain.as_tuple() if boundary_points is None else boundary_points,
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        magnitude_limit=magnitude_limit,
        body_safe_options=body_safe_options,
    )
    si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping(
        projection_distance=projection_distance, angular_velocity_limit=angular_velocity_limit
    )

    start = time.perf_counter()
    log = _Log()
    steps = 0
    robotarium = Robotarium(
        n,
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=start_poses,
        backend=backend,
        backend_options=backend_options,
    )
    ids = np.arange(n)
    with robotarium:
        while True:
            x = robotarium.get_poses()
            points = uni_to_si_states(x)  # (2, N)
            p = (x[:2] if policy_point == "centre" else points).T
            out = pol.step(p, settings)
            log.record(p, out)
            log.headings.append(x[2].copy())
            converged = bool(out.distances.max() < tolerance)
            if converged or steps >= max_steps:
                break
            log.velocities.append(out.velocities)
            command = _certified(barrier_kind, barrier, si_to_uni_dyn, out.velocities.T, x, points)
            robotarium.set_velocities(ids, command)
            robotarium.step()
            steps += 1
        # The last get_poses() is not followed by step(): the report counts the steps taken.
        report = robotarium.safety_report
    return log.result(
        pol.name,
        out,
        converged=converged,
        steps=steps,
        dt=TIME_STEP,
        tolerance=tolerance,
        started=start,
        headings=np.array(log.headings),
        safety=report,
        barrier_failures=barrier.failures,
    )


def _start_poses(
    poses: ArrayLike | None, rng: np.random.Generator | int | None, n: int
) -> FloatArray:
    """The run's starting poses ``(3, n)``: ``poses`` checked, or drawn from ``rng``."""
    if poses is None:
        if rng is None:
            raise ValueError("rng is required when poses is None (seeded starting poses)")
        start_poses = initial_poses(n, rng)
    else:
        start_poses = np.array(poses, dtype=float)
    if start_poses.shape != (3, n):
        raise ValueError(f"poses must have shape (3, {n}), got shape {start_poses.shape}")
    return start_poses


def _testbed_barrier(
    barrier_kind: str,
    bounds: ArrayLike,
    *,
    barrier_gain: float,
    safety_radius: float,
    magnitude_limit: float,
    body_safe_options: Mapping[str, Any] | None,
) -> Any:
    """The certificate of `run_testbed`: body-safe on unicycle commands, or the rps
    single-integrator certificate with boundary (solved to the verified optimum)."""
    from robotarium_sim.utilities.barrier_certificates import (
        create_body_safe_unicycle_certificate,
        create_single_integrator_barrier_certificate_with_boundary,
    )

    if barrier_kind == "body_safe":
        return create_body_safe_unicycle_certificate(
            barrier_gain=barrier_gain,
            boundary_points=bounds,
            max_iterations=None,  # offline: the optimum every step, not a real-time budget
            **dict(body_safe_options or {}),
        )
    return create_single_integrator_barrier_certificate_with_boundary(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        magnitude_limit=magnitude_limit,
        boundary_points=bounds,
        solver="osqp",  # the verified optimum, not the reference's early stop
    )


def _certified(
    barrier_kind: str,
    barrier: Any,
    si_to_uni_dyn: Any,
    dxi: FloatArray,
    x: FloatArray,
    points: FloatArray,
) -> FloatArray:
    """The unicycle command ``(2, N)`` sent for the policy's velocities ``dxi`` ``(2, N)`` at
    poses ``x`` ``(3, N)`` (``points`` the projected points)."""
    if barrier_kind == "body_safe":
        # The wheel limits are constraints of the certificate: sent as certified.
        return barrier(si_to_uni_dyn(dxi, x), x)
    from robotarium_sim.drive import scale_to_wheel_limit

    # Within the wheel limit by scaling, not by the testbed's per-wheel clipping.
    return scale_to_wheel_limit(si_to_uni_dyn(barrier(dxi, points), x))
