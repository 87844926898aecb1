"""Barrier certificates with the rps names and defaults: classic rps 1.x and v1.0.0 (the same
module in both), plus the V2 names.

Each ``create_*`` function returns a certificate object, called as the reference's closure is
(``f(dxi, x)``, ``f(dxu, x)``, ``f(dxu, x, obstacles=np.empty(0))``), with ``failures`` (calls
that braked), ``safety_radius`` (the effective radius between the certified points),
``last_problem`` (the ``qpsolvers.Problem`` of the latest call), ``last_residual`` and
``last_status``. The V2 names (``create_si_barrier_certificate``, ``..._with_boundary``,
``create_uni_barrier_certificate``, ``..._with_boundary``, ``_solve_qp``) are those of
:mod:`robotarium_sim.v2.utilities.barrier_certificates`, re-exported: V2 signatures, defaults
and behaviour (no classic function has a V2 name).

What they certify (classic 5f4b290 and v1.0.0 8f00bdc), and how we differ
-------------------------------------------------------------------------
:func:`create_single_integrator_barrier_certificate` (``barrier_gain=100,
safety_radius=0.17, magnitude_limit=0.2``), ``f(dxi (2, N), x (2, N))``
    Nominal columns longer than ``magnitude_limit`` are first scaled to it; then
    ``min ||u - dxi||^2`` subject to the pairs
    ``-2 (x_i - x_j)^T (u_i - u_j) <= gamma (||x_i - x_j||^2 - r^2)^3``. Nothing else bounds
    the answer (a robot pushed by its neighbours may exceed ``magnitude_limit``), as in the
    reference. Opt-in, keyword-only ``bound_components=True``: also bound every component
    by ``magnitude_limit`` (a box).
:func:`create_single_integrator_barrier_certificate_with_boundary` (``...,
boundary_points=[-1.6, 1.6, -1.0, 1.0]``)
    Plus the walls ``+-u <= 0.4 gamma (distance to the wall - r / 2)^3``.
:func:`create_single_integrator_barrier_certificate2` (``barrier_gain=100,
unsafe_barrier_gain=1e6, safety_radius=0.17, magnitude_limit=0.2``)
    As the first, with ``unsafe_barrier_gain`` for the pairs already closer than ``r``.
:func:`create_unicycle_barrier_certificate` (``barrier_gain=100, safety_radius=0.12,
projection_distance=0.05, magnitude_limit=0.2``), ``f(dxu (2, N), poses (3, N))``
    The points ``projection_distance`` ahead are certified by the single-integrator
    certificate with radius ``safety_radius + projection_distance`` and its default speed
    limit 0.2 m/s: the reference ignores this ``magnitude_limit`` (opt-in, keyword-only
    ``apply_magnitude_limit=True`` passes it on); the answer is mapped back with ``w``
    clipped to pi, as rps's ``create_si_to_uni_mapping``. ``bound_components`` as above.
:func:`create_unicycle_barrier_certificate_with_boundary` (``..., boundary_points``)
    The same through the certificate with boundary.
:func:`create_unicycle_barrier_certificate2` (``barrier_gain=500, unsafe_barrier_gain=1e6,
safety_radius=0.12, projection_distance=0.05, magnitude_limit=0.2``)
    The same through :func:`create_single_integrator_barrier_certificate2`.
:func:`create_unicycle_differential_drive_barrier_certificate` (``max_num_obstacle_points=100,
max_num_robots=30, disturbance=5, wheel_vel_limit=12.5, base_length=0.105,
wheel_radius=0.016, projection_distance=0.05, barrier_gain=150, safety_radius=0.17``),
``f(dxu, x, obstacles=np.empty(0))``
    The wheel-speed QP (:mod:`robotarium_sim.barriers.wheel_qp`): minimise the change of
    ``v`` and ``projection_distance * w`` over wheel speeds within ``wheel_vel_limit``,
    keeping the projected points ``safety_radius`` apart and ``safety_radius`` from each
    obstacle point ``(2, M)``, robust to a wheel-speed disturbance of ``disturbance`` rad/s
    per wheel. More than ``max_num_robots`` robots or ``max_num_obstacle_points`` obstacle
    points raise ``ValueError`` (the reference's preallocated matrices fail there).
:func:`create_unicycle_differential_drive_barrier_certificate_with_boundary` (``...,
boundary_points=[-1.6, 1.6, -1.0, 1.0]``)
    Plus walls on the projected points (``r / 2`` inside, no disturbance margin).

The two differential-drive functions are defined in
:mod:`robotarium_sim.utilities.wheel_certificates` and re-exported here.
``rps.utilities.barrier_certificates2.create_robust_barriers`` is the differential-drive
certificate again (:mod:`robotarium_sim.utilities.barrier_certificates2`).

How they solve
    The names the reference solves with cvxopt (all but
    ``create_unicycle_differential_drive_barrier_certificate`` and ``create_robust_barriers``,
    which use quadprog) do so here too by default: cvxopt stopped at rps's ``reltol =
    feastol = 1e-2`` and 50 iterations, on the complete QP, cvxopt's last iterate taken
    whatever its status (:mod:`robotarium_sim.barriers.reference_solve`; options are passed
    per call, the reference sets them globally at import). That stop lies inside the safe set,
    short of the constraints, so robots brake earlier than at the optimum, as on the
    reference. Opt-in, keyword-only ``solver="osqp"``: the QP sparse and pruned (pairs, walls
    and obstacle points that cannot bind are left out; without a box the answer is checked
    against what was left out and the QP rebuilt when needed, so the answer is always the
    all-pairs optimum), solved with OSQP to a verified residual of 1e-6 and duality gap of
    1e-6. The quadprog names always solve that way (quadprog's answer is the exact optimum).

Deliberate differences from the reference (all names)
    * When the QP is infeasible or not solved (OSQP), or cvxopt raises (a singular KKT
      system), every robot brakes (zero velocity), the event is counted (``failures``, the
      testbed's report) and warned (``BarrierFailureWarning``, ``"<name>: QP failed.
      Commanding zero velocities."``, the V2 reference's words). The classic reference has no
      such path: it raises, from cvxopt or from quadprog ("constraints are inconsistent").
    * Inputs are never modified (the reference scales ``dxi`` in place); arguments are
      validated with ``ValueError`` naming the argument (``TypeError`` for a non-integer
      ``max_num_*`` or a missing ``obstacles``) instead of ``assert``. Values the reference's
      asserts reject but that make sense are accepted: ``safety_radius`` below 0.12 m and
      ``magnitude_limit`` above 0.2 m/s (a script the reference runs, runs the same here).
    * Every answer is a float ``numpy.ndarray`` (2, N): the reference returns ``np.matrix``
      from ``create_unicycle_differential_drive_barrier_certificate``.
    * The differential-drive certificate with boundary certifies obstacle points as the one
      without boundary does; the reference's version computes their rows from the wrong
      variables and raises ``ValueError`` for any non-empty ``obstacles``.
    * Classic 5f4b290's ``create_robust_barriers`` prints the quadprog time on every call;
      v1.0.0 does not, nor do we. v1.0.0's
      ``create_unicycle_differential_drive_barrier_certificate`` calls quadprog without
      importing it (a ``NameError`` there); here it works as in the classic release.
    * With ``solver="osqp"`` each certificate starts its solve from its previous answer
      (deterministically; the same calls give the same bits; ``reset()`` forgets it).

A star import (``from rps.utilities.barrier_certificates import *``) also gives rps's
transformations (``create_si_to_uni_mapping``, ...) and ``np``, as the reference's does.
"""

from __future__ import annotations

import numpy as np

from robotarium_sim import validation
from robotarium_sim.barriers.body_safe import BODY_RADIUS
from robotarium_sim.barriers.body_safe_certificate import (
    BODY_SAFE_MAX_ITERATIONS,
    BodySafeUnicycleCertificate,
)
from robotarium_sim.barriers.certificate import (
    ProjectedUnicycleBarrierCertificate,
    SingleIntegratorBarrierCertificate,
    checked_gain,
    solved_as,
)
from robotarium_sim.barriers.failures import BarrierFailureWarning
from robotarium_sim.barriers.min_change import solve_min_change_qp
from robotarium_sim.barriers.wheel_certificate import (
    WheelSpaceUnicycleBarrierCertificate as WheelSpaceUnicycleBarrierCertificate,
)
from robotarium_sim.constants import (
    ARENA,
    BASE_LENGTH,
    COLLISION_CHECK_OFFSET,
    COLLISION_DIAMETER,
    MAX_ANGULAR_VELOCITY,
    MAX_LINEAR_VELOCITY,
    MAX_WHEEL_SPEED,
    TIME_STEP,
    WHEEL_RADIUS,
)
from robotarium_sim.utilities.transformations import (
    create_si_to_uni_dynamics,
    create_si_to_uni_dynamics_with_backwards_motion,
    create_si_to_uni_mapping,
    create_uni_to_si_dynamics,
)
from robotarium_sim.utilities.wheel_certificates import (
    create_unicycle_differential_drive_barrier_certificate,
    create_unicycle_differential_drive_barrier_certificate_with_boundary,
)
from robotarium_sim.v2.utilities.barrier_certificates import (
    create_si_barrier_certificate,
    create_si_barrier_certificate_with_boundary,
    create_uni_barrier_certificate,
    create_uni_barrier_certificate_with_boundary,
)

__all__ = [
    "BarrierFailureWarning",
    "create_body_safe_unicycle_certificate",
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_single_integrator_barrier_certificate",
    "create_single_integrator_barrier_certificate2",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
    "create_uni_to_si_dynamics",
    "create_unicycle_barrier_certificate",
    "create_unicycle_barrier_certificate2",
    "create_unicycle_barrier_certificate_with_boundary",
    "create_unicycle_differential_drive_barrier_certificate",
    "create_unicycle_differential_drive_barrier_certificate_with_boundary",
    "np",
]

#: The arena ``[xmin, xmax, ymin, ymax]``; a tuple so that no default can be mutated.
DEFAULT_BOUNDARY = ARENA

#: V2 rps's QP helper (V2 scripts import it from here while the shim maps them to this module).
_solve_qp = solve_min_change_qp


def _si(
    name: str,
    barrier_gain: float,
    safety_radius: float,
    magnitude_limit: float,
    boundary_points: object | None,
    bound_components: bool,
    solver: str,
    unsafe_barrier_gain: float | None = None,
) -> SingleIntegratorBarrierCertificate:
    certificate = SingleIntegratorBarrierCertificate(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        magnitude_limit=magnitude_limit,
        boundary_points=boundary_points,
        name=name,
        scale_nominal=True,
        box=bound_components,
        unsafe_barrier_gain=unsafe_barrier_gain,
    )
    return solved_as(certificate, solver)


def _projected(
    name: str,
    barrier_gain: float,
    safety_radius: float,
    projection_distance: float,
    magnitude_limit: float,
    boundary_points: object | None,
    apply_magnitude_limit: bool,
    bound_components: bool,
    solver: str,
    unsafe_barrier_gain: float | None = None,
) -> ProjectedUnicycleBarrierCertificate:
    projection_distance = checked_gain("projection_distance", projection_distance)
    limit = checked_gain("magnitude_limit", magnitude_limit)
    inner = _si(
        name,
        barrier_gain,
        checked_gain("safety_radius", safety_radius) + projection_distance,
        limit if apply_magnitude_limit else MAX_LINEAR_VELOCITY,
        boundary_points,
        bound_components,
        solver,
        unsafe_barrier_gain,
    )
    return ProjectedUnicycleBarrierCertificate(inner, projection_distance=projection_distance)


def create_single_integrator_barrier_certificate(
    barrier_gain: float = 100,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
    *,
    bound_components: bool = False,
    solver: str = "cvxopt",
) -> SingleIntegratorBarrierCertificate:
    """Certificate ``f(dxi (2, N), x (2, N)) -> dxi_safe (2, N)`` keeping points apart.

    Parameters
    ----------
    barrier_gain, safety_radius, magnitude_limit : float
        ``gamma``, the radius between points, and the speed the nominal input is scaled to.
    bound_components : bool, keyword-only
        Opt-in: also bound every component of the answer by ``magnitude_limit``.
    solver : {"cvxopt", "osqp"}, keyword-only
        ``"cvxopt"`` (default): the reference's solve, cvxopt stopped at rps's tolerances on
        the complete QP, its last iterate taken whatever the status
        (:mod:`robotarium_sim.barriers.reference_solve`). Opt-in ``"osqp"``: the QP's optimum,
        verified to a residual and a duality gap of 1e-6.
    """
    return _si(
        "create_single_integrator_barrier_certificate",
        barrier_gain,
        safety_radius,
        magnitude_limit,
        None,
        bound_components,
        solver,
    )


def create_single_integrator_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
    boundary_points: object = DEFAULT_BOUNDARY,
    *,
    bound_components: bool = False,
    solver: str = "cvxopt",
) -> SingleIntegratorBarrierCertificate:
    """As :func:`create_single_integrator_barrier_certificate`, plus the rectangle
    ``boundary_points = [xmin, xmax, ymin, ymax]`` (points stay ``r / 2`` inside it)."""
    return _si(
        "create_single_integrator_barrier_certificate_with_boundary",
        barrier_gain,
        safety_radius,
        magnitude_limit,
        boundary_points,
        bound_components,
        solver,
    )


def create_single_integrator_barrier_certificate2(
    barrier_gain: float = 100,
    unsafe_barrier_gain: float = 1e6,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
    *,
    bound_components: bool = False,
    solver: str = "cvxopt",
) -> SingleIntegratorBarrierCertificate:
    """As :func:`create_single_integrator_barrier_certificate`, with ``unsafe_barrier_gain``
    for the pairs already closer than ``safety_radius`` (they are pushed apart harder)."""
    return _si(
        "create_single_integrator_barrier_certificate2",
        barrier_gain,
        safety_radius,
        magnitude_limit,
        None,
        bound_components,
        solver,
        unsafe_barrier_gain=checked_gain("unsafe_barrier_gain", unsafe_barrier_gain),
    )


def create_unicycle_barrier_certificate(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
    *,
    apply_magnitude_limit: bool = False,
    bound_components: bool = False,
    solver: str = "cvxopt",
) -> ProjectedUnicycleBarrierCertificate:
    """Certificate ``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)`` (rps 1.x).

    Certifies the points ``projection_distance`` ahead with radius
    ``safety_radius + projection_distance`` (module docstring).

    Parameters
    ----------
    apply_magnitude_limit : bool, keyword-only
        Opt-in: scale the points' nominal velocities to ``magnitude_limit`` (default: to
        0.2 m/s whatever ``magnitude_limit`` is, as the reference).
    bound_components : bool, keyword-only
        Opt-in: bound every component of the points' velocities by that limit too.
    solver : {"cvxopt", "osqp"}, keyword-only
        As for :func:`create_single_integrator_barrier_certificate`.
    """
    return _projected(
        "create_unicycle_barrier_certificate",
        barrier_gain,
        safety_radius,
        projection_distance,
        magnitude_limit,
        None,
        apply_magnitude_limit,
        bound_components,
        solver,
    )


def create_unicycle_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
    boundary_points: object = DEFAULT_BOUNDARY,
    *,
    apply_magnitude_limit: bool = False,
    bound_components: bool = False,
    solver: str = "cvxopt",
) -> ProjectedUnicycleBarrierCertificate:
    """As :func:`create_unicycle_barrier_certificate`, plus walls on the projected points."""
    return _projected(
        "create_unicycle_barrier_certificate_with_boundary",
        barrier_gain,
        safety_radius,
        projection_distance,
        magnitude_limit,
        boundary_points,
        apply_magnitude_limit,
        bound_components,
        solver,
    )


def create_unicycle_barrier_certificate2(
    barrier_gain: float = 500,
    unsafe_barrier_gain: float = 1e6,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
    *,
    apply_magnitude_limit: bool = False,
    bound_components: bool = False,
    solver: str = "cvxopt",
) -> ProjectedUnicycleBarrierCertificate:
    """As :func:`create_unicycle_barrier_certificate` through
    :func:`create_single_integrator_barrier_certificate2` (note the gain 500)."""
    return _projected(
        "create_unicycle_barrier_certificate2",
        barrier_gain,
        safety_radius,
        projection_distance,
        magnitude_limit,
        None,
        apply_magnitude_limit,
        bound_components,
        solver,
        unsafe_barrier_gain=checked_gain("unsafe_barrier_gain", unsafe_barrier_gain),
    )


def create_body_safe_unicycle_certificate(
    *,
    barrier_gain: float = 5.0,
    recovery_speed: float = 0.05,
    safety_margin: float = 0.005,
    boundary_points: object | None = DEFAULT_BOUNDARY,
    boundary_margin: float | None = None,
    body_radius: float = BODY_RADIUS,
    collision_offset: float = COLLISION_CHECK_OFFSET,
    collision_diameter: float = COLLISION_DIAMETER,
    wheel_radius: float = WHEEL_RADIUS,
    base_length: float = BASE_LENGTH,
    wheel_velocity_limit: float = MAX_WHEEL_SPEED,
    angular_velocity_limit: float = MAX_ANGULAR_VELOCITY,
    liveness: bool = True,
    time_step: float = TIME_STEP,
    relax_infeasible: bool = True,
    relaxation_weight: float = 100.0,
    max_iterations: int | None = BODY_SAFE_MAX_ITERATIONS,
) -> BodySafeUnicycleCertificate:
    """Body-safe, wheel-aware unicycle certificate ``f(dxu (2, N), poses (3, N)) -> (2, N)``.

    Not in the reference (this project's own). Changes the commands ``[v; w]`` as little as
    possible (in wheel rim speeds) so that the testbed's collision rule never fires, bodies
    never overlap, every robot's body stays inside ``boundary_points``, and no wheel exceeds
    ``wheel_velocity_limit`` nor the turn rate ``angular_velocity_limit``: the limits are
    constraints of the QP, so the answer needs no scaling afterwards (and must not get any).
    It certifies one disc per robot, the smallest holding its body disc (radius
    ``body_radius``: 0.055 m and 5 mm for the tilt of PyBullet's body) and its collision disc
    (radius 0.07625 m, 0.01625 m ahead at the defaults), kept ``2 radius + safety_margin``
    apart with a linear class-K function, so a start or a push inside that distance is driven
    out at ``recovery_speed`` (within 2 s). With ``liveness`` a robot that stays blocked by
    others for 1 s detours 60 degrees to its right for 1.5 s (symmetric deadlocks break).
    Derivation: :mod:`robotarium_sim.barriers.body_safe`; infeasible instants:
    :mod:`robotarium_sim.barriers.body_safe_certificate`.

    Parameters
    ----------
    barrier_gain : float
        ``gamma``, 1/s: an approach may close the gap ``h`` at most at ``gamma h``.
    recovery_speed : float
        m/s at which a violated pair or wall is driven back (the class-K floor).
    safety_margin : float
        m added to the covering discs' distance (sampled data, tracking).
    boundary_points : array_like, shape (4,), or None
        ``[xmin, xmax, ymin, ymax]`` (default the arena); ``None``: no walls.
    boundary_margin : float, optional
        How far inside the boundary the covering centres stay, m (default the covering
        radius: the body stays inside).
    body_radius, collision_offset, collision_diameter : float
        The robot's body disc (default 0.06 m, see above) and the testbed's collision rule
        (points ``collision_offset`` ahead closer than ``collision_diameter``), m.
    wheel_radius, base_length, wheel_velocity_limit, angular_velocity_limit : float
        Drive geometry (m) and limits (rad/s); the turn limit defaults to the testbed's cut.
    liveness : bool
        The deadlock rule (:mod:`robotarium_sim.barriers.liveness`).
    time_step : float
        Seconds between calls (the liveness rule's clock).
    relax_infeasible : bool
        When the QP is infeasible (only possible with violated rows), relax those rows
        instead of braking.
    relaxation_weight : float
        Exact-penalty weight of the slacks when violated rows are relaxed.
    max_iterations : int or None
        Cap on the solver's iterations per call of the strict QP (default 400), so that a
        call fits in the testbed's 33 ms step even in a packed crowd of 200; ``None``: the
        solver's own caps (2,000 warm, then 4,000 cold; offline runs that want the optimum
        every time). A QP left unfinished either way is answered by holding the robots of
        the rows the solver's last iterate violates, so every row still holds
        (``benchmarks/crowd.py --max-iterations`` measures the trade: more holds, shorter
        calls).
    """
    # Long for its 17 documented keywords, passed on as they are.
    if max_iterations is not None:
        max_iterations = validation.count("max_iterations", max_iterations, positive=True)
    return BodySafeUnicycleCertificate(
        barrier_gain=barrier_gain,
        recovery_speed=recovery_speed,
        safety_margin=safety_margin,
        body_radius=body_radius,
        collision_offset=collision_offset,
        collision_diameter=collision_diameter,
        boundary_points=boundary_points,
        boundary_margin=boundary_margin,
        wheel_radius=wheel_radius,
        base_length=base_length,
        wheel_velocity_limit=wheel_velocity_limit,
        angular_velocity_limit=angular_velocity_limit,
        liveness=liveness,
        time_step=time_step,
        relax_infeasible=relax_infeasible,
        relaxation_weight=relaxation_weight,
        max_iterations=max_iterations,
    )
