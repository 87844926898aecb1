"""Distance rays of :class:`~robotarium_sim.backends.pybullet_backend.PyBulletBackend`: batches
of ``rayTestBatch``, the plane estimate that shortens them, the tables from PyBullet body ids to
robots and obstacles, and the correction that measures a hit on an obstacle's face on to its
segment."""

from __future__ import annotations

import numpy as np

from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.backends.pybullet_world import BODY_GROUP, OBSTACLE_GROUP
from robotarium_sim.robots import RobotSpec
from robotarium_sim.sensors.geometry import (
    ray_circle_distances,
    ray_segment_distances,
    segment_crossings,
)

#: PyBullet refuses larger ray batches.
MAX_RAYS_PER_BATCH = 16384


def collider_centres(poses: np.ndarray, robot: RobotSpec) -> np.ndarray:
    """Centres ``(N, 2)`` of the robots' collider discs at poses ``(3, N)``."""
    heading = np.vstack((np.cos(poses[2]), np.sin(poses[2])))
    return (poses[:2] + robot.collider_offset * heading).T


def first_meeting_in_plane(
    poses: np.ndarray,
    robot: RobotSpec,
    segments: np.ndarray,
    origins: np.ndarray,
    unit: np.ndarray,
    length: float,
    owner: np.ndarray,
) -> np.ndarray:
    """Per ray, the distance to the nearest other robot's disc (a little widened) or segment
    ``(M, 2, 2)`` in the plane, from the poses ``(3, N)``; ``inf`` where none lies within
    ``length``."""
    centres = collider_centres(poses, robot)
    start, rays = origins[:, :2], length * unit[:, :2]
    to_robots = ray_circle_distances(start, rays, centres, 0.5 * robot.diameter + 0.005)
    to_robots[np.arange(len(owner)), owner] = np.inf
    nearest = to_robots.min(axis=1)
    if len(segments):
        nearest = np.minimum(nearest, ray_segment_distances(start, rays, segments).min(1))
    return nearest


def ray_batch(cid: int, starts: np.ndarray, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Object ids (``-1`` none) and hit fractions of rays ``(K, 3)`` -> ``(K, 3)`` that see robot
    bodies and obstacles."""
    ids, fractions = [], []
    for first in range(0, len(starts), MAX_RAYS_PER_BATCH):
        results = pybullet.rayTestBatch(
            starts[first : first + MAX_RAYS_PER_BATCH].tolist(),
            ends[first : first + MAX_RAYS_PER_BATCH].tolist(),
            collisionFilterMask=BODY_GROUP | OBSTACLE_GROUP,
            physicsClientId=cid,
        )
        ids.extend(result[0] for result in results)
        fractions.extend(result[2] for result in results)
    return np.array(ids, dtype=np.int64), np.array(fractions, dtype=np.float64)


def body_tables(
    robots: list[int], obstacle_bodies: list[int], obstacle_index: list[int]
) -> tuple[np.ndarray, np.ndarray]:
    """Robot index and obstacle (segment) index by PyBullet body id, ``-1`` for others."""
    size = max([*robots, *obstacle_bodies, 0]) + 1
    robot_of = np.full(size, -1, dtype=np.int64)
    robot_of[robots] = np.arange(len(robots))
    obstacle_of = np.full(size, -1, dtype=np.int64)
    obstacle_of[obstacle_bodies] = obstacle_index
    return robot_of, obstacle_of


def onto_segments(
    segments: np.ndarray,
    origins: np.ndarray,
    unit: np.ndarray,
    length: float,
    distance: np.ndarray,
    obstacle: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Measure rays that hit an obstacle's face on to its segment (``segments`` ``(M, 2, 2)``):
    where the ray crosses the segment within ``length``; beyond it, nothing is seen."""
    rays = np.flatnonzero(obstacle >= 0)
    if not rays.size:
        return distance, obstacle
    hit = segments[obstacle[rays]]
    # Look far along the ray: at a glancing hit the segment lies well past the face.
    reach = 1e3
    along = reach * segment_crossings(
        origins[rays, :2], reach * unit[rays, :2], hit[:, 0], hit[:, 1]
    )
    # No crossing: the ray clipped the box's end (or a corner); the face distance stands.
    crossed = np.isfinite(along)
    beyond = crossed & (along > length)
    distance = distance.copy()
    obstacle = obstacle.copy()
    distance[rays[crossed & ~beyond]] = along[crossed & ~beyond]
    distance[rays[beyond]] = np.inf
    obstacle[rays[beyond]] = -1
    return distance, obstacle
