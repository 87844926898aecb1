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

from robotarium_sim.barriers.certificate import (
    ProjectedUnicycleBarrierCertificate,
    SingleIntegratorBarrierCertificate,
    WheelSpaceUnicycleBarrierCertificate,
    checked_gain,
)
from robotarium_sim.barriers.failures import BarrierFailureWarning
from robotarium_sim.constants import ARENA, BASE_LENGTH, MAX_WHEEL_SPEED, WHEEL_RADIUS

__all__ = [
    "BarrierFailureWarning",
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
