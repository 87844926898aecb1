"""Wheel encoders: counts from the wheels' rotation, with the reference's per-step noise."""

from __future__ import annotations

import numpy as np

from robotarium_sim.sensors import parameters as p
from robotarium_sim.sensors.noise import NoiseSource, encoder_increments


class WheelEncoders:
    """Quadrature encoders on both motors of N robots.

    Each step, the rotation of each wheel relative to its body since the last step (from the
    backend: PyBullet's wheel joints, or the kinematic backend's integrated wheel speeds) is
    turned into counts (:data:`~robotarium_sim.sensors.parameters.COUNTS_PER_RADIAN`), given
    the reference's error (standard deviation 0.25 sqrt(max(|counts|, 1))), rounded and added
    up. Rounding each step's increment, as the reference does, makes the error a random walk.

    Parameters
    ----------
    initial_angles : numpy.ndarray, shape (2, N)
        Wheel angles (rad) at the start, ``[left; right]``.
    """

    def __init__(self, initial_angles: np.ndarray) -> None:
        self._previous = np.array(initial_angles, dtype=float)
        self._counts = np.zeros_like(self._previous)

    def update(self, angles: np.ndarray, rng: NoiseSource) -> None:
        """Count one step's rotation; ``angles`` ``(2, N)`` are the wheel angles now."""
        turned = (angles - self._previous) * p.COUNTS_PER_RADIAN
        self._previous = np.array(angles, dtype=float)
        self._counts += encoder_increments(turned, p.ENCODER_NOISE_STD, rng)

    def counts(self) -> np.ndarray:
        """Counts since the start, int32 ``(2, N)`` ``[left; right]``."""
        return self._counts.astype(np.int32)


def dead_reckoning(
    counts: np.ndarray, start: np.ndarray, wheel_radius: float, base_length: float
) -> np.ndarray:
    """Poses from encoder counts by differential-drive kinematics.

    Parameters
    ----------
    counts : numpy.ndarray, shape (T + 1, 2, N)
        Cumulative counts at each step, starting with the counts at ``start``.
    start : numpy.ndarray, shape (3, N)
        The pose at the first counts.
    wheel_radius, base_length : float
        The robot's drive geometry, metres.

    Returns
    -------
    numpy.ndarray, shape (T + 1, 3, N)
        Poses integrated step by step along arcs (midpoint heading).
    """
    increments = np.diff(np.asarray(counts, dtype=float), axis=0) / p.COUNTS_PER_RADIAN
    travelled = wheel_radius * increments  # (T, 2, N) metres per wheel
    ds = 0.5 * (travelled[:, 0] + travelled[:, 1])
    dtheta = (travelled[:, 1] - travelled[:, 0]) / base_length
    poses = [np.array(start, dtype=float)]
    for step_ds, step_dtheta in zip(ds, dtheta, strict=True):
        x, y, theta = poses[-1]
        mid = theta + 0.5 * step_dtheta
        poses.append(
            np.vstack((x + step_ds * np.cos(mid), y + step_ds * np.sin(mid), theta + step_dtheta))
        )
    return np.array(poses)
