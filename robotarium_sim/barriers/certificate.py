"""Barrier certificates as callable objects: validate, build, solve, and brake on failure.

A certificate never returns an unsafe nominal input. When the QP is infeasible, or the solver
fails, or its answer violates a kept constraint by more than the tolerance (or, opt-in, when
the start is already unsafe), it returns zero velocity for every robot, counts the event in
``failures``, reports it to the testbed (:func:`robotarium_sim.events.report_barrier_failure`,
with the details) and warns with
:class:`~robotarium_sim.barriers.failures.BarrierFailureWarning` ``"<name>: QP failed.
Commanding zero velocities."`` (the V2 reference's words). The text is the same every time, so
Python's default filter shows it once per calling line while ``catch_warnings(record=True)``
sees every failure, as with the reference.

Each certificate remembers its last answer and starts the next solve from it (a warm start,
:mod:`robotarium_sim.barriers.solver`): the answers depend on the sequence of calls, but the
same sequence always gives the same bits. ``reset()`` forgets it; ``warm_start = False`` turns
it off.

The certificate on wheel speeds (the differential-drive QP) is
:class:`~robotarium_sim.barriers.wheel_certificate.WheelSpaceUnicycleBarrierCertificate`.
"""

from __future__ import annotations

import math
import warnings
from typing import TypeVar

import numpy as np
import qpsolvers

from robotarium_sim import events, validation
from robotarium_sim.barriers.arrays import checked_array
from robotarium_sim.barriers.failures import BarrierFailureWarning
from robotarium_sim.barriers.qp import (
    build_si_barrier_qp_with_keys,
    scale_to_magnitude,
    si_pair_cutoff,
    si_row_count,
    start_violation,
)
from robotarium_sim.barriers.reference_solve import checked_qp_solver, solve_like_reference
from robotarium_sim.barriers.solver import (
    PRESETS,
    RESIDUAL_TOLERANCE,
    QPResult,
    WarmStart,
    solve_barrier_qp,
)
from robotarium_sim.utilities.transformations import (
    point_velocity,
    project_ahead,
    unicycle_for_point_velocity,
)


def __getattr__(name: str) -> object:
    # The wheel-speed certificate moved to its own module, which imports this one; looked up
    # lazily so that ``from robotarium_sim.barriers.certificate import`` it keeps working.
    if name == "WheelSpaceUnicycleBarrierCertificate":
        from robotarium_sim.barriers import wheel_certificate

        return wheel_certificate.WheelSpaceUnicycleBarrierCertificate
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def checked_gain(name: str, value: float) -> float:
    """``value`` as a finite positive float (:func:`robotarium_sim.validation.real`)."""
    return validation.real(name, value, positive=True)


def checked_count(name: str, value: int) -> int:
    """``value`` as a positive ``int`` (:func:`robotarium_sim.validation.count`)."""
    return validation.count(name, value, positive=True)


def checked_obstacles(obstacles: object) -> np.ndarray:
    """Obstacle points as a float array ``(2, M)``; ``None`` or an empty array give ``M = 0``."""
    if obstacles is None:
        return np.empty((2, 0))
    try:
        array = np.asarray(obstacles, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(
            f"obstacles must be a numeric array (2, M); got {type(obstacles).__name__}"
        ) from error
    if array.size == 0:
        return np.empty((2, 0))
    return checked_array("obstacles", array, 2)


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
    solver : str
        ``"osqp"`` (default): the complete QP's optimum, pruned, sparse and verified
        (:mod:`robotarium_sim.barriers.solver`). ``"cvxopt"``: the reference's own solve,
        cvxopt stopped at rps's tolerances on the complete QP
        (:mod:`robotarium_sim.barriers.reference_solve`); the rps names that the reference
        solves with cvxopt take it by default.
    accept_unconverged : bool
        With ``solver="cvxopt"``: take cvxopt's last iterate whatever its status (classic and
        v1.0.0 rps); ``False`` (default, V2.0.0 rps): a status other than 'optimal' brakes.
    solver_preset : str
        ``"fast"`` (default) or ``"legacy"``, for ``solver="osqp"``
        (:mod:`robotarium_sim.barriers.solver`).
    warm_start : bool
        Start each solve from the previous call's answer (default ``True``). The answer then
        depends on the sequence of calls, deterministically; :meth:`reset` forgets it.
    last_result : QPResult or None
        The latest solver outcome (iterations, duality gap, ...), ``None`` without one.
    warn_once : bool
        ``False`` (the rps names: the reference says it at every failure): a
        `BarrierFailureWarning` at every braking call, which Python's default filter shows
        once per calling line. ``True`` (certificates of our own): only the first failure of
        this certificate warns; every one is counted either way.
    """

    def __init__(self, name: str, tolerance: float = RESIDUAL_TOLERANCE) -> None:
        self.name = name
        self.warn_once = False
        self.tolerance = tolerance
        self.brake_on_unsafe_start = False
        self.solver = "osqp"
        self.accept_unconverged = False
        self.solver_preset = "fast"
        self.warm_start = True
        self.failures = 0
        self.last_problem: qpsolvers.Problem | None = None
        self.last_result: QPResult | None = None
        self.last_residual = math.nan
        self.last_status = ""
        self._memory: WarmStart | None = None

    def reset(self) -> None:
        """Forget the previous answer: the next call starts cold."""
        self._memory = None

    def _brake(
        self, n: int, reason: str, stacklevel: int = 4, what: str = "QP failed"
    ) -> np.ndarray:
        # stacklevel 4 points at the user's call through __call__ -> certify -> _brake.
        self.failures += 1
        self.last_status = reason
        self._memory = None
        # Counted and reported before warning: a filter that turns warnings into errors must
        # not lose the count.
        events.report_barrier_failure(
            f"{self.name}: {reason}; commanding zero velocity to all {n} robots"
        )
        if not (self.warn_once and self.failures > 1):
            warnings.warn(
                f"{self.name}: {what}. Commanding zero velocities.",
                BarrierFailureWarning,
                stacklevel=stacklevel,
            )
        return np.zeros((2, n))

    @property
    def solves_like_reference(self) -> bool:
        """Whether this certificate solves the complete QP with the reference's cvxopt."""
        return checked_qp_solver(self.solver) == "cvxopt"

    def _solve(
        self,
        problem: qpsolvers.Problem,
        keys: np.ndarray | None = None,
        *,
        max_iterations: int | None = None,
    ) -> QPResult:
        if self.solves_like_reference:
            # No warm start: cvxopt's answer has no multipliers here, so _memory is cleared.
            result = solve_like_reference(problem, accept_unconverged=self.accept_unconverged)
        else:
            if self.solver_preset not in PRESETS:
                raise ValueError(
                    f"solver_preset must be one of {PRESETS}; got {self.solver_preset!r}"
                )
            result = solve_barrier_qp(
                problem,
                tolerance=self.tolerance,
                preset=self.solver_preset,
                warm_start=self._memory if self.warm_start else None,
                row_keys=keys,
                max_iterations=max_iterations,
            )
        self.last_problem = problem
        self.last_result = result
        self.last_residual = result.residual
        self.last_status = result.status
        if result.ok and result.x is not None and result.y is not None:
            # Copies: the caller may write into the answer it gets.
            rho = result.rho if result.rho is not None or self._memory is None else self._memory.rho
            self._memory = WarmStart(x=result.x.copy(), y=result.y.copy(), keys=keys, rho=rho)
        else:
            self._memory = None
        return result

    def _start(self) -> None:
        self.last_problem = None
        self.last_result = None
        self.last_residual = math.nan
        self.last_status = ""


CertificateT = TypeVar("CertificateT", bound=BarrierCertificate)


def solved_as(certificate: CertificateT, solver: str) -> CertificateT:
    """``certificate`` solving with ``solver``; with cvxopt, as the classic reference reads
    cvxopt's answer: its last iterate, whatever the status."""
    certificate.solver = checked_qp_solver(solver)
    certificate.accept_unconverged = True
    return certificate


class SingleIntegratorBarrierCertificate(BarrierCertificate):
    """``f(dxi (2, N), x (2, N)) -> dxi_safe (2, N)`` for single-integrator points.

    Parameters
    ----------
    barrier_gain, safety_radius, magnitude_limit : float
        ``gamma``, ``r`` (between points) and the speed limit ``m``.
    boundary_points : array_like, shape (4,), optional
        ``[xmin, xmax, ymin, ymax]``; walls are certified when given.
    name : str
        The rps function name, for messages.
    scale_nominal : bool
        Scale nominal columns longer than ``m`` down to ``m`` before the QP (classic rps;
        default).
    box : bool
        Bound every component of the answer by ``m`` (default). Without a box (classic rps)
        the pruned QP is a relaxation: its answer is accepted only when no component exceeds
        the speed its redundancy tests assumed, else the QP is rebuilt for a larger speed
        (so the answer is always the all-pairs optimum).
    octagon : array_like, shape (8,), optional
        Per-robot speed octagon (:func:`~robotarium_sim.barriers.qp.v2_octagon`, V2 rps);
        replaces the box.
    unsafe_barrier_gain : float, optional
        Gain of the pairs closer than ``r`` (classic ``..._certificate2``).
    state_rows : tuple of int
        Row counts accepted for ``x``: ``(2,)``, or ``(2, 3)`` to take poses too (only the
        first two rows are used, as V2 rps does).
    unchanged_below : int
        With fewer robots than this the nominal input is returned unchanged (V2 rps: 2).
    """

    def __init__(
        self,
        *,
        barrier_gain: float,
        safety_radius: float,
        magnitude_limit: float,
        boundary_points: object | None = None,
        name: str = "create_single_integrator_barrier_certificate",
        scale_nominal: bool = True,
        box: bool = True,
        octagon: object | None = None,
        unsafe_barrier_gain: float | None = None,
        state_rows: tuple[int, ...] = (2,),
        unchanged_below: int = 0,
    ) -> None:
        super().__init__(name)
        self.barrier_gain = checked_gain("barrier_gain", barrier_gain)
        self.safety_radius = checked_gain("safety_radius", safety_radius)
        self.magnitude_limit = checked_gain("magnitude_limit", magnitude_limit)
        self.boundary = None if boundary_points is None else checked_boundary(boundary_points)
        self.scale_nominal = bool(scale_nominal)
        self.box = bool(box)
        self.octagon = None if octagon is None else np.array(octagon, dtype=np.float64)
        if self.octagon is not None and (
            self.octagon.shape != (8,) or not np.all(np.isfinite(self.octagon) & (self.octagon > 0))
        ):
            raise ValueError(f"octagon must be 8 finite positive face offsets; got {octagon!r}")
        self.unsafe_barrier_gain = (
            None
            if unsafe_barrier_gain is None
            else checked_gain("unsafe_barrier_gain", unsafe_barrier_gain)
        )
        self.state_rows = tuple(state_rows)
        self.unchanged_below = int(unchanged_below)
        #: The largest answer component the redundancy tests assume at first.
        self.prune_speed = (
            float(np.max(self.octagon[::2])) if self.octagon is not None else self.magnitude_limit
        )
        #: Pairs farther apart than this can never constrain the QP (see .qp).
        self.pair_cutoff = si_pair_cutoff(self.barrier_gain, self.safety_radius, self.prune_speed)

    @property
    def bounded(self) -> bool:
        """Whether the QP itself bounds every component of the answer (box or octagon)."""
        return self.box or self.octagon is not None

    def __call__(self, dxi: np.ndarray, x: np.ndarray) -> np.ndarray:
        dxi = checked_array("dxi", dxi, 2)
        x = checked_array("x", x, self.state_rows, dxi.shape[1])
        return self.certify(dxi, x[:2])

    def certify(
        self, dxi: np.ndarray, x: np.ndarray, fixed_points: np.ndarray | None = None
    ) -> np.ndarray:
        """:meth:`__call__` on validated float arrays ``(2, N)``.

        ``fixed_points`` (2, M) are static obstacle points each robot keeps the safety radius
        from (they have no velocity in the QP).
        """
        self._start()
        n = x.shape[1]
        if n < self.unchanged_below:
            return np.array(dxi, dtype=np.float64)
        if n == 0:
            return np.zeros((2, 0))
        if self.brake_on_unsafe_start:
            violation = start_violation(x, self.safety_radius, self.boundary)
            if violation is not None:
                return self._brake(n, f"unsafe start: {violation}", what="unsafe start")
        nominal = scale_to_magnitude(dxi, self.magnitude_limit) if self.scale_nominal else dxi
        speed, cutoff = self.prune_speed, self.pair_cutoff
        if not self.bounded:
            top = float(np.max(np.abs(nominal)))
            if top > speed:
                speed, cutoff = top, si_pair_cutoff(self.barrier_gain, self.safety_radius, top)
        complete = si_row_count(n, boundary=self.boundary is not None, octagon=False)
        if fixed_points is not None:
            complete += n * fixed_points.shape[1]
        while True:
            problem, keys = build_si_barrier_qp_with_keys(
                nominal,
                x,
                barrier_gain=self.barrier_gain,
                safety_radius=self.safety_radius,
                magnitude_limit=self.magnitude_limit,
                boundary=self.boundary,
                prune=not self.solves_like_reference,
                cutoff=cutoff,
                box=self.box,
                octagon=self.octagon,
                unsafe_barrier_gain=self.unsafe_barrier_gain,
                prune_speed=speed,
                fixed_points=fixed_points,
            )
            result = self._solve(problem, keys)
            if not result.ok or result.x is None:
                return self._brake(
                    n, f"QP failed (status {result.status!r}, residual {result.residual:.2e})"
                )
            if self.bounded or keys.size >= complete:
                break
            # No box: the rows dropped hold for answers within `speed` only (see .qp).
            top = float(np.max(np.abs(result.x)))
            if top <= speed:
                break
            speed = max(2.0 * speed, top)
            cutoff = si_pair_cutoff(self.barrier_gain, self.safety_radius, speed)
        return result.x.reshape((2, n), order="F")


class ProjectedUnicycleBarrierCertificate:
    """``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)`` through points ahead of the robots.

    The unicycle inputs are mapped to the velocities of the points ``projection_distance``
    ahead, those are certified by ``si_certificate`` (whose safety radius is the one between
    the points), and the result is mapped back with ``w`` clipped to
    ``angular_velocity_limit`` (classic rps: pi; V2 rps: no clip, ``math.inf``).

    With ``accepts_obstacles`` the call takes ``obstacles`` (2, M) points. By default they are
    certified as extra single integrators with zero nominal velocity, as V2 rps does: the QP
    gives them velocities too (they share the walls, the speed limit and pairs among
    themselves), so the change it asks of a robot is about half of what a static obstacle
    needs, and a robot driven at an obstacle comes much closer than the safety radius. With
    ``static_obstacles`` they are fixed points each robot keeps the safety radius from.

    Attributes
    ----------
    si_certificate : SingleIntegratorBarrierCertificate
    projection_distance, angular_velocity_limit : float
    unchanged_below : int
        With fewer robots the nominal input is returned unchanged (V2 rps: 2).
    accepts_obstacles : bool
    """

    def __init__(
        self,
        si_certificate: SingleIntegratorBarrierCertificate,
        *,
        projection_distance: float,
        angular_velocity_limit: float = np.pi,
        unchanged_below: int = 0,
        accepts_obstacles: bool = False,
        static_obstacles: bool = False,
    ) -> None:
        self.si_certificate = si_certificate
        self.projection_distance = checked_gain("projection_distance", projection_distance)
        if not (float(angular_velocity_limit) > 0.0):  # inf allowed: no clip
            raise ValueError(
                f"angular_velocity_limit must be positive; got {angular_velocity_limit!r}"
            )
        self.angular_velocity_limit = float(angular_velocity_limit)
        self.unchanged_below = int(unchanged_below)
        self.accepts_obstacles = bool(accepts_obstacles)
        self.static_obstacles = bool(static_obstacles)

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

    def __call__(self, dxu: np.ndarray, x: np.ndarray, obstacles: object = None) -> np.ndarray:
        if obstacles is not None and not self.accepts_obstacles:
            raise TypeError(f"the certificate of {self.name} takes no obstacles argument")
        dxu = checked_array("dxu", dxu, 2)
        x = checked_array("x", x, 3, dxu.shape[1])
        n = x.shape[1]
        if n < self.unchanged_below:
            return dxu.copy()
        points = project_ahead(x, self.projection_distance)
        dxi = point_velocity(dxu, x, self.projection_distance)
        fixed = checked_obstacles(obstacles)
        if self.static_obstacles:
            safe = self.si_certificate.certify(dxi, points, fixed)
        else:
            if fixed.shape[1]:
                points = np.hstack((points, fixed))
                dxi = np.hstack((dxi, np.zeros_like(fixed)))
            safe = self.si_certificate.certify(dxi, points)[:, :n]
        return unicycle_for_point_velocity(
            safe, x, self.projection_distance, self.angular_velocity_limit
        )
