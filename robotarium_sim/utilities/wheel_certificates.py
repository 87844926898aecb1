"""The differential-drive certificates of rps's ``barrier_certificates`` (classic and v1.0.0):
the wheel-speed QP, quadprog's exact optimum without boundary, the reference's cvxopt solve with
it (re-exported by :mod:`robotarium_sim.utilities.barrier_certificates`, whose docstring says
what they certify and how they differ from the reference)."""

from __future__ import annotations

from robotarium_sim.barriers.certificate import solved_as
from robotarium_sim.barriers.wheel_certificate import WheelSpaceUnicycleBarrierCertificate
from robotarium_sim.constants import ARENA

__all__ = [
    "create_unicycle_differential_drive_barrier_certificate",
    "create_unicycle_differential_drive_barrier_certificate_with_boundary",
]

#: The arena ``[xmin, xmax, ymin, ymax]``; a tuple so that no default can be mutated.
DEFAULT_BOUNDARY = ARENA


def create_unicycle_differential_drive_barrier_certificate(
    max_num_obstacle_points: int = 100,
    max_num_robots: int = 30,
    disturbance: float = 5,
    wheel_vel_limit: float = 12.5,
    base_length: float = 0.105,
    wheel_radius: float = 0.016,
    projection_distance: float = 0.05,
    barrier_gain: float = 150,
    safety_radius: float = 0.17,
) -> WheelSpaceUnicycleBarrierCertificate:
    """Certificate ``f(dxu (2, N), poses (3, N), obstacles=np.empty(0)) -> dxu_safe (2, N)``
    on wheel speeds, robust to a wheel-speed ``disturbance`` (module docstring)."""
    return WheelSpaceUnicycleBarrierCertificate(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        projection_distance=projection_distance,
        magnitude_limit=None,
        boundary_points=None,
        wheel_radius=wheel_radius,
        base_length=base_length,
        wheel_velocity_limit=wheel_vel_limit,
        disturbance=disturbance,
        name="create_unicycle_differential_drive_barrier_certificate",
        max_num_robots=max_num_robots,
        max_num_obstacle_points=max_num_obstacle_points,
    )


def create_unicycle_differential_drive_barrier_certificate_with_boundary(
    max_num_obstacle_points: int = 100,
    max_num_robots: int = 30,
    disturbance: float = 5,
    wheel_vel_limit: float = 12.5,
    base_length: float = 0.105,
    wheel_radius: float = 0.016,
    projection_distance: float = 0.05,
    barrier_gain: float = 150,
    safety_radius: float = 0.17,
    boundary_points: object = DEFAULT_BOUNDARY,
    *,
    solver: str = "cvxopt",
) -> WheelSpaceUnicycleBarrierCertificate:
    """As :func:`create_unicycle_differential_drive_barrier_certificate`, plus walls
    ``boundary_points`` the projected points stay ``safety_radius / 2`` inside.

    ``solver`` (keyword-only): ``"cvxopt"`` (default), the reference's loose cvxopt solve of
    the complete QP (this one release function solves with cvxopt, the one without boundary
    with quadprog); ``"osqp"``, opt-in, the verified optimum.
    """
    return solved_as(
        WheelSpaceUnicycleBarrierCertificate(
            barrier_gain=barrier_gain,
            safety_radius=safety_radius,
            projection_distance=projection_distance,
            magnitude_limit=None,
            boundary_points=boundary_points,
            wheel_radius=wheel_radius,
            base_length=base_length,
            wheel_velocity_limit=wheel_vel_limit,
            disturbance=disturbance,
            name="create_unicycle_differential_drive_barrier_certificate_with_boundary",
            max_num_robots=max_num_robots,
            max_num_obstacle_points=max_num_obstacle_points,
        ),
        solver,
    )
