"""Barrier certificates with the rps names and defaults (classic rps 1.x and the V2 names).

Each function returns a certificate object ``f(velocities (2, N), states) -> safe (2, N)`` with
a ``failures`` count, ``safety_radius`` (the effective radius between the certified points),
``last_problem`` (the ``qpsolvers.Problem`` built by the latest call) and ``last_residual``.

What the certificates certify (facts from the reference simulators):

* single integrator: pairs ``-2 (x_i - x_j)^T (u_i - u_j) <= gamma (||x_i - x_j||^2 - r^2)^3``,
  walls ``+-u <= 0.4 gamma (distance to the wall - r / 2)^3``; the nominal input is first scaled
  so that no column is longer than ``magnitude_limit``.
* classic unicycle: the point ``projection_distance`` ahead of each robot is certified as a
  single integrator with radius ``safety_radius + projection_distance`` (rps 1.x).
* V2 ``create_uni_barrier_certificate``: the same through projected points, with radius
  ``safety_radius + 2 projection_distance`` (the V2 reference's choice: the centres then stay
  ``safety_radius`` apart).
* V2 ``create_uni_barrier_certificate_with_boundary``: the V2 reference's wheel-speed QP with a
  disturbance margin (:mod:`robotarium_sim.barriers.wheel_qp`).

Differences from the reference, deliberate: every component of the answer is bounded by
``magnitude_limit`` (wheel speeds by the wheel limit for the wheel QP); pairs and walls that
cannot bind are dropped (the answer is unchanged); the QP is solved to a verified residual of
1e-6 without touching global solver options; failure brakes every robot (zero velocity),
counted per certificate instead of a bare warning; the classic unicycle certificates pass their
``magnitude_limit`` on (the reference ignores it); arguments are validated with ``ValueError``
and inputs are never modified (the reference scales ``dxi`` in place).
"""

from __future__ import annotations

from robotarium_sim.barriers.body_safe import BODY_RADIUS
from robotarium_sim.barriers.body_safe_certificate import BodySafeUnicycleCertificate
from robotarium_sim.barriers.certificate import (
    ProjectedUnicycleBarrierCertificate,
    SingleIntegratorBarrierCertificate,
    WheelSpaceUnicycleBarrierCertificate,
    checked_gain,
)
from robotarium_sim.barriers.failures import BarrierFailureWarning
from robotarium_sim.constants import (
    ARENA,
    BASE_LENGTH,
    COLLISION_CHECK_OFFSET,
    COLLISION_DIAMETER,
    MAX_ANGULAR_VELOCITY,
    MAX_WHEEL_SPEED,
    TIME_STEP,
    WHEEL_RADIUS,
)

__all__ = [
    "BarrierFailureWarning",
    "create_body_safe_unicycle_certificate",
    "create_si_barrier_certificate",
    "create_si_barrier_certificate_with_boundary",
    "create_single_integrator_barrier_certificate",
    "create_single_integrator_barrier_certificate_with_boundary",
    "create_uni_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
    "create_unicycle_barrier_certificate",
    "create_unicycle_barrier_certificate_with_boundary",
]

#: The arena ``[xmin, xmax, ymin, ymax]``; a tuple so that no default can be mutated.
DEFAULT_BOUNDARY = ARENA

#: Wheel-speed disturbance margin of the V2 wheel-space certificate, rad/s per wheel (V2
#: MATLAB default; the Python simulator's differential-drive certificate uses 5).
V2_WHEEL_DISTURBANCE = 2.0


def _si(
    name: str,
    barrier_gain: float,
    safety_radius: float,
    magnitude_limit: float,
    boundary_points: object | None,
) -> SingleIntegratorBarrierCertificate:
    return SingleIntegratorBarrierCertificate(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        magnitude_limit=magnitude_limit,
        boundary_points=boundary_points,
        name=name,
    )


def _projected(
    name: str,
    barrier_gain: float,
    point_radius: float,
    projection_distance: float,
    magnitude_limit: float,
    boundary_points: object | None,
) -> ProjectedUnicycleBarrierCertificate:
    inner = _si(name, barrier_gain, point_radius, magnitude_limit, boundary_points)
    return ProjectedUnicycleBarrierCertificate(inner, projection_distance=projection_distance)


def create_single_integrator_barrier_certificate(
    barrier_gain: float = 100, safety_radius: float = 0.17, magnitude_limit: float = 0.2
) -> SingleIntegratorBarrierCertificate:
    """Certificate ``f(dxi (2, N), x (2, N)) -> dxi_safe (2, N)`` keeping points apart."""
    return _si(
        "create_single_integrator_barrier_certificate",
        barrier_gain,
        safety_radius,
        magnitude_limit,
        None,
    )


def create_single_integrator_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.17,
    magnitude_limit: float = 0.2,
    boundary_points: object = DEFAULT_BOUNDARY,
) -> SingleIntegratorBarrierCertificate:
    """As :func:`create_single_integrator_barrier_certificate`, plus the rectangle
    ``boundary_points = [xmin, xmax, ymin, ymax]`` (points stay ``r / 2`` inside it)."""
    return _si(
        "create_single_integrator_barrier_certificate_with_boundary",
        barrier_gain,
        safety_radius,
        magnitude_limit,
        boundary_points,
    )


def create_unicycle_barrier_certificate(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
) -> ProjectedUnicycleBarrierCertificate:
    """Certificate ``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)`` (rps 1.x).

    Certifies the points ``projection_distance`` ahead with radius
    ``safety_radius + projection_distance``.
    """
    projection_distance = checked_gain("projection_distance", projection_distance)
    return _projected(
        "create_unicycle_barrier_certificate",
        barrier_gain,
        checked_gain("safety_radius", safety_radius) + projection_distance,
        projection_distance,
        magnitude_limit,
        None,
    )


def create_unicycle_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
    boundary_points: object = DEFAULT_BOUNDARY,
) -> ProjectedUnicycleBarrierCertificate:
    """As :func:`create_unicycle_barrier_certificate`, plus walls on the projected points."""
    projection_distance = checked_gain("projection_distance", projection_distance)
    return _projected(
        "create_unicycle_barrier_certificate_with_boundary",
        barrier_gain,
        checked_gain("safety_radius", safety_radius) + projection_distance,
        projection_distance,
        magnitude_limit,
        boundary_points,
    )


def create_si_barrier_certificate(
    barrier_gain: float = 100, safety_radius: float = 0.15, magnitude_limit: float = 0.2
) -> SingleIntegratorBarrierCertificate:
    """V2 name of :func:`create_single_integrator_barrier_certificate` (V2 defaults)."""
    return _si("create_si_barrier_certificate", barrier_gain, safety_radius, magnitude_limit, None)


def create_si_barrier_certificate_with_boundary(
    barrier_gain: float = 100,
    safety_radius: float = 0.15,
    magnitude_limit: float = 0.2,
    boundary_points: object = DEFAULT_BOUNDARY,
) -> SingleIntegratorBarrierCertificate:
    """V2 name of :func:`create_single_integrator_barrier_certificate_with_boundary`."""
    return _si(
        "create_si_barrier_certificate_with_boundary",
        barrier_gain,
        safety_radius,
        magnitude_limit,
        boundary_points,
    )


def create_uni_barrier_certificate(
    barrier_gain: float = 100,
    safety_radius: float = 0.15,
    projection_distance: float = 0.05,
    magnitude_limit: float = 0.2,
) -> ProjectedUnicycleBarrierCertificate:
    """V2 unicycle certificate ``f(dxu (2, N), poses (3, N)) -> dxu_safe (2, N)``.

    Certifies the points ``projection_distance`` ahead with radius
    ``safety_radius + 2 projection_distance``, so the robot centres stay ``safety_radius``
    apart.
    """
    projection_distance = checked_gain("projection_distance", projection_distance)
    return _projected(
        "create_uni_barrier_certificate",
        barrier_gain,
        checked_gain("safety_radius", safety_radius) + 2.0 * projection_distance,
        projection_distance,
        magnitude_limit,
        None,
    )


def create_uni_barrier_certificate_with_boundary(
    barrier_gain: float = 150,
    safety_radius: float = 0.12,
    projection_distance: float = 0.03,
    magnitude_limit: float = 0.2,
    boundary_points: object = DEFAULT_BOUNDARY,
    *,
    wheel_radius: float = WHEEL_RADIUS,
    base_length: float = BASE_LENGTH,
    wheel_velocity_limit: float = MAX_WHEEL_SPEED,
    disturbance: float = V2_WHEEL_DISTURBANCE,
) -> WheelSpaceUnicycleBarrierCertificate:
    """V2 wheel-space unicycle certificate with walls, ``f(dxu (2, N), poses (3, N))``.

    Minimises the change of ``v`` and ``projection_distance * w`` over wheel speeds bounded by
    ``wheel_velocity_limit``, keeping the points ``projection_distance`` ahead
    ``safety_radius`` apart and ``safety_radius / 2`` inside the boundary, robust to a
    wheel-speed disturbance of ``disturbance`` rad/s per wheel. ``|v|`` is bounded by
    ``magnitude_limit``.
    """
    return WheelSpaceUnicycleBarrierCertificate(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        projection_distance=projection_distance,
        magnitude_limit=magnitude_limit,
        boundary_points=boundary_points,
        wheel_radius=wheel_radius,
        base_length=base_length,
        wheel_velocity_limit=wheel_velocity_limit,
        disturbance=disturbance,
        name="create_uni_barrier_certificate_with_boundary",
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
    """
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
    )
