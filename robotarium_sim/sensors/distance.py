"""The 7 distance sensors: rays from their mountings, cast by the backend, read with noise."""

from __future__ import annotations

import numpy as np

from robotarium_sim.backends.base import Backend, BodyMotion
from robotarium_sim.robots import RobotSpec
from robotarium_sim.sensors import parameters as p
from robotarium_sim.sensors.models import SensorModel
from robotarium_sim.sensors.noise import (
    NoiseSource,
    single_draw_distance_readings,
    two_draw_distance_readings,
)


class DistanceSensors:
    """The distance sensors of N robots of one type.

    Each sensor casts one level ray of :data:`~robotarium_sim.sensors.parameters.
    DISTANCE_SENSOR_RANGE` from its mounting (the robot-frame point of
    :data:`~robotarium_sim.sensors.parameters.DISTANCE_SENSORS_ORIENTATION` measured from the
    collider's centre, :data:`~robotarium_sim.sensors.parameters.DISTANCE_SENSOR_HEIGHT` above
    the ground, placed with the body's full 3-D pose) along the robot's heading plus the
    sensor's. The backend reports the first robot body or obstacle on the ray; the model's
    noise turns that distance into a reading.

    Parameters
    ----------
    robot : RobotSpec
    model : SensorModel
    number_of_robots : int
    """

    def __init__(self, robot: RobotSpec, model: SensorModel, number_of_robots: int) -> None:
        self.robot = robot
        self.model = model
        self.number_of_robots = number_of_robots
        mounts = p.DISTANCE_SENSORS_ORIENTATION
        count = p.NUMBER_OF_DISTANCE_SENSORS
        # Body-frame points (7, 3): the body frame sits at axle height, the wheel radius up.
        self._local = np.column_stack(
            (
                mounts[0] + robot.collider_offset,
                mounts[1],
                np.full(count, p.DISTANCE_SENSOR_HEIGHT - robot.wheel_radius),
            )
        )
        self._headings = mounts[2].copy()
        self._owners = np.repeat(np.arange(number_of_robots), count)

    def rays(self, motion: BodyMotion, poses: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Origins and unit directions of all rays, each ``(7 N, 3)``, robot-major.

        Parameters
        ----------
        motion : BodyMotion
        poses : numpy.ndarray, shape (3, N)
            The headings (row 2) orient the rays; they stay level.
        """
        origins = motion.position.T[:, None, :] + np.einsum(
            "nij,sj->nsi", motion.rotation, self._local
        )
        angles = poses[2][:, None] + self._headings[None, :]
        directions = np.stack((np.cos(angles), np.sin(angles), np.zeros_like(angles)), axis=-1)
        return origins.reshape(-1, 3), directions.reshape(-1, 3)

    def true_distances(self, backend: Backend, motion: BodyMotion, poses: np.ndarray) -> np.ndarray:
        """Distances (m) to the first thing each sensor's ray meets, ``(7, N)``, ``inf`` for
        nothing within range."""
        origins, directions = self.rays(motion, poses)
        hits = backend.cast_rays(origins, directions, p.DISTANCE_SENSOR_RANGE, self._owners)
        return hits.distance.reshape(self.number_of_robots, -1).T

    def read(
        self,
        backend: Backend,
        motion: BodyMotion,
        poses: np.ndarray,
        rng: NoiseSource,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One reading of every sensor.

        Returns
        -------
        readings : numpy.ndarray, shape (7, N)
            In the model's unit; -1 where there is no reading.
        endpoints : numpy.ndarray, shape (2, 7, N)
            World ``(x, y)`` of each reading's end point; NaN where there is no reading.
        """
        true = self.true_distances(backend, motion, poses)
        common = {
            "distance_range": p.DISTANCE_SENSOR_RANGE,
            "error": p.DISTANCE_SENSOR_ERROR,
            "dropout_prob": p.DISTANCE_SENSOR_DROPOUT_PROB,
            "outlier_prob": p.DISTANCE_SENSOR_OUTLIER_PROB,
            "rng": rng,
        }
        if self.model.distance_mixture == "two_draws":
            readings = two_draw_distance_readings(true, **common)
            metres = np.where(readings >= 0.0, readings * self.model.distance_unit, np.nan)
        else:
            readings = single_draw_distance_readings(true, unit=self.model.distance_unit, **common)
            metres = readings * self.model.distance_unit
            readings = np.where(np.isnan(readings), -1.0, readings)
        return readings, self.endpoints(poses, metres)

    def endpoints(self, poses: np.ndarray, metres: np.ndarray) -> np.ndarray:
        """End points ``(2, 7, N)`` of readings of ``metres`` ``(7, N)`` (NaN stays NaN).

        Drawn in the plane from the pose, as the reference; with the model's
        ``endpoints_from_pose`` the sensors are placed from the pose point instead of the
        collider's centre.
        """
        offset = 0.0 if self.model.endpoints_from_pose else self.robot.collider_offset
        mx = p.DISTANCE_SENSORS_ORIENTATION[0][:, None] + offset
        my = p.DISTANCE_SENSORS_ORIENTATION[1][:, None]
        c, s = np.cos(poses[2])[None, :], np.sin(poses[2])[None, :]
        angles = poses[2][None, :] + self._headings[:, None]
        x = poses[0][None, :] + c * mx - s * my + metres * np.cos(angles)
        y = poses[1][None, :] + s * mx + c * my + metres * np.sin(angles)
        return np.stack((x, y))
