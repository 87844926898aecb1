"""Differential-drive kinematics of the GRITSbot: unicycle commands <-> wheel speeds."""

from __future__ import annotations

import numpy as np

from robotarium_sim.constants import BASE_LENGTH, MAX_WHEEL_SPEED, WHEEL_RADIUS


def unicycle_to_wheels(
    velocities: np.ndarray, wheel_radius: float = WHEEL_RADIUS, base_length: float = BASE_LENGTH
) -> np.ndarray:
    """Wheel speeds that realise unicycle commands.

    Parameters
    ----------
    velocities : numpy.ndarray, shape (2, N)
        Rows ``[v; w]``: forward speed (m/s) and turn rate (rad/s).

    Returns
    -------
    numpy.ndarray, shape (2, N)
        Rows ``[left; right]`` in rad/s.
    """
    v, w = velocities[0], velocities[1]
    half_track = 0.5 * base_length * w
    return np.vstack(((v - half_track) / wheel_radius, (v + half_track) / wheel_radius))


def wheels_to_unicycle(
    wheel_speeds: np.ndarray, wheel_radius: float = WHEEL_RADIUS, base_length: float = BASE_LENGTH
) -> np.ndarray:
    """Unicycle velocities ``(2, N)`` ``[v; w]`` from wheel speeds ``(2, N)`` ``[left; right]``."""
    left, right = wheel_speeds[0], wheel_speeds[1]
    return np.vstack(
        (0.5 * wheel_radius * (right + left), wheel_radius * (right - left) / base_length)
    )


def clip_wheel_speeds(
    wheel_speeds: np.ndarray, limit: float = MAX_WHEEL_SPEED
) -> tuple[np.ndarray, np.ndarray]:
    """Clip each wheel to ``[-limit, limit]`` as the testbed does.

    Returns
    -------
    clipped : numpy.ndarray, shape (2, N)
    exceeded : numpy.ndarray of bool, shape (N,)
        Robots with at least one wheel over the limit before clipping.
    """
    exceeded = np.any(np.abs(wheel_speeds) > limit, axis=0)
    return np.clip(wheel_speeds, -limit, limit), exceeded


def scale_to_wheel_limit(velocities: np.ndarray, limit: float = MAX_WHEEL_SPEED) -> np.ndarray:
    """Shrink each robot's ``[v; w]`` (2, N) so that neither wheel exceeds ``limit``.

    Both components of a column are scaled by the same factor, so the path's curvature is
    kept; the testbed's per-wheel clipping instead changes the direction of travel.
    """
    peak = np.max(np.abs(unicycle_to_wheels(velocities)), axis=0)
    # A hair inside the limit, so rounding in the testbed's own conversion cannot exceed it.
    target = limit * (1.0 - 1e-9)
    factor = target / np.maximum(peak, target)  # 1 where already within the limit
    return velocities * factor
