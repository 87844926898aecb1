"""Mappings between single-integrator and unicycle dynamics, with the rps names and defaults.

Poses are ``(3, N)`` arrays ``[x; y; theta]``, single-integrator velocities ``(2, N)``
``[x_dot; y_dot]``, unicycle velocities ``(2, N)`` ``[v; w]``.

Differences from the reference (``rps.utilities.transformations``), all deliberate:

* ``si_to_uni_dyn`` of :func:`create_si_to_uni_dynamics` clips ``w`` to the angular limit; the
  reference maps a heading error ``e`` to ``limit * e / (pi / 2)``, which reaches twice the limit
  for a target behind the robot.
* :func:`create_si_to_uni_dynamics_with_backwards_motion` really drives backwards when the
  desired velocity points behind the robot (the reference's is the forward mapping).
* Bad arguments raise ``ValueError`` naming the argument (the reference asserts), and inputs are
  never modified.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from robotarium_sim.barriers.arrays import checked_array

__all__ = [
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_to_si_dynamics",
]

#: ``f(dxi (2, N), poses (3, N)) -> dxu (2, N)`` and the like.
VelocityMap = Callable[[np.ndarray, np.ndarray], np.ndarray]
StateMap = Callable[[np.ndarray], np.ndarray]


def _check_parameter(name: str, value: float, *, allow_zero: bool = False) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a number; got {value!r}") from error
    if not math.isfinite(number) or number < 0.0 or (number == 0.0 and not allow_zero):
        bound = "non-negative" if allow_zero else "positive"
        raise ValueError(f"{name} must be finite and {bound}; got {value!r}")
    return number


def _checked_velocities_and_poses(
    velocities: object, poses: object, name: str
) -> tuple[np.ndarray, np.ndarray]:
    velocities = checked_array(name, velocities, 2)
    return velocities, checked_array("poses", poses, 3, velocities.shape[1])


def project_ahead(poses: np.ndarray, projection_distance: float) -> np.ndarray:
    """Points ``projection_distance`` ahead of each robot, shape ``(2, N)``.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)
    """
    theta = poses[2]
    return poses[:2] + projection_distance * np.vstack((np.cos(theta), np.sin(theta)))


def point_velocity(dxu: np.ndarray, poses: np.ndarray, projection_distance: float) -> np.ndarray:
    """Velocity ``(2, N)`` of the projected points under unicycle inputs ``dxu`` ``(2, N)``."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    v, w = dxu[0], dxu[1]
    return np.vstack((c * v - projection_distance * s * w, s * v + projection_distance * c * w))


def unicycle_for_point_velocity(
    dxi: np.ndarray, poses: np.ndarray, projection_distance: float, angular_velocity_limit: float
) -> np.ndarray:
    """Unicycle inputs ``(2, N)`` that give the projected points velocity ``dxi`` ``(2, N)``.

    ``w`` is clipped to ``[-angular_velocity_limit, angular_velocity_limit]`` (as the reference
    does), so where the clip acts the point velocity differs from ``dxi`` sideways.
    """
    c, s = np.cos(poses[2]), np.sin(poses[2])
    v = c * dxi[0] + s * dxi[1]
    w = (-s * dxi[0] + c * dxi[1]) / projection_distance
    return np.vstack((v, np.clip(w, -angular_velocity_limit, angular_velocity_limit)))


def create_si_to_uni_dynamics(
    linear_velocity_gain: float = 1, angular_velocity_limit: float = np.pi
) -> VelocityMap:
    """Map single-integrator velocities to unicycle inputs by heading error.

    ``v = gain * (heading . dxi)``; ``w = limit * e / (pi / 2)`` with ``e = atan2(normal . dxi,
    v)`` the heading error, clipped to ``[-limit, limit]``.

    Parameters
    ----------
    linear_velocity_gain : float
        Positive.
    angular_velocity_limit : float
        Non-negative, rad/s.

    Returns
    -------
    callable
        ``si_to_uni_dyn(dxi (2, N), poses (3, N)) -> dxu (2, N)``.
    """
    gain = _check_parameter("linear_velocity_gain", linear_velocity_gain)
    limit = _check_parameter("angular_velocity_limit", angular_velocity_limit, allow_zero=True)

    return _heading_error_map(gain, limit, backwards=False)


def create_si_to_uni_dynamics_with_backwards_motion(
    linear_velocity_gain: float = 1, angular_velocity_limit: float = np.pi
) -> VelocityMap:
    """Like :func:`create_si_to_uni_dynamics`, but drive backwards when that turns less.

    When the desired velocity points behind the robot (``heading . dxi < 0``) the robot reverses
    (``v < 0``) and turns its back towards the target: the heading error is measured from the
    reversed heading, so it never exceeds ``pi / 2`` and ``|w| <= limit`` always.

    Returns
    -------
    callable
        ``si_to_uni_dyn(dxi (2, N), poses (3, N)) -> dxu (2, N)``.
    """
    gain = _check_parameter("linear_velocity_gain", linear_velocity_gain)
    limit = _check_parameter("angular_velocity_limit", angular_velocity_limit, allow_zero=True)

    return _heading_error_map(gain, limit, backwards=True)


def _heading_error_map(gain: float, limit: float, *, backwards: bool) -> VelocityMap:
    """``v = gain (heading . dxi)``, ``w = limit * error / (pi / 2)`` clipped to the limit, the
    heading error measured from the reversed heading where ``backwards`` and ``v < 0``."""

    def si_to_uni_dyn(dxi: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxi, poses = _checked_velocities_and_poses(dxi, poses, "dxi")
        c, s = np.cos(poses[2]), np.sin(poses[2])
        v = gain * (c * dxi[0] + s * dxi[1])
        normal = -s * dxi[0] + c * dxi[1]
        error = np.arctan2(normal, v)
        if backwards:
            # Reversing flips both the heading and its normal; -v is then the forward part.
            error = np.where(v < 0.0, np.arctan2(-normal, -v), error)
        w = limit * error / (np.pi / 2)
        return np.vstack((v, np.clip(w, -limit, limit)))

    return si_to_uni_dyn


def create_si_to_uni_mapping(
    projection_distance: float = 0.05, angular_velocity_limit: float = np.pi
) -> tuple[VelocityMap, StateMap]:
    """Control the point ``projection_distance`` ahead of each robot as a single integrator.

    Returns
    -------
    si_to_uni_dyn : callable
        ``(dxi (2, N), poses (3, N)) -> dxu (2, N)``: ``v = heading . dxi``,
        ``w = (normal . dxi) / projection_distance`` clipped to the angular limit.
    uni_to_si_states : callable
        ``poses (3, N) -> points (2, N)``, the projected points.
    """
    distance = _check_parameter("projection_distance", projection_distance)
    limit = _check_parameter("angular_velocity_limit", angular_velocity_limit, allow_zero=True)

    def si_to_uni_dyn(dxi: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxi, poses = _checked_velocities_and_poses(dxi, poses, "dxi")
        return unicycle_for_point_velocity(dxi, poses, distance, limit)

    def uni_to_si_states(poses: np.ndarray) -> np.ndarray:
        return project_ahead(checked_array("poses", poses, 3), distance)

    return si_to_uni_dyn, uni_to_si_states


def create_uni_to_si_dynamics(projection_distance: float = 0.05) -> VelocityMap:
    """Velocity of the point ``projection_distance`` ahead under unicycle inputs.

    Returns
    -------
    callable
        ``uni_to_si_dyn(dxu (2, N), poses (3, N)) -> dxi (2, N)``:
        ``dxi = v heading + projection_distance w normal``.
    """
    distance = _check_parameter("projection_distance", projection_distance)

    def uni_to_si_dyn(dxu: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxu, poses = _checked_velocities_and_poses(dxu, poses, "dxu")
        return point_velocity(dxu, poses, distance)

    return uni_to_si_dyn
