"""Barrier certificates as callable objects: validate, build, solve, and brake on failure.

A certificate never returns an unsafe nominal input. When the start is already unsafe (two
certified points closer than the safety radius, or a point outside the boundary), or the QP
fails or its answer violates a kept constraint by more than the tolerance, it returns zero
velocity for every robot, counts the event in ``failures``, reports it to the testbed
(:func:`robotarium_sim.events.report_barrier_failure`) and warns once per certificate with
:class:`~robotarium_sim.barriers.failures.BarrierFailureWarning`.

Each certificate remembers its last answer and starts the next solve from it (a warm start,
:mod:`robotarium_sim.barriers.solver`): the answers depend on the sequence of calls, but the
same sequence always gives the same bits. ``reset()`` forgets it; ``warm_start = False`` turns
it off.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import qpsolvers

from robotarium_sim import events
from robotarium_sim.barriers.arrays import checked_array
from robotarium_sim.barriers.failures import BarrierFailureWarning
from robotarium_sim.barriers.qp import (
    build_si_barrier_qp_with_keys,
    scale_to_magnitude,
    si_pair_cutoff,
    start_violation,
)
from robotarium_sim.barriers.solver import (
    PRESETS,
    RESIDUAL_TOLERANCE,
    QPResult,
    WarmStart,
    solve_barrier_qp,
)
from robotarium_sim.barriers.wheel_qp import (
    build_unicycle_wheel_qp,
    wheel_matrix,
    wheel_pair_cutoff,
)
from robotarium_sim.utilities.transformations import (
    point_velocity,
    project_ahead,
    unicycle_for_point_velocity,
)


def checked_gain(name: str, value: float) -> float:
    """``value`` as a finite positive float, or ``ValueError`` naming ``name``."""
    try:
        number = float(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a number; got {value!r}") from error
    if not (math.isfinite(number) and number > 0.0):
        raise ValueError(f"{name} must be finite and positive; got {value!r}")
    return number


def checked_boundary(boundary_points: object) -> np.ndarray:
    """``[xmin, xmax, ymin, ymax]`` as a float array ``(4,)``, ``xmin < xmax``, ``ymin < ymax``."""
    try:
        boundary = np.array(boundary_points, dtype=np.float64).reshape(-1)  # a private copy
    except (TypeError, ValueError) as error:
        raise ValueError(f"boundary_points must be 4 numbers; got {boundary_points!r}") from error
    if boundary.shape != (4,) or not np.all(np.isfinite(boundary)):
        raise ValueError(
            f"boundary_points must be 4 finite numbers [xmin, xmax, ymin, ymax]; "
            f"got {boundary_points!r}"
        )
    if not (boundary[0] < boundary[1] and boundary[2] < boundary[3]):
        raise ValueError(f"boundary_points must have xmin < xmax and ymin < ymax; got {boundary}")
    return boundary


class BarrierCertificate:
    """What every certificate shares: failure accounting and the last QP's diagnostics.

    Attributes
    ----------
    name : str
        The rps function that created it (used in messages).
    failures : int
        Calls that braked instead of certifying.
    last_problem : qpsolvers.Problem or None
        The QP built by the latest call (``None`` when that call braked before building).
    last_residual : float
        Largest violation of a kept constraint by the latest solution (``nan`` if none).
    last_status : str
        Solver status, or the reason for braking, of the latest call.
    tolerance : float
        Largest acceptable residual.
    brake_on_unsafe_start : bool
        ``False`` (default): a start outside the safe set is still certified (its pair
        constraints then demand that too-close points separate, and walls that outside points
        come back), and only an infeasible QP or a solver failure brakes; this lets robots
        recover, as the reference does. ``True``: any such start brakes at once.
    solver_preset : str
        ``"fast"`` (default) or ``"legacy"`` (:mod:`robotarium_sim.barriers.solver`).
    warm_start : bool
        Start each solve from the previous call's answer (default ``True``). The answer then
        depends on the sequence of calls, deterministically; :meth:`reset` forgets it.
    last_result : QPResult or None
        The latest solver outcome (iterations, duality gap, ...), ``None`` without one.
    """

    def __init__(self, name: str, tolerance: float = RESIDUAL_TOLERANCE) -> None:
        self.name = name
        self.tolerance = tolerance
        self.brake_on_unsafe_start = False
        self.solver_preset = "fast"
        self.warm_start = True
        self.failures = 0
        self.last_problem: qpsolvers.Problem | None = None
        self.last_result: QPResult | None = None
        self.last_residual = math.nan
        self.last_status = ""
        self._warned = False
        self._memory: WarmStart | None = None

    def reset(self) -> None:
        """Forget the previous answer: the next call starts cold."""
        self._memory = None

    def _brake(self, n: int, reason: str, stacklevel: int = 4) -> np.ndarray:
        # stacklevel 4 points at the user's call through __call__ -> certify -> _brake.
        self.failures += 1
        self.last_status = reason
        self._memory = None
        message = f"{self.name}: {reason}; commanding zero velocity to all {n} robots"
        if not self._warned:
            self._warned = True
            warnings.warn(
                message + " (further failures of this certificate are counted, not warned)",
                BarrierFailureWarning,
                stacklevel=stacklevel,
            )
        events.report_barrier_failure(message)
        return np.zeros((2, n))

    def _solve(self, problem: qpsolvers.Problem, keys: np.ndarray | None = None) -> QPResult:
        if self.solver_preset not in PRESETS:
            raise ValueError(f"solver_preset must be one of {PRESETS}; got {self.solver_preset!r}")
        self.last_problem = problem
        result = solve_barrier_qp(
            problem,
            tolerance=self.tolerance,
            preset=self.solver_preset,
            warm_start=self._memory if self.warm_start else None,
            row_keys=keys,
        )
        self.last_result = result
        self.last_residual = result.residual
        self.last_status = result.status
        if result.ok and result.x is not None and result.y is not None:
            # Copies: the caller may write into the answer it gets.
            rho = result.rho if result.rho is not None or self._memory is None else self._memory.rho
            self._memory = WarmStart(result.x.copy(), result.y.copy(), keys, rho)
        else:
            self._memory = None
        return result

    def _start(self) -> None:
        self.last_problem = None
        self.last_result = None
        self.last_residual = math.nan
        self.last_status = ""


class SingleIntegratorBarrierCertificate(BarrierCertificate):
    """``f(dxi (2, N), x (2, N)) -> dxi_safe (2, N)`` for single-integrator points.

    Parameters
    ----------
    barrier_gain, safety_radius, magnitude_limit : float
        ``gamma``, ``r`` (between points) and the speed limit ``m`` (nominal columns are
        scaled to it, and each component of the answer is bounded by it).
    boundary_points : array_like, shape (4,), optional
        ``[xmin, xmax, ymin, ymax]``; walls are certified when given.
    name : str
        The rps function name, for messages.
    """

    def __init__(
        self,
        *,
        barrier_gain: float,
        safety_radius: float,
        magnitude_limit: float,
        boundary_points: object | None = None,
        name: str = "create_single_integrator_barrier_certificate",
    ) -> None:
        super().__init__(name)
        self.barrier_gain = checked_gain("barrier_gain", barrier_gain)
        self.safety_radius = checked_gain("safety_radius", safety_radius)
        self.magnitude_limit = checked_gain("magnitude_limit", magnitude_limit)
        self.boundary = None if boundary_points is None else checked_boundary(boundary_points)
        #: Pairs farther apart than this can never constrain the QP (see .qp).
        self.pair_cutoff = si_pair_cutoff(
            self.barrier_gain, self.safety_radius, self.magnitude_limit
        )

    def __call__(self, dxi: np.ndarray, x: np.ndarray) -> np.ndarray:
        dxi = checked_array("dxi", dxi, 2)
        x = checked_array("x", x, 2, dxi.shape[1])
        return self.certify(dxi, x)

    def certify(self, dxi: np.ndarray, x: np.ndarray) -> np.ndarray:
        """:meth:`__call__` on validated float arrays ``(2, N)``."""
        self._start()
        n = x.shape[1]
        if n == 0:
            return np.zeros((2, 0))
        if self.brake_on_unsafe_start:
            violation = start_violation(x, self.safety_radius, self.boundary)
            if violation is not None:
                return self._brake(n, f"unsafe start: {violation}")
        problem, keys = build_si_barrier_qp_with_keys(
            scale_to_magnitude(dxi, self.magnitude_limit),
            x,
            barrier_gain=self.barrier_gain,
            safety_radius=self.safety_radius,
            magnitude_limit=self.magnitude_limit,
            boundary=self.boundary,
            cutoff=self.pair_cutoff,
        )
        result = self._solve(problem, keys)
        if not result.ok or result.x is None:
            return self._brake(
                n, f"QP not solved (status {result.status!r}, residual {result.residual:.2e})"
            )
        return result.x.reshape((2, n), order="F")


class ProjectedUnicycleBarrierCertificate:
    """``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)`` through points ahead of the robots.

    The unicycle inputs are mapped to the velocities of the points ``projection_distance``
    ahead, those are certified by ``si_certificate`` (whose safety radius is the one between
    the points), and the result is mapped back with the angular limit clipped as in rps.

    Attributes
    ----------
    si_certificate : SingleIntegratorBarrierCertificate
    projection_distance, angular_velocity_limit : float
    """

    def __init__(
        self,
        si_certificate: SingleIntegratorBarrierCertificate,
        *,
        projection_distance: float,
        angular_velocity_limit: float = np.pi,
    ) -> None:
        self.si_certificate = si_certificate
        self.projection_distance = checked_gain("projection_distance", projection_distance)
        self.angular_velocity_limit = checked_gain("angular_velocity_limit", angular_velocity_limit)

    @property
    def name(self) -> str:
        return self.si_certificate.name

    @property
    def safety_radius(self) -> float:
        """Effective safety radius between the certified (projected) points."""
        return self.si_certificate.safety_radius

    @property
    def failures(self) -> int:
        return self.si_certificate.failures

    @property
    def last_problem(self) -> qpsolvers.Problem | None:
        return self.si_certificate.last_problem

    @property
    def last_residual(self) -> float:
        return self.si_certificate.last_residual

    @property
    def last_status(self) -> str:
        return self.si_certificate.last_status

    @property
    def last_result(self) -> QPResult | None:
        return self.si_certificate.last_result

    def reset(self) -> None:
        """Forget the previous answer (see :meth:`BarrierCertificate.reset`)."""
        self.si_certificate.reset()

    def __call__(self, dxu: np.ndarray, x: np.ndarray) -> np.ndarray:
        dxu = checked_array("dxu", dxu, 2)
        x = checked_array("x", x, 3, dxu.shape[1])
        points = project_ahead(x, self.projection_distance)
        dxi = point_velocity(dxu, x, self.projection_distance)
        safe = self.si_certificate.certify(dxi, points)
        return unicycle_for_point_velocity(
            safe, x, self.projection_distance, self.angular_velocity_limit
        )


class WheelSpaceUnicycleBarrierCertificate(BarrierCertificate):
    """``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)`` solving the V2 wheel-space QP.

    See :mod:`robotarium_sim.barriers.wheel_qp`. ``safety_radius`` is the radius between the
    points ``projection_distance`` ahead.
    """

    def __init__(
        self,
        *,
        barrier_gain: float,
        safety_radius: float,
        projection_distance: float,
        magnitude_limit: float,
        boundary_points: object | None,
        wheel_radius: float,
        base_length: float,
        wheel_velocity_limit: float,
        disturbance: float,
        name: str = "create_uni_barrier_certificate_with_boundary",
    ) -> None:
        super().__init__(name)
        self.barrier_gain = checked_gain("barrier_gain", barrier_gain)
        self.safety_radius = checked_gain("safety_radius", safety_radius)
        self.projection_distance = checked_gain("projection_distance", projection_distance)
        self.magnitude_limit = checked_gain("magnitude_limit", magnitude_limit)
        self.boundary = None if boundary_points is None else checked_boundary(boundary_points)
        self.wheel_radius = checked_gain("wheel_radius", wheel_radius)
        self.base_length = checked_gain("base_length", base_length)
        self.wheel_velocity_limit = checked_gain("wheel_velocity_limit", wheel_velocity_limit)
        if not (math.isfinite(float(disturbance)) and float(disturbance) >= 0.0):
            raise ValueError(f"disturbance must be finite and non-negative; got {disturbance!r}")
        self.disturbance = float(disturbance)
        self._wheels = wheel_matrix(self.wheel_radius, self.base_length)
        self.pair_cutoff = wheel_pair_cutoff(
            barrier_gain=self.barrier_gain,
            safety_radius=self.safety_radius,
            projection_distance=self.projection_distance,
            wheel_radius=self.wheel_radius,
            base_length=self.base_length,
            wheel_velocity_limit=self.wheel_velocity_limit,
            disturbance=self.disturbance,
        )

    def __call__(self, dxu: np.ndarray, x: np.ndarray) -> np.ndarray:
        dxu = checked_array("dxu", dxu, 2)
        x = checked_array("x", x, 3, dxu.shape[1])
        self._start()
        n = x.shape[1]
        if n == 0:
            return np.zeros((2, 0))
        points = project_ahead(x, self.projection_distance)
        if self.brake_on_unsafe_start:
            violation = start_violation(points, self.safety_radius, self.boundary)
            if violation is not None:
                return self._brake(n, f"unsafe start: {violation}", stacklevel=3)
        problem = build_unicycle_wheel_qp(
            dxu,
            x,
            barrier_gain=self.barrier_gain,
            safety_radius=self.safety_radius,
            projection_distance=self.projection_distance,
            boundary=self.boundary,
            wheel_radius=self.wheel_radius,
            base_length=self.base_length,
            wheel_velocity_limit=self.wheel_velocity_limit,
            disturbance=self.disturbance,
            magnitude_limit=self.magnitude_limit,
            cutoff=self.pair_cutoff,
        )
        result = self._solve(problem)
        if not result.ok or result.x is None:
            return self._brake(
                n,
                f"QP not solved (status {result.status!r}, residual {result.residual:.2e})",
                stacklevel=3,
            )
        return self._wheels @ result.x.reshape((2, n), order="F")
