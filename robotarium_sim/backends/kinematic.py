"""Exact unicycle kinematics: the reference twin of the PyBullet backend.

Also holds the input checks that every backend shares.
"""

from __future__ import annotations

import numpy as np

from robotarium_sim.backends.base import BodyMotion, RayHits, closed_error
from robotarium_sim.constants import ROBOT_DIAMETER, TIME_STEP
from robotarium_sim.drive import wheels_to_unicycle
from robotarium_sim.robots import RobotSpec, robot_spec
from robotarium_sim.sensors.geometry import (
    ray_circle_distances,
    ray_segment_distances,
    segment_point_distances,
)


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


#: Integration rules of :class:`KinematicBackend`.
INTEGRATIONS = ("arc", "euler")


class KinematicBackend:
    """Robots as ideal unicycles, integrated exactly over each step (or as rps integrates them).

    With wheel speeds held constant over a step, each robot moves on a circular arc (a
    straight segment when the turn rate is zero); this backend applies that arc with no
    approximation. ``integration="euler"`` instead takes the reference simulators' own step
    (every rps release: the position moves ``v T`` along the heading at the start of the
    step, then the heading turns by ``w T``), so that a script's trajectory can be compared
    with the reference's step by step; the two differ by ``v T^2 w / 2`` per step. Robots pass
    through each other and through obstacles; :meth:`touching_pairs`
    and :meth:`obstacle_contacts` only report it. For the sensors, each robot's body is the
    disc of its robot's ``diameter`` centred ``collider_offset`` ahead of the pose point (as
    the reference simulators see robots), and rays are cast in the plane, exactly.

    Parameters
    ----------
    initial_poses : numpy.ndarray, shape (3, N)
        Rows ``[x; y; theta]``.
    time_step : float
        Seconds per :meth:`step`.
    robot : str or RobotSpec
        ``"gritsbot"`` or ``"gternal"``; sets the drive and body geometry.
    wheel_radius, base_length : float, optional
        Drive geometry, metres; the robot's when not given.
    integration : {"arc", "euler"}
        ``"arc"`` (default): the exact arc. ``"euler"``: the reference simulators' step.
    """

    def __init__(
        self,
        initial_poses: np.ndarray,
        *,
        time_step: float = TIME_STEP,
        robot: str | RobotSpec = "gritsbot",
        wheel_radius: float | None = None,
        base_length: float | None = None,
        integration: str = "arc",
    ) -> None:
        if integration not in INTEGRATIONS:
            raise ValueError(f"integration must be one of {INTEGRATIONS}; got {integration!r}")
        self.integration = integration
        if not (np.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be a positive number of seconds, got {time_step}")
        self.robot: RobotSpec = robot_spec(robot)
        self._poses = check_initial_poses(initial_poses)
        self._poses[2] = wrap_angle(self._poses[2])
        self.number_of_robots: int = self._poses.shape[1]
        self.time_step: float = float(time_step)
        self._wheel_radius = float(
            self.robot.wheel_radius if wheel_radius is None else wheel_radius
        )
        self._base_length = float(self.robot.base_length if base_length is None else base_length)
        self._wheel_angles = np.zeros((2, self.number_of_robots))
        self._unicycle = np.zeros((2, self.number_of_robots))  # [v; w] of the last step
        self._segments = np.zeros((0, 2, 2))
        self._closed = False

    def step(self, wheel_speeds: np.ndarray) -> None:
        """Advance one step with wheel speeds ``(2, N)`` ``[left; right]`` rad/s held."""
        self._require_open("step")
        speeds = check_wheel_speeds(wheel_speeds, self.number_of_robots)
        self._unicycle = wheels_to_unicycle(speeds, self._wheel_radius, self._base_length)
        self._wheel_angles += speeds * self.time_step
        v, w = self._unicycle
        theta = self._poses[2]
        dtheta = w * self.time_step
        if self.integration == "euler":
            self._poses[0] += v * self.time_step * np.cos(theta)
            self._poses[1] += v * self.time_step * np.sin(theta)
            turned = theta + dtheta
            self._poses[2] = np.arctan2(np.sin(turned), np.cos(turned))  # rps's wrap, bit for bit
            return
        # Chord of the arc: length v*T*sinc(dtheta/2) along the mid-step heading; numpy's sinc
        # is sin(pi x)/(pi x), exact and smooth through dtheta = 0 (the straight line).
        chord = v * self.time_step * np.sinc(dtheta / (2.0 * np.pi))
        mid = theta + 0.5 * dtheta
        self._poses[0] += chord * np.cos(mid)
        self._poses[1] += chord * np.sin(mid)
        self._poses[2] = wrap_angle(theta + dtheta)

    def poses(self) -> np.ndarray:
        """Copy of the poses, shape ``(3, N)``, theta in ``(-pi, pi]``."""
        self._require_open("poses")
        return self._poses.copy()

    def touching_pairs(self) -> np.ndarray:
        """Pairs ``(K, 2)``, ``i < j``, whose body discs (the robot's diameter) overlap."""
        self._require_open("touching_pairs")
        return discs_overlapping(self._body_centres(), self.robot.diameter)

    def close(self) -> None:
        """Nothing to release; afterwards the other methods refuse to run, as PyBullet's do
        (``RuntimeError``). Safe to call twice."""
        self._closed = True

    def _require_open(self, call: str) -> None:
        if self._closed:
            raise closed_error(self, call)

    # -- sensor support ---------------------------------------------------------------------

    def _body_centres(self) -> np.ndarray:
        """Centres ``(2, N)`` of the body discs."""
        heading = np.vstack((np.cos(self._poses[2]), np.sin(self._poses[2])))
        return self._poses[:2] + self.robot.collider_offset * heading

    def wheel_angles(self) -> np.ndarray:
        """Integrated wheel speeds since the start, rad, ``(2, N)`` ``[left; right]``."""
        self._require_open("wheel_angles")
        return self._wheel_angles.copy()

    def body_motion(self) -> BodyMotion:
        """Level bodies at axle height, moving with the last step's ``[v; w]``."""
        self._require_open("body_motion")
        n = self.number_of_robots
        theta = self._poses[2]
        c, s = np.cos(theta), np.sin(theta)
        rotation = np.zeros((n, 3, 3))
        rotation[:, 0, 0], rotation[:, 0, 1] = c, -s
        rotation[:, 1, 0], rotation[:, 1, 1] = s, c
        rotation[:, 2, 2] = 1.0
        v, w = self._unicycle
        return BodyMotion(
            position=np.vstack((self._poses[:2], np.full(n, self._wheel_radius))),
            rotation=rotation,
            linear_velocity=np.vstack((v * c, v * s, np.zeros(n))),
            angular_velocity=np.vstack((np.zeros(n), np.zeros(n), w)),
        )

    def cast_rays(
        self, origins: np.ndarray, directions: np.ndarray, length: float, owners: np.ndarray
    ) -> RayHits:
        """Rays in the plane (``z`` ignored) against the body discs and obstacle segments."""
        self._require_open("cast_rays")
        start = np.asarray(origins, dtype=float)[:, :2]
        rays = length * np.asarray(directions, dtype=float)[:, :2]
        owner = np.asarray(owners, dtype=np.int64)
        to_robots = ray_circle_distances(
            start, rays, self._body_centres().T, 0.5 * self.robot.diameter
        )
        to_robots[np.arange(len(owner)), owner] = np.inf  # a ray never sees its own robot
        nearest_robot = np.argmin(to_robots, axis=1)
        robot_distance = to_robots[np.arange(len(owner)), nearest_robot]
        distance = robot_distance
        robot = np.where(np.isfinite(robot_distance), nearest_robot, -1)
        obstacle = np.full(len(owner), -1, dtype=np.int64)
        if len(self._segments):
            to_walls = ray_segment_distances(start, rays, self._segments)
            nearest_wall = np.argmin(to_walls, axis=1)
            wall_distance = to_walls[np.arange(len(owner)), nearest_wall]
            wall_first = wall_distance < robot_distance
            distance = np.where(wall_first, wall_distance, robot_distance)
            robot = np.where(wall_first, -1, robot)
            obstacle = np.where(wall_first, nearest_wall, -1)
        return RayHits(distance=distance, robot=robot.astype(np.int64), obstacle=obstacle)

    def add_obstacles(self, segments: np.ndarray, solid: bool = True) -> None:
        """Keep segments ``(M, 2, 2)`` for the rays; robots are not stopped by them, solid or
        not (this backend has no contact)."""
        self._require_open("add_obstacles")
        segments = np.asarray(segments, dtype=float).reshape(-1, 2, 2)
        self._segments = np.concatenate((self._segments, segments))

    def obstacle_contacts(self) -> np.ndarray:
        """Pairs ``(robot, obstacle)`` ``(K, 2)`` whose body disc overlaps the segment."""
        self._require_open("obstacle_contacts")
        if not len(self._segments):
            return np.zeros((0, 2), dtype=np.int64)
        gaps = segment_point_distances(self._body_centres().T, self._segments)
        robot, obstacle = np.nonzero(gaps < 0.5 * self.robot.diameter)
        return np.stack((robot, obstacle), axis=1).astype(np.int64)
