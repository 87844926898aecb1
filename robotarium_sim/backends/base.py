"""What a physics backend provides to :class:`robotarium_sim.robotarium.Robotarium`.

A backend owns the robots' state. The simulator hands it wheel speeds that are already
clipped to the actuator limit; the backend holds them for one control step and reports the
new poses. Backends never see policies, barrier certificates or safety checks.

For the sensors (:mod:`robotarium_sim.sensors`) a backend also reports each wheel's rotation,
the bodies' motion, casts rays, and holds the obstacles: line segments that robots hit and
rays see.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np


@dataclass(frozen=True)
class BodyMotion:
    """Where the robots' bodies are and how they move, in the world frame.

    Attributes
    ----------
    position : numpy.ndarray, shape (3, N)
        The body frame's origin: the midpoint of the wheel axle, at axle height.
    rotation : numpy.ndarray, shape (N, 3, 3)
        Body-to-world rotation matrices (body x forward, y left, z up).
    linear_velocity : numpy.ndarray, shape (3, N)
        Velocity of the body frame's origin, m/s.
    angular_velocity : numpy.ndarray, shape (3, N)
        Angular velocity of the body, rad/s, world axes.
    """

    position: np.ndarray
    rotation: np.ndarray
    linear_velocity: np.ndarray
    angular_velocity: np.ndarray


@dataclass(frozen=True)
class RayHits:
    """What a batch of K rays hit first.

    Attributes
    ----------
    distance : numpy.ndarray, shape (K,)
        Metres from each ray's origin to its first hit; ``inf`` where nothing was hit within
        the ray's length.
    robot : numpy.ndarray of int, shape (K,)
        Index of the robot hit, ``-1`` where none.
    obstacle : numpy.ndarray of int, shape (K,)
        Index of the obstacle segment hit, ``-1`` where none.
    """

    distance: np.ndarray
    robot: np.ndarray
    obstacle: np.ndarray


def closed_error(backend: object, call: str) -> RuntimeError:
    """The error every backend raises when ``call`` is made after its ``close()``."""
    return RuntimeError(f"{call}() after close(): this {type(backend).__name__} is closed")


@runtime_checkable
class Backend(Protocol):
    """The interface every backend implements.

    Attributes
    ----------
    number_of_robots : int
    time_step : float
        Seconds of simulated time advanced by one :meth:`step`.
    """

    number_of_robots: int
    time_step: float

    def step(self, wheel_speeds: np.ndarray) -> None:
        """Advance one control step with wheel speeds held constant.

        Parameters
        ----------
        wheel_speeds : numpy.ndarray, shape (2, N)
            Rows ``[left; right]`` in rad/s, already within the actuator limit.
        """
        ...

    def poses(self) -> np.ndarray:
        """Return a fresh copy of the poses, shape ``(3, N)``: rows ``[x; y; theta]``,
        theta wrapped to ``(-pi, pi]``."""
        ...

    def touching_pairs(self) -> np.ndarray:
        """Return the pairs of robots whose bodies touch now, shape ``(K, 2)``, ``i < j``."""
        ...

    def close(self) -> None:
        """Release resources (the physics server). Safe to call twice; afterwards every
        other method raises ``RuntimeError`` (:func:`closed_error`)."""
        ...

    def wheel_angles(self) -> np.ndarray:
        """Return each wheel's rotation relative to its body since the start, rad, shape
        ``(2, N)`` ``[left; right]``; positive rolls the robot forward."""
        ...

    def body_motion(self) -> BodyMotion:
        """Return the bodies' positions, orientations and velocities now."""
        ...

    def cast_rays(
        self, origins: np.ndarray, directions: np.ndarray, length: float, owners: np.ndarray
    ) -> RayHits:
        """Cast K straight rays and report the first robot body or obstacle each one meets.

        Parameters
        ----------
        origins : numpy.ndarray, shape (K, 3)
            Start points, world frame.
        directions : numpy.ndarray, shape (K, 3)
            Unit directions.
        length : float
            Length of every ray, metres.
        owners : numpy.ndarray of int, shape (K,)
            The robot each ray belongs to; a ray never sees its own robot.
        """
        ...

    def add_obstacles(self, segments: np.ndarray, solid: bool = True) -> None:
        """Add static line-segment obstacles, shape ``(M, 2, 2)``: ``segments[m, k]`` is the
        ``(x, y)`` of end ``k`` of segment ``m``. Rays see them; robots hit them if ``solid``
        and the backend simulates contact."""
        ...

    def obstacle_contacts(self) -> np.ndarray:
        """Return ``(robot, obstacle)`` index pairs touching (solid obstacles) or overlapping
        (the others) now, shape ``(K, 2)``."""
        ...
