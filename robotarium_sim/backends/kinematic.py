"""Exact unicycle kinematics: the reference twin of the PyBullet backend.

Also holds the input checks that every backend shares.
"""

from __future__ import annotations

import numpy as np

from robotarium_sim.constants import BASE_LENGTH, ROBOT_DIAMETER, TIME_STEP, WHEEL_RADIUS
from robotarium_sim.drive import wheels_to_unicycle


def check_initial_poses(initial_poses: np.ndarray) -> np.ndarray:
    """Validate initial poses and return them as a fresh float64 array.

    Parameters
    ----------
    initial_poses : array_like, shape (3, N)
        Rows ``[x; y; theta]``; integers are accepted and converted.

    Raises
    ------
    ValueError
        If the shape is not ``(3, N)`` with ``N >= 1`` or a value is not finite.
    """
    try:
        poses = np.array(initial_poses, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"initial_poses must be numeric, shape (3, N): {exc}") from exc
    if poses.ndim != 2 or poses.shape[0] != 3 or poses.shape[1] < 1:
        raise ValueError(f"initial_poses must have shape (3, N) with N >= 1, got {poses.shape}")
    if not np.all(np.isfinite(poses)):
        bad = sorted({int(j) for j in np.nonzero(~np.isfinite(poses))[1]})
        raise ValueError(f"initial_poses must be finite; robots {bad} have NaN or inf")
    return poses


def check_wheel_speeds(wheel_speeds: np.ndarray, number_of_robots: int) -> np.ndarray:
    """Validate wheel speeds and return them as a float64 array of shape ``(2, N)``.

    Raises
    ------
    ValueError
        If the shape is not ``(2, number_of_robots)`` or a value is not finite.
    """
    speeds = np.asarray(wheel_speeds, dtype=np.float64)
    if speeds.shape != (2, number_of_robots):
        raise ValueError(
            f"wheel_speeds must have shape (2, {number_of_robots}) [left; right], "
            f"got {speeds.shape}"
        )
    if not np.all(np.isfinite(speeds)):
        raise ValueError("wheel_speeds must be finite; got NaN or inf")
    return speeds


def wrap_angle(theta: np.ndarray) -> np.ndarray:
    """Wrap angles to ``(-pi, pi]``, same shape as ``theta``."""
    return np.pi - np.mod(np.pi - theta, 2.0 * np.pi)


def discs_overlapping(positions: np.ndarray, diameter: float = ROBOT_DIAMETER) -> np.ndarray:
    """Pairs of discs of ``diameter`` centred at ``positions`` (2, N) that overlap.

    Returns
    -------
    numpy.ndarray of int, shape (K, 2)
        Rows ``(i, j)`` with ``i < j``, sorted.
    """
    diff = positions[:, :, None] - positions[:, None, :]
    dist2 = np.einsum("kij,kij->ij", diff, diff)
    i, j = np.nonzero(np.triu(dist2 < diameter * diameter, k=1))
    return np.stack((i, j), axis=1).astype(np.int64)


class KinematicBackend:
    """Robots as ideal unicycles, integrated exactly over each step.

    With wheel speeds held constant over a step, each robot moves on a circular arc (a
    straight segment when the turn rate is zero); this backend applies that arc with no
    approximation. Robots pass through each other; :meth:`touching_pairs` only reports it.

    Parameters
    ----------
    initial_poses : numpy.ndarray, shape (3, N)
        Rows ``[x; y; theta]``.
    time_step : float
        Seconds per :meth:`step`.
    wheel_radius, base_length : float
        Drive geometry, metres.
    """

    def __init__(
        self,
        initial_poses: np.ndarray,
        *,
        time_step: float = TIME_STEP,
        wheel_radius: float = WHEEL_RADIUS,
        base_length: float = BASE_LENGTH,
    ) -> None:
        if not (np.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be a positive number of seconds, got {time_step}")
        self._poses = check_initial_poses(initial_poses)
        self._poses[2] = wrap_angle(self._poses[2])
        self.number_of_robots: int = self._poses.shape[1]
        self.time_step: float = float(time_step)
        self._wheel_radius = float(wheel_radius)
        self._base_length = float(base_length)

    def step(self, wheel_speeds: np.ndarray) -> None:
        """Advance one step with wheel speeds ``(2, N)`` ``[left; right]`` rad/s held."""
        speeds = check_wheel_speeds(wheel_speeds, self.number_of_robots)
        v, w = wheels_to_unicycle(speeds, self._wheel_radius, self._base_length)
        theta = self._poses[2]
        dtheta = w * self.time_step
        # Chord of the arc: length v*T*sinc(dtheta/2) along the mid-step heading; numpy's sinc
        # is sin(pi x)/(pi x), exact and smooth through dtheta = 0 (the straight line).
        chord = v * self.time_step * np.sinc(dtheta / (2.0 * np.pi))
        mid = theta + 0.5 * dtheta
        self._poses[0] += chord * np.cos(mid)
        self._poses[1] += chord * np.sin(mid)
        self._poses[2] = wrap_angle(theta + dtheta)

    def poses(self) -> np.ndarray:
        """Copy of the poses, shape ``(3, N)``, theta in ``(-pi, pi]``."""
        return self._poses.copy()

    def touching_pairs(self) -> np.ndarray:
        """Pairs ``(K, 2)``, ``i < j``, whose body discs (diameter ROBOT_DIAMETER) overlap."""
        return discs_overlapping(self._poses[:2])

    def close(self) -> None:
        """Nothing to release; present for the Backend protocol."""
