"""V2.0.0's ``rps.utilities.sensors``: the distance sensors simulated on 2-D segments.

These are the reference's pure functions (same names, arguments and results): rays from
each robot's 7 sensors against line-segment obstacles and, in :func:`simulate_distance_sensors`,
the other robots as discs. The simulator itself measures in its physics
(:mod:`robotarium_sim.sensors`); these functions are for scripts that call them directly.
By default the noise is drawn from numpy's global state one number at a time in the
reference's order, so after the same ``np.random.seed`` the readings are the reference's,
bit for bit. Differences, both opt-in or on error only: the keyword ``rng`` (a seed, a
Generator or a RandomState, leaving the global state alone), and bad arguments raise
``ValueError`` naming the argument.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robotarium_sim import validation
from robotarium_sim.sensors.geometry import ray_circle_distances, ray_segment_distances
from robotarium_sim.utilities.pose_draws import as_generator

#: What ``rng`` accepts: None (numpy's global state, as the reference), an integer seed, a
#: Generator, or a legacy RandomState.
RandomLike = int | np.random.Generator | np.random.RandomState | None


def _checked(
    poses: np.ndarray, obstacles: np.ndarray | None, orientation: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    poses = validation.real_matrix("poses", poses, 3, finite=False)
    orientation = validation.real_matrix(
        "distance_sensors_orientation", orientation, 3, finite=False
    )
    if obstacles is None or np.size(obstacles) == 0:
        segments = np.zeros((0, 2, 2))
    else:
        segments = np.asarray(obstacles, dtype=float)
        if segments.ndim != 3 or segments.shape[1:] != (2, 2):
            raise ValueError(f"obstacles must have shape (M, 2, 2), got {segments.shape}")
    return poses, segments, orientation


def _rays(
    poses: np.ndarray, orientation: np.ndarray, distance_sensor_range: float
) -> tuple[np.ndarray, np.ndarray]:
    """Origins and full-length ray vectors ``(N S, 2)``, robot-major."""
    c, s = np.cos(poses[2])[:, None], np.sin(poses[2])[:, None]
    x = poses[0][:, None] + c * orientation[0] - s * orientation[1]
    y = poses[1][:, None] + s * orientation[0] + c * orientation[1]
    angle = poses[2][:, None] + orientation[2]
    origins = np.stack((x, y), axis=-1).reshape(-1, 2)
    rays = distance_sensor_range * np.stack((np.cos(angle), np.sin(angle)), -1).reshape(-1, 2)
    return origins, rays


def _draws(
    rng: RandomLike,
) -> tuple[Callable[[], float], Callable[..., float], Callable[[], float]]:
    """Uniform, uniform-on-an-interval and standard-normal draws of one number each."""
    if rng is None:  # numpy's global state, as the reference
        return np.random.rand, np.random.uniform, np.random.randn
    if isinstance(rng, np.random.RandomState):
        return rng.rand, rng.uniform, rng.randn
    generator = as_generator(rng)
    return generator.random, generator.uniform, generator.standard_normal


def _readings(
    nearest: np.ndarray,
    distance_sensor_range: float,
    distance_sensor_error: float,
    distance_sensor_dropout_prob: float,
    distance_sensor_outlier_prob: float,
    rng: RandomLike,
) -> np.ndarray:
    """Readings ``(S, N)`` of the true distances ``nearest`` ``(S, N)``, drawn one by one in
    the reference's order (robot by robot, sensor by sensor, only for what is in range)."""
    uniform, between, normal = _draws(rng)
    readings = np.full(nearest.shape, -1.0)
    for i in range(nearest.shape[1]):
        for j in range(nearest.shape[0]):
            distance = float(nearest[j, i])
            if not distance < distance_sensor_range:
                continue
            if uniform() < distance_sensor_dropout_prob:
                continue
            if uniform() < distance_sensor_outlier_prob:
                readings[j, i] = between(0.0, distance_sensor_range)
            else:
                noisy = distance + distance_sensor_error * distance * normal()
                readings[j, i] = min(max(noisy, 0.0), distance_sensor_range)
    return readings


def simulate_distance_sensors_without_robots(
    poses: np.ndarray,
    obstacles: np.ndarray | None,
    distance_sensors_orientation: np.ndarray,
    distance_sensor_range: float,
    distance_sensor_error: float,
    distance_sensor_dropout_prob: float,
    distance_sensor_outlier_prob: float,
    *,
    rng: RandomLike = None,
) -> np.ndarray:
    """Distance readings of every robot's sensors against the obstacles only.

    Sensors sit at ``distance_sensors_orientation`` from the pose point (no collider offset,
    as the reference).

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)
    obstacles : numpy.ndarray, shape (M, 2, 2), or None
        ``obstacles[m, 0]`` and ``obstacles[m, 1]`` are the ``(x, y)`` ends of segment m.
    distance_sensors_orientation : numpy.ndarray, shape (3, S)
        Robot-frame x, y and heading of each sensor.
    distance_sensor_range : float
        Metres; only what is closer is seen.
    distance_sensor_error : float
        Standard deviation of a reading as a fraction of the true distance.
    distance_sensor_dropout_prob, distance_sensor_outlier_prob : float
        Probabilities of a lost reading (-1) and of a uniform one over the range.
    rng : int, numpy.random.Generator or numpy.random.RandomState, optional
        Keyword only: the noise's source; numpy's global state when not given.

    Returns
    -------
    numpy.ndarray, shape (S, N)
        Readings in metres; -1 where nothing was seen or the reading was lost.
    """
    poses, segments, orientation = _checked(poses, obstacles, distance_sensors_orientation)
    origins, rays = _rays(poses, orientation, distance_sensor_range)
    nearest = np.full(len(origins), np.inf)
    if len(segments):
        nearest = ray_segment_distances(origins, rays, segments).min(axis=1)
    return _readings(
        nearest.reshape(poses.shape[1], orientation.shape[1]).T,
        distance_sensor_range,
        distance_sensor_error,
        distance_sensor_dropout_prob,
        distance_sensor_outlier_prob,
        rng,
    )


def simulate_distance_sensors(
    poses: np.ndarray,
    obstacles: np.ndarray | None,
    distance_sensors_orientation: np.ndarray,
    robot_diameter: float,
    robot_center_offset: float,
    distance_sensor_range: float,
    distance_sensor_error: float,
    distance_sensor_dropout_prob: float,
    distance_sensor_outlier_prob: float,
    *,
    rng: RandomLike = None,
) -> np.ndarray:
    """Distance readings of every robot's sensors against the obstacles and the other robots.

    Each robot is a disc of ``robot_diameter`` centred ``robot_center_offset`` ahead of its
    pose point, and its sensors sit at ``distance_sensors_orientation`` from that centre. A
    disc is seen, as in the reference, where the ray enters it at a distance of at least 0 and
    its centre projects onto the ray within the range.

    Parameters
    ----------
    poses, obstacles, distance_sensors_orientation
        As :func:`simulate_distance_sensors_without_robots`.
    robot_diameter : float
        Metres.
    robot_center_offset : float
        Metres ahead of the pose point.
    distance_sensor_range, distance_sensor_error, distance_sensor_dropout_prob,
    distance_sensor_outlier_prob, rng
        As :func:`simulate_distance_sensors_without_robots`.

    Returns
    -------
    numpy.ndarray, shape (S, N)
        Readings in metres; -1 where nothing was seen or the reading was lost.
    """
    poses, segments, orientation = _checked(poses, obstacles, distance_sensors_orientation)
    centred = poses.copy()
    centred[:2] += robot_center_offset * np.vstack((np.cos(poses[2]), np.sin(poses[2])))
    origins, rays = _rays(centred, orientation, distance_sensor_range)
    sensors = orientation.shape[1]
    to_robots = ray_circle_distances(
        origins, rays, centred[:2].T, 0.5 * robot_diameter, rule="centre_in_range"
    )
    owner = np.repeat(np.arange(poses.shape[1]), sensors)
    to_robots[np.arange(len(owner)), owner] = np.inf
    nearest = to_robots.min(axis=1) if to_robots.size else np.full(len(origins), np.inf)
    if len(segments):
        nearest = np.minimum(nearest, ray_segment_distances(origins, rays, segments).min(axis=1))
    return _readings(
        nearest.reshape(poses.shape[1], sensors).T,
        distance_sensor_range,
        distance_sensor_error,
        distance_sensor_dropout_prob,
        distance_sensor_outlier_prob,
        rng,
    )
