"""The body-safe unicycle certificate: validate, shape (liveness), build, solve, relax or brake.

``certificate(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)``; the QP and why it is enough are
in :mod:`robotarium_sim.barriers.body_safe`, the deadlock rule in
:mod:`robotarium_sim.barriers.liveness`.

When the QP is infeasible
    In the safe set it never is (``u = 0`` is feasible). From an unsafe start or after a push
    the recovery rows of the violated pairs and walls can conflict (a robot wedged between
    several that are too close). With ``relax_infeasible`` (default) the certificate then
    solves the QP with a slack on each violated row only, under an exact penalty
    (:func:`~robotarium_sim.barriers.body_safe_fallbacks.relaxed_problem`): every safe pair and wall
    stays certified and the violated ones separate as fast as the jam allows; where the
    strict QP is feasible its answer comes out (every slack 0). That QP is solved at once when
    some row is violated by more than ``safety_margin`` (covering discs overlapping: an unsafe
    start, a push), so no time goes into proving the strict QP infeasible; rows inside the
    margin only (the physics' few millimetres of overshoot, every other step on PyBullet) keep
    the strict QP, warm-started, and are relaxed only if it fails. A call whose answer used a
    slack is counted in ``relaxations`` and warned once per certificate
    (:class:`RelaxedCertificateWarning`). When the solver finds no answer, or the strict QP is
    infeasible without ``relax_infeasible``, the certificate brakes: zero velocity for every
    robot, counted in ``failures`` every time, reported to the testbed and warned once per
    certificate (:class:`~robotarium_sim.barriers.failures.BarrierFailureWarning`).

When the solver stops unfinished: holding robots
    In a packed crowd the strict QP of a safe configuration (every right side >= 0, many of
    them 0: pairs at the dead zone) can take ADMM more iterations than a 33 ms step allows
    (3,000-12,000 measured at 200 robots on PyBullet); braking every robot then stalls the
    crowd, and the next solve starts cold. So the strict QP gets ``max_iterations``
    (:data:`BODY_SAFE_MAX_ITERATIONS` by default; ``None``: the solver's own caps, 2,000 warm
    then 4,000 cold), and when no iterate passed within them the answer is made of the
    solver's last iterate
    (:func:`~robotarium_sim.barriers.body_safe_fallbacks.hold_until_feasible`): every robot of a row
    it violates is held (rim speeds 0), again until no row is violated.
    As ``u = 0`` satisfies every row of that QP, this ends with an answer that satisfies
    every row to the tolerance, certified like any other; only optimality is given up. Such
    calls are counted in ``holds`` (robots in ``held_robot_steps``) and warned once
    (:class:`HeldRobotsWarning`); the next solve starts from the held answer with the stopped
    solver's multipliers. The relaxed QP (violated rows) keeps the solver's own caps, since
    holding cannot answer it.
"""

from __future__ import annotations

import warnings

import numpy as np

from robotarium_sim import validation
from robotarium_sim.barriers.arrays import checked_array
from robotarium_sim.barriers.body_safe import (
    BodySafeQP,
    build_body_safe_qp,
    covering_disc,
    pair_cutoff,
    rim_matrix,
)
from robotarium_sim.barriers.body_safe_fallbacks import hold_until_feasible, relaxed_problem
from robotarium_sim.barriers.certificate import BarrierCertificate, checked_boundary, checked_gain
from robotarium_sim.barriers.liveness import DeadlockBreaker
from robotarium_sim.barriers.solution import QPResult, WarmStart

#: Default cap on the solver's iterations for the strict QP: a call must fit in the testbed's
#: 33 ms step. Measured (benchmarks/crowd.py, 200 robots on PyBullet, a busy machine): p95
#: 36 ms per call at 400, 50 ms at 700, 66 ms at 1,000, 447 ms without a cap (up to 6,000
#: iterations); the crowd's progress is the same within 0.05 (it is jammed, README).
BODY_SAFE_MAX_ITERATIONS = 400

#: Rows of the answer with less slack than this (m/s) count as active for the liveness rule.
ACTIVE_SLACK = 1e-5


class RelaxedCertificateWarning(RuntimeWarning):
    """The body-safe certificate relaxed the recovery rows of violated pairs or walls.

    Raised at most once per certificate; every event is counted in ``relaxations``.
    """


class HeldRobotsWarning(RuntimeWarning):
    """The body-safe certificate's solver stopped unfinished; some robots were held in place.

    Raised at most once per certificate; every event is counted in ``holds``.
    """


class BodySafeUnicycleCertificate(BarrierCertificate):
    """``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)`` keeping bodies apart, wheel-aware.

    Parameters
    ----------
    barrier_gain : float
        ``gamma`` of the linear class-K function, 1/s.
    recovery_speed : float
        ``kappa``: the class-K function's floor in violation, m/s.
    safety_margin : float
        Added to the covering discs' distance, m.
    body_radius, collision_offset, collision_diameter : float
        The body disc and the testbed's collision rule, m (define the covering disc).
    boundary_points : array_like, shape (4,), optional
        ``[xmin, xmax, ymin, ymax]``; ``None``: no walls.
    boundary_margin : float, optional
        How far inside the boundary the covering centres stay, m; ``None``: the covering
        radius (the covering disc stays inside).
    wheel_radius, base_length, wheel_velocity_limit, angular_velocity_limit : float
        Drive geometry (m), wheel limit (rad/s) and the turn rate the testbed cuts at (rad/s).
    liveness : bool
        Apply the deadlock rule of :mod:`robotarium_sim.barriers.liveness`.
    time_step : float
        Seconds between calls (for the liveness rule's clocks).
    relax_infeasible : bool
        Relax violated rows instead of braking when the QP is infeasible (module docstring).
    relaxation_weight : float
        Exact-penalty weight of the slacks of a relaxed QP (m/s of objective per m/s).
    max_iterations : int or None
        Cap on the solver's iterations for the strict QP; an unfinished one is answered by
        holding robots (module docstring). ``None``: the solver's own caps. The relaxed QP
        (violated rows) always has the solver's own caps: holding cannot answer it.
    name : str
        The function that created it (for messages).

    Attributes
    ----------
    covering_offset, covering_radius : float
        The covering disc: its centre ahead of the robot's centre and its radius, m.
    safety_radius : float
        The certified distance between covering centres, ``2 covering_radius + margin``.
    relaxations : int
        Calls answered by the relaxed QP.
    holds : int
        Calls answered by holding robots in place (the solver stopped unfinished).
    held_robot_steps : int
        Robots held, summed over calls.
    violation_steps : numpy.ndarray of int, shape (N,)
        Calls in which each robot's covering disc overlapped another's, or its covering
        centre was more than ``safety_margin`` past the boundary margin.
    breaker : DeadlockBreaker or None
        The liveness rule's state (``None`` without ``liveness``).
    last_pair_active : numpy.ndarray of bool, shape (N,)
        Robots with an active pair row in the latest answer.
    """

    def __init__(
        self,
        *,
        barrier_gain: float,
        recovery_speed: float,
        safety_margin: float,
        body_radius: float,
        collision_offset: float,
        collision_diameter: float,
        boundary_points: object | None,
        boundary_margin: float | None,
        wheel_radius: float,
        base_length: float,
        wheel_velocity_limit: float,
        angular_velocity_limit: float,
        liveness: bool,
        time_step: float,
        relax_infeasible: bool,
        relaxation_weight: float,
        max_iterations: int | None = None,
        name: str = "create_body_safe_unicycle_certificate",
    ) -> None:
        super().__init__(name)
        self.warn_once = True  # ours: warned once per certificate, counted every time
        self.barrier_gain = checked_gain("barrier_gain", barrier_gain)
        self.recovery_speed = checked_gain("recovery_speed", recovery_speed)
        self.safety_margin = validation.real("safety_margin", safety_margin, nonnegative=True)
        self.body_radius = checked_gain("body_radius", body_radius)
        self.collision_offset = validation.real(
            "collision_offset", collision_offset, nonnegative=True
        )
        self.collision_diameter = checked_gain("collision_diameter", collision_diameter)
        offset, radius = covering_disc(
            self.body_radius, self.collision_offset, self.collision_diameter
        )
        if offset <= 0.0:
            raise ValueError(
                "collision_offset, collision_diameter, body_radius: the covering disc's centre "
                f"must lie ahead of the robot's centre (got {offset:g} m); the centre itself "
                "is not fully actuated"
            )
        self.covering_offset, self.covering_radius = offset, radius
        self.safety_radius = 2.0 * radius + self.safety_margin
        #: Rows less than this deep only forbid further approach (half the margin: a physics
        #: overshoot of a few millimetres never asks for a separation the jam cannot give).
        self.dead_zone = 0.5 * self.safety_margin
        self.boundary = None if boundary_points is None else checked_boundary(boundary_points)
        self.boundary_margin = (
            radius
            if boundary_margin is None
            else validation.real("boundary_margin", boundary_margin, nonnegative=True)
        )
        if self.boundary is not None and (
            self.boundary[1] - self.boundary[0] <= 2.0 * self.boundary_margin
            or self.boundary[3] - self.boundary[2] <= 2.0 * self.boundary_margin
        ):
            raise ValueError(
                f"boundary_points {self.boundary.tolist()} leave no room inside the boundary "
                f"margin {self.boundary_margin:g} m"
            )
        self.wheel_radius = checked_gain("wheel_radius", wheel_radius)
        self.base_length = checked_gain("base_length", base_length)
        self.wheel_velocity_limit = checked_gain("wheel_velocity_limit", wheel_velocity_limit)
        self.angular_velocity_limit = checked_gain("angular_velocity_limit", angular_velocity_limit)
        self.rim_limit = self.wheel_radius * self.wheel_velocity_limit
        self.relax_infeasible = bool(relax_infeasible)
        self.relaxation_weight = checked_gain("relaxation_weight", relaxation_weight)
        self.breaker = DeadlockBreaker(time_step=time_step) if liveness else None
        self.pair_cutoff = pair_cutoff(
            self.barrier_gain, self.safety_radius, offset, self.base_length, self.rim_limit
        )
        self.max_iterations = max_iterations
        self.relaxations = 0
        self.holds = 0
        self.held_robot_steps = 0
        self._hold_warned = False
        self.violation_steps = np.zeros(0, dtype=np.int64)
        self.last_pair_active = np.zeros(0, dtype=bool)
        self.last_built: BodySafeQP | None = None
        self._relax_warned = False
        self._rim = rim_matrix(self.base_length)

    def reset(self) -> None:
        """Forget the previous answer and the liveness rule's state."""
        super().reset()
        if self.breaker is not None:
            self.breaker.reset()

    def __call__(self, dxu: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxu = checked_array("dxu", dxu, 2)
        poses = checked_array("poses", poses, 3, dxu.shape[1])
        self._start()
        n = poses.shape[1]
        if self.violation_steps.size != n:
            self.violation_steps = np.zeros(n, dtype=np.int64)
        if n == 0:
            return np.zeros((2, 0))
        nominal = dxu if self.breaker is None else self.breaker.shape(dxu, poses)
        built = build_body_safe_qp(
            nominal,
            poses,
            gain=self.barrier_gain,
            recovery_speed=self.recovery_speed,
            radius=self.safety_radius,
            offset=self.covering_offset,
            boundary=self.boundary,
            wall_margin=self.boundary_margin,
            base_length=self.base_length,
            rim_limit=self.rim_limit,
            angular_limit=self.angular_velocity_limit,
            turn_row_slack=self.tolerance,
            dead_zone=self.dead_zone,
            cutoff=self.pair_cutoff,
        )
        self.last_built = built
        # Rows with a negative right side (deeper than the dead zone): the only ones that can
        # make the QP infeasible.
        depth = np.concatenate((built.pair_h, built.wall_h))
        violated = np.flatnonzero(depth < -self.dead_zone)
        self._count_violations(built, n)
        answer: np.ndarray | None = None
        relax = self.relax_infeasible and violated.size > 0
        if relax and self._deeply_violated(built):
            result = self._relaxed(built, violated)
        else:
            result = self._solve(built.problem, built.keys, max_iterations=self.max_iterations)
            if relax and not (result.ok and result.x is not None):
                result = self._relaxed(built, violated)
        if result.ok and result.x is not None:
            answer = result.x
        elif violated.size == 0:
            answer = self._held(built, result)
        if answer is None:
            self.last_pair_active = np.zeros(n, dtype=bool)
            return self._brake(
                n,
                f"QP not solved (status {result.status!r}, residual {result.residual:.2e})",
                stacklevel=3,
            )
        u = answer[: 2 * n]
        self.last_pair_active = self._pair_active(built, u, n)
        safe = self._rim @ u.reshape((2, n), order="F")
        if self.breaker is not None:
            self.breaker.update(dxu, nominal, safe, poses, self.last_pair_active)
        return safe

    def _relaxed(self, built: BodySafeQP, violated: np.ndarray) -> QPResult:
        problem = relaxed_problem(built, violated, self.relaxation_weight)
        n_u, extra = built.u_nominal.size, violated.size
        memory = self._memory
        if memory is not None and memory.y is not None and memory.x.size == n_u:
            # The previous answer, with zero slacks, warm-starts the relaxed QP.
            self._memory = WarmStart(
                x=np.concatenate((memory.x, np.zeros(extra))),
                y=np.concatenate((memory.y, np.zeros(extra))),
                keys=memory.keys,
                rho=memory.rho,
            )
        result = self._solve(problem, built.keys)
        memory = self._memory
        if memory is not None and memory.y is not None and memory.x.size == n_u + extra:
            # Kept without the slacks, so that the next (strict or relaxed) QP can start there.
            rows = memory.y.size - (n_u + extra)
            self._memory = WarmStart(
                x=memory.x[:n_u].copy(),
                y=np.concatenate((memory.y[:rows], memory.y[rows : rows + n_u])),
                keys=memory.keys,
                rho=memory.rho,
            )
        if not result.ok or result.x is None:
            return result
        used = int(np.count_nonzero(result.x[built.u_nominal.size :] > self.tolerance))
        if used:
            self.relaxations += 1
            if not self._relax_warned:
                self._relax_warned = True
                warnings.warn(
                    f"{self.name}: the recovery rows of {used} of {violated.size} violated "
                    "pair(s)/wall(s) could not all hold; they were relaxed, every other row "
                    "held (further relaxations of this certificate are counted in "
                    "`relaxations`, not warned)",
                    RelaxedCertificateWarning,
                    stacklevel=3,
                )
        return result

    def _held(self, built: BodySafeQP, result: QPResult) -> np.ndarray | None:
        """The unfinished strict QP answered by holding robots (module docstring)."""
        stopped = result.stopped_at
        start = built.u_nominal if stopped is None else stopped.x[: built.u_nominal.size]
        found = hold_until_feasible(built.problem, start, self.tolerance)
        if found is None:
            return None
        answer, held = found
        self.holds += 1
        self.held_robot_steps += int(np.count_nonzero(held))
        if stopped is not None and stopped.x.size == answer.size:
            # The next solve starts here, with the stopped solver's multipliers.
            self._memory = WarmStart(x=answer.copy(), y=stopped.y, keys=built.keys, rho=stopped.rho)
        if not self._hold_warned:
            self._hold_warned = True
            warnings.warn(
                f"{self.name}: the QP was not solved within its iteration cap; "
                f"{int(np.count_nonzero(held))} robot(s) of rows the solver's last iterate "
                "violated were held in place and every row holds (further holds of this "
                "certificate are counted in `holds`, not warned)",
                HeldRobotsWarning,
                stacklevel=3,
            )
        return answer

    def _deeply_violated(self, built: BodySafeQP) -> bool:
        """Some row deeper than the margin (not a sampled-data or tracking overshoot)."""
        depth = -self.safety_margin
        return bool(np.any(built.pair_h < depth) or np.any(built.wall_h < depth))

    def _pair_active(self, built: BodySafeQP, u: np.ndarray, n: int) -> np.ndarray:
        active = np.zeros(n, dtype=bool)
        k = built.pairs.shape[0]
        problem = built.problem
        if k == 0 or problem.G is None or problem.h is None:
            return active
        slack = problem.h[:k] - problem.G[:k] @ u
        rows = built.pairs[slack <= ACTIVE_SLACK]
        active[rows.ravel()] = True
        return active

    def _count_violations(self, built: BodySafeQP, n: int) -> None:
        # Overlapping covering discs, or a covering centre past the boundary margin: the
        # certified distance less its margin (sampled-data overshoots of the margin are not
        # violations).
        pairs = built.pairs[built.pair_h < -self.safety_margin]
        walls = built.wall_robots[built.wall_h < -self.safety_margin]
        if pairs.size or walls.size:
            hit = np.zeros(n, dtype=bool)
            hit[pairs.ravel()] = True
            hit[walls] = True
            self.violation_steps += hit
