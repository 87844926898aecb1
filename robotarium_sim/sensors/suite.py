"""All sensors of one simulated testbed, updated once per control step."""

from __future__ import annotations

import numpy as np

from robotarium_sim.backends.base import Backend
from robotarium_sim.robots import RobotSpec
from robotarium_sim.sensors import parameters as p
from robotarium_sim.sensors.distance import DistanceSensors
from robotarium_sim.sensors.imu import InertialSensors
from robotarium_sim.sensors.models import SensorModel
from robotarium_sim.sensors.noise import GlobalNumpyNoise, NoiseSource
from robotarium_sim.sensors.obstacles import obstacle_segments
from robotarium_sim.sensors.odometry import WheelEncoders


def noise_generator(
    seed: int | np.random.Generator | None, model: SensorModel | None = None
) -> NoiseSource:
    """The sensors' source of noise, derived from a simulator's ``seed``.

    An integer gives a Generator independent of the one the same integer gives the initial
    placement; a Generator gives a child seeded from it. None: numpy's global state where the
    release draws from it (``model.global_stream``, V2), else fresh entropy.
    """
    if seed is None and model is not None and model.global_stream:
        return GlobalNumpyNoise()
    if isinstance(seed, np.random.Generator):
        return np.random.default_rng(seed.integers(0, 2**63 - 1))
    return np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])


class SensorSuite:
    """Distance sensors, wheel encoders and IMU of every robot, plus the obstacles.

    Built by the simulator once its backend exists: adds the obstacles to the backend, then
    reads everything after each step (:meth:`update`).

    Parameters
    ----------
    backend : Backend
    robot : RobotSpec
    model : SensorModel
    poses : numpy.ndarray, shape (3, N)
        The initial poses.
    use_distance_sensors : bool
        Cast the distance sensors' rays each step (readings stay at the model's
        ``initial_distance`` otherwise).
    obstacles : array_like, shape (M, 2, 2), or None
        Line segments in the model's ``obstacle_layout``.
    solid_obstacles : bool
        Whether robots collide with the obstacles (where the backend simulates contact);
        the reference's obstacles are seen by the sensors only.
    rng : NoiseSource
        Source of all the sensors' noise (:func:`noise_generator`).
    """

    def __init__(
        self,
        backend: Backend,
        *,
        robot: RobotSpec,
        model: SensorModel,
        poses: np.ndarray,
        use_distance_sensors: bool,
        obstacles: np.ndarray | None,
        solid_obstacles: bool = False,
        rng: NoiseSource,
    ) -> None:
        if not isinstance(use_distance_sensors, (bool, np.bool_)):
            raise TypeError(
                f"use_distance_sensors must be a bool, got {type(use_distance_sensors).__name__}"
            )
        n = backend.number_of_robots
        self.backend = backend
        self.model = model
        self.rng = rng
        self.segments = obstacle_segments(obstacles, model.obstacle_layout)
        if len(self.segments):
            backend.add_obstacles(self.segments, solid=bool(solid_obstacles))
        self.distance_sensors = DistanceSensors(robot, model, n) if use_distance_sensors else None
        self.distances = np.full((p.NUMBER_OF_DISTANCE_SENSORS, n), model.initial_distance)
        self._endpoints = np.full((2, p.NUMBER_OF_DISTANCE_SENSORS, n), np.nan)
        self.encoders = WheelEncoders(backend.wheel_angles())
        self.imu = InertialSensors(np.asarray(poses)[2], backend.time_step, model.magnetometer)
        self._contact_steps = np.zeros(n, dtype=np.int64)

    def update(self, poses: np.ndarray) -> None:
        """Read every sensor after a step; ``poses`` ``(3, N)`` are the backend's poses now."""
        motion = self.backend.body_motion()
        # The reference's order of draws: distance readings, encoders, then the IMU.
        if self.distance_sensors is not None:
            self.distances, self._endpoints = self.distance_sensors.read(
                self.backend, motion, poses, self.rng
            )
        self.encoders.update(self.backend.wheel_angles(), self.rng)
        self.imu.update(motion, poses[2], self.rng)
        if len(self.segments):
            touching = self.backend.obstacle_contacts()
            self._contact_steps[np.unique(touching[:, 0])] += 1

    @property
    def enabled(self) -> bool:
        """Whether the distance sensors are on."""
        return self.distance_sensors is not None

    def distance_endpoints(self) -> np.ndarray:
        """End points of the last readings, ``(2, 7, N)``, NaN where there was none.

        Raises
        ------
        RuntimeError
            If the distance sensors are off (the reference has no end points then).
        """
        self._require_enabled()
        return self._endpoints.copy()

    def distance_end_points(self) -> np.ndarray:
        """v1.0.0's layout of :meth:`distance_endpoints`: ``(2, 7 N)``, robot-major."""
        self._require_enabled()
        return self._endpoints.transpose(0, 2, 1).reshape(2, -1)

    @property
    def obstacle_contact_steps(self) -> np.ndarray:
        """Steps in which each robot touched an obstacle so far, int ``(N,)``."""
        return self._contact_steps.copy()

    def _require_enabled(self) -> None:
        if self.distance_sensors is None:
            raise RuntimeError(
                "the distance sensors are off; create the Robotarium with "
                "use_distance_sensors=True to get their end points"
            )


def v1_attributes(suite: SensorSuite, obstacles: np.ndarray | None) -> dict[str, object]:
    """The sensor attributes v1.0.0 scripts read from their ``Robotarium`` (constants)."""
    return {
        "distance_sensors_enabled": suite.enabled,
        "distance_sensor_range": p.DISTANCE_SENSOR_RANGE,
        "distance_sensors_orientation": p.DISTANCE_SENSORS_ORIENTATION.copy(),
        "distance_sensor_error": p.DISTANCE_SENSOR_ERROR,
        "distance_sensor_dropout_prob": p.DISTANCE_SENSOR_DROPOUT_PROB,
        "distance_sensor_outlier_prob": p.DISTANCE_SENSOR_OUTLIER_PROB,
        "encoder_counts_per_revolution": float(p.ENCODER_COUNTS_PER_REVOLUTION),
        "motor_gear_ratio": p.MOTOR_GEAR_RATIO,
        "encoder_noise_std": p.ENCODER_NOISE_STD,
        "imu_orientation": p.IMU_ORIENTATION.reshape(3, 1).copy(),
        "gyro_noise_stds": p.GYRO_NOISE_STDS.copy(),
        "magnetometer_noise_stds": p.MAGNETOMETER_NOISE_STDS.copy(),
        "magnetometer_z_avg": p.MAGNETOMETER_Z_AVG,
        "magnetometer_xy_avg": p.MAGNETOMETER_XY_AVG,
        "accelerometer_noise_stds": p.ACCELEROMETER_NOISE_STDS.copy(),
        "orientation_noise_std": p.ORIENTATION_NOISE_STD,
        "obstacles": obstacles,
    }
