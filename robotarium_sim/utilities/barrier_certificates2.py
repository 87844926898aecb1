"""Classic rps's ``rps.utilities.barrier_certificates2``: ``create_robust_barriers``.

The differential-drive certificate of
:func:`robotarium_sim.utilities.barrier_certificates.create_unicycle_differential_drive_barrier_certificate`
under its older name and defaults (``safety_radius=0.12``; the gain is called ``gamma`` and
the disturbance ``d``), called ``f(dxu (2, N), poses (3, N), obstacles (2, M))`` with
``obstacles`` required (``np.empty(0)`` for none). Differences from the reference are those
listed in :mod:`robotarium_sim.utilities.barrier_certificates`; also, classic 5f4b290 prints
"Time Taken by quadprog" on every call (v1.0.0 does not, nor do we), and with no robots the
reference returns ``[]`` where we return an empty ``(2, 0)`` array.
"""

from __future__ import annotations

from robotarium_sim.barriers.wheel_certificate import WheelSpaceUnicycleBarrierCertificate

__all__ = ["create_robust_barriers"]


def create_robust_barriers(
    max_num_obstacles: int = 100,
    max_num_robots: int = 30,
    d: float = 5,
    wheel_vel_limit: float = 12.5,
    base_length: float = 0.105,
    wheel_radius: float = 0.016,
    projection_distance: float = 0.05,
    gamma: float = 150,
    safety_radius: float = 0.12,
) -> WheelSpaceUnicycleBarrierCertificate:
    """Certificate ``f(dxu (2, N), poses (3, N), obstacles (2, M)) -> dxu_safe (2, N)``.

    Minimises the change of ``v`` and ``projection_distance * w`` over wheel speeds within
    ``wheel_vel_limit``, keeping the points ``projection_distance`` ahead ``safety_radius``
    apart and from each obstacle point, robust to a wheel-speed disturbance ``d`` (rad/s per
    wheel); barrier gain ``gamma``.
    """
    return WheelSpaceUnicycleBarrierCertificate(
        barrier_gain=gamma,
        safety_radius=safety_radius,
        projection_distance=projection_distance,
        magnitude_limit=None,
        boundary_points=None,
        wheel_radius=wheel_radius,
        base_length=base_length,
        wheel_velocity_limit=wheel_vel_limit,
        disturbance=d,
        name="create_robust_barriers",
        max_num_robots=max_num_robots,
        max_num_obstacle_points=max_num_obstacles,
        obstacles_required=True,
    )
