"""The IMU: accelerometer and gyro from the bodies' motion; magnetometer and fused heading."""

from __future__ import annotations

import numpy as np

from robotarium_sim.backends.base import BodyMotion
from robotarium_sim.sensors import parameters as p
from robotarium_sim.sensors.noise import NoiseSource, axis_noise

#: The testbed's magnetic field in the world frame (x is magnetic north), uT.
_FIELD = np.array([p.MAGNETOMETER_XY_AVG, 0.0, p.MAGNETOMETER_Z_AVG])


def _wrap(angle: np.ndarray) -> np.ndarray:
    return np.pi - np.mod(np.pi - angle, 2.0 * np.pi)


class InertialSensors:
    """The IMU of N robots, at :data:`~robotarium_sim.sensors.parameters.IMU_ORIENTATION` in
    the robot frame (at axle height).

    - Accelerometer, robot frame: the acceleration of the IMU's point over the last step (the
      change of its world velocity, from the body's velocity and turn rate, divided by the
      step, and expressed in the body's orientation halfway through the step) plus gravity
      ``(0, 0, -9.81)``, the reference's sign; noise per axis.
    - Gyro, robot frame: the body's angular velocity now; noise per axis.
    - Magnetometer, robot frame: the testbed's field (xy 6.0712 uT along the world x axis,
      z -39.8594 uT) turned into the body's orientation; noise per axis. Zero (no noise) when
      ``magnetometer`` is False, as v1.0.0 reports.
    - Orientation: the heading in degrees in ``[0, 360)`` with Gaussian noise (the testbed's
      sensor fusion).

    Every reading is zero before the first :meth:`update`, as in the reference.

    Parameters
    ----------
    initial_yaw : numpy.ndarray, shape (N,)
    time_step : float
    magnetometer : bool
    """

    def __init__(self, initial_yaw: np.ndarray, time_step: float, magnetometer: bool) -> None:
        n = len(initial_yaw)
        self.number_of_robots = n
        self.time_step = float(time_step)
        self.magnetometer = bool(magnetometer)
        self._previous_velocity = np.zeros((3, n))
        self._previous_yaw = np.array(initial_yaw, dtype=float)
        self.accelerations = np.zeros((3, n))
        self.gyros = np.zeros((3, n))
        self.magnetic_fields = np.zeros((3, n))
        self.orientations = np.zeros(n)

    def imu_velocity(self, motion: BodyMotion) -> np.ndarray:
        """World velocity ``(3, N)`` of the IMU's point: v + w x (R r_imu)."""
        lever = motion.rotation[:, :, :2] @ p.IMU_ORIENTATION[:2]  # (N, 3), world
        wx, wy, wz = motion.angular_velocity
        lx, ly, lz = lever.T
        return motion.linear_velocity + np.array(
            (wy * lz - wz * ly, wz * lx - wx * lz, wx * ly - wy * lx)
        )

    def update(self, motion: BodyMotion, yaw: np.ndarray, rng: NoiseSource) -> None:
        """Read all IMU sensors after a step; ``yaw`` ``(N,)`` is the robots' heading now."""
        n = self.number_of_robots
        velocity = self.imu_velocity(motion)
        change = (velocity - self._previous_velocity) / self.time_step
        # The change happened over the step: express it in the body's heading halfway through
        # (R_mid^T = R_now^T Rz(+half)), not at the step's end.
        half = 0.5 * _wrap(yaw - self._previous_yaw)
        c, s = np.cos(half), np.sin(half)
        world = (
            np.array((c * change[0] - s * change[1], s * change[0] + c * change[1], change[2]))
            + p.GRAVITY[:, None]
        )
        to_body = motion.rotation.transpose(0, 2, 1)
        self.accelerations = np.einsum("nij,jn->in", to_body, world) + axis_noise(
            p.ACCELEROMETER_NOISE_STDS, n, rng
        )
        self.gyros = np.einsum("nij,jn->in", to_body, motion.angular_velocity) + axis_noise(
            p.GYRO_NOISE_STDS, n, rng
        )
        if self.magnetometer:
            self.magnetic_fields = np.einsum("nij,j->in", to_body, _FIELD) + axis_noise(
                p.MAGNETOMETER_NOISE_STDS, n, rng
            )
        degrees = np.degrees(yaw) + p.ORIENTATION_NOISE_STD * rng.standard_normal(n)
        self.orientations = np.mod(degrees, 360.0)
        self._previous_velocity = velocity
        self._previous_yaw = np.array(yaw, dtype=float)
