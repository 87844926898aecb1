"""Mappings between single-integrator and unicycle dynamics, with the rps names and defaults.

Poses are ``(3, N)`` arrays ``[x; y; theta]``, single-integrator velocities ``(2, N)``
``[x_dot; y_dot]``, unicycle velocities ``(2, N)`` ``[v; w]``.

Differences from the reference (``rps.utilities.transformations``), all deliberate:

* None by default in what the functions compute: :func:`create_si_to_uni_dynamics` maps a
  heading error ``e`` to ``limit * e / (pi / 2)`` unclipped (up to twice the limit for a target
  behind), and :func:`create_si_to_uni_dynamics_with_backwards_motion` is the forward mapping, as
  in the classic and v1.0.0 reference. Clipping (``clip_angular_velocity=True``) and really
  reversing (``reverse=True``) are opt-in keywords.
* V2.0.0's ``create_uni_to_si_mapping`` is here too (the name does not clash); the V2 forms of
  the mappings whose behaviour differs are in :mod:`robotarium_sim.v2.utilities.transformations`.
* Bad arguments raise ``ValueError`` naming the argument (the reference asserts), and inputs are
  never modified.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robotarium_sim import validation
from robotarium_sim.barriers.arrays import checked_array

# What ``from rps.utilities.transformations import *`` gives a script: the reference module's
# functions and its ``np``, plus V2.0.0's create_uni_to_si_mapping.
__all__ = [
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_to_si_dynamics",
    "create_uni_to_si_mapping",
    "np",
]

#: ``f(dxi (2, N), poses (3, N)) -> dxu (2, N)`` and the like.
VelocityMap = Callable[[np.ndarray, np.ndarray], np.ndarray]
StateMap = Callable[[np.ndarray], np.ndarray]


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
    linear_velocity_gain: float = 1,
    angular_velocity_limit: float = np.pi,
    *,
    clip_angular_velocity: bool = False,
) -> VelocityMap:
    """Map single-integrator velocities to unicycle inputs by heading error.

    ``v = gain * (heading . dxi)``; ``w = limit * e / (pi / 2)`` with ``e = atan2(normal . dxi,
    v)`` the heading error, as the classic and v1.0.0 reference do: a target behind the robot
    asks for up to twice ``limit``. (V2.0.0 measures ``e`` without the gain:
    :func:`robotarium_sim.v2.utilities.transformations.create_si_to_uni_dynamics`.)

    Parameters
    ----------
    linear_velocity_gain : float
        Positive.
    angular_velocity_limit : float
        Non-negative, rad/s: the turn rate at a heading error of 90 degrees.
    clip_angular_velocity : bool, keyword-only
        Opt-in: clip ``w`` to ``[-limit, limit]`` (so ``limit`` is a true bound).

    Returns
    -------
    callable
        ``si_to_uni_dyn(dxi (2, N), poses (3, N)) -> dxu (2, N)``.
    """
    return heading_error_mapping(
        linear_velocity_gain, angular_velocity_limit, clip=bool(clip_angular_velocity)
    )


def create_si_to_uni_dynamics_with_backwards_motion(
    linear_velocity_gain: float = 1,
    angular_velocity_limit: float = np.pi,
    *,
    reverse: bool = False,
    clip_angular_velocity: bool = False,
) -> VelocityMap:
    """The classic and v1.0.0 "backwards motion" mapping: by default the forward mapping.

    The reference of these releases computes exactly :func:`create_si_to_uni_dynamics` here (the
    v1.0.0 source says so in a TODO), and scripts depend on it: measured, two official examples
    (``si_go_to_point``, ``si_go_to_point_with_plotting``) only end with it, because a robot that
    really reverses parks outside ``at_pose``'s tolerance. V2.0.0's function of the same name
    does reverse: :func:`robotarium_sim.v2.utilities.transformations.
    create_si_to_uni_dynamics_with_backwards_motion`.

    Parameters
    ----------
    linear_velocity_gain, angular_velocity_limit : float
        As :func:`create_si_to_uni_dynamics`.
    reverse : bool, keyword-only
        Opt-in: really drive backwards when the desired velocity points behind the robot
        (``|wrap(atan2(dy, dx) - theta)| >= pi / 2``): ``v < 0`` and the back turns towards the
        target, the heading error measured from the reversed heading (V2.0.0's rule), so
        ``|w| <= limit``.
    clip_angular_velocity : bool, keyword-only
        Opt-in: clip ``w`` to ``[-limit, limit]``.

    Returns
    -------
    callable
        ``si_to_uni_dyn(dxi (2, N), poses (3, N)) -> dxu (2, N)``.
    """
    return heading_error_mapping(
        linear_velocity_gain,
        angular_velocity_limit,
        reverse=bool(reverse),
        clip=bool(clip_angular_velocity),
    )


def heading_error_velocities(
    dxi: np.ndarray,
    poses: np.ndarray,
    gain: float,
    limit: float,
    *,
    reverse: bool,
    gain_in_angle: bool = True,
) -> np.ndarray:
    """Unicycle inputs ``(2, N)`` of the heading-error mapping (not clipped).

    ``v = gain (heading . dxi)`` and ``w = limit * atan2(normal . dxi, v) / (pi / 2)``, the
    angle taken against ``v`` (gain included) as the classic release does, or against
    ``heading . dxi`` without the gain (``gain_in_angle=False``) as V2.0.0's forward mapping
    does; the two differ only when ``gain != 1``. With ``reverse``, a robot whose desired
    direction is not strictly within 90 degrees of its heading uses the reversed heading
    (``theta + pi``) for both and drives with ``-v``.
    """
    theta = poses[2]
    if reverse:
        off = wrap_to_pi(np.arctan2(dxi[1], dxi[0]) - theta)
        backwards = ~((off > -np.pi / 2) & (off < np.pi / 2))
        theta = np.where(backwards, wrap_to_pi(theta + np.pi), theta)
    c, s = np.cos(theta), np.sin(theta)
    along = c * dxi[0] + s * dxi[1]
    v = gain * along
    w = limit * np.arctan2(-s * dxi[0] + c * dxi[1], v if gain_in_angle else along) / (np.pi / 2)
    if reverse:
        v = np.where(backwards, -v, v)
    return np.vstack((v, w))


def wrap_to_pi(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi]`` (the rps wrap, ``arctan2(sin, cos)``)."""
    return np.arctan2(np.sin(angle), np.cos(angle))


def heading_error_mapping(
    linear_velocity_gain: float,
    angular_velocity_limit: float,
    *,
    reverse: bool = False,
    clip: bool = False,
    gain_in_angle: bool = True,
) -> VelocityMap:
    """The heading-error mapping of :func:`heading_error_velocities` as a checked function.

    Every release's ``create_si_to_uni_dynamics`` and ``..._with_backwards_motion`` is one of
    these; ``clip`` clips ``w`` to ``[-limit, limit]``.

    Returns
    -------
    callable
        ``si_to_uni_dyn(dxi (2, N), poses (3, N)) -> dxu (2, N)``.
    """
    gain = validation.real("linear_velocity_gain", linear_velocity_gain, positive=True)
    limit = validation.real("angular_velocity_limit", angular_velocity_limit, nonnegative=True)

    def si_to_uni_dyn(dxi: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxi, poses = _checked_velocities_and_poses(dxi, poses, "dxi")
        dxu = heading_error_velocities(
            dxi, poses, gain, limit, reverse=reverse, gain_in_angle=gain_in_angle
        )
        if clip:
            np.clip(dxu[1], -limit, limit, out=dxu[1])
        return dxu

    return si_to_uni_dyn


def create_si_to_uni_mapping(
    projection_distance: float = 0.05, angular_velocity_limit: float = np.pi
) -> tuple[VelocityMap, StateMap]:
    """Control the point ``projection_distance`` ahead of each robot as a single integrator.

    Parameters
    ----------
    projection_distance : float
        Positive, metres.
    angular_velocity_limit : float
        Non-negative rad/s (``inf`` allowed: no limit, V2.0.0's mapping); ``w`` is clipped to it
        as in the classic reference.

    Returns
    -------
    si_to_uni_dyn : callable
        ``(dxi (2, N), poses (3, N)) -> dxu (2, N)``: ``v = heading . dxi``,
        ``w = (normal . dxi) / projection_distance`` clipped to the angular limit.
    uni_to_si_states : callable
        ``poses (3, N) -> points (2, N)``, the projected points.
    """
    distance = validation.real("projection_distance", projection_distance, positive=True)
    limit = validation.real(
        "angular_velocity_limit", angular_velocity_limit, nonnegative=True, allow_inf=True
    )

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
    distance = validation.real("projection_distance", projection_distance, positive=True)

    def uni_to_si_dyn(dxu: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxu, poses = _checked_velocities_and_poses(dxu, poses, "dxu")
        return point_velocity(dxu, poses, distance)

    return uni_to_si_dyn


def create_uni_to_si_mapping(
    projection_distance: float = 0.05,
) -> tuple[VelocityMap, Callable[[np.ndarray, np.ndarray], np.ndarray]]:
    """V2.0.0: the point ``projection_distance`` ahead, from unicycle to single integrator.

    Returns
    -------
    uni_to_si_dyn : callable
        ``(dxu (2, N), poses (3, N)) -> dxi (2, N)``, the velocity of the projected points
        (as :func:`create_uni_to_si_dynamics`).
    si_to_uni_states : callable
        ``(uni_states (3, N), si_states (2, N)) -> (2, N)``: the robot centres under points
        ``si_states`` projected along the headings of ``uni_states``,
        ``si_states - projection_distance [cos theta; sin theta]``.
    """
    distance = validation.real("projection_distance", projection_distance, positive=True)
    uni_to_si_dyn = create_uni_to_si_dynamics(distance)

    def si_to_uni_states(uni_states: np.ndarray, si_states: np.ndarray) -> np.ndarray:
        poses = checked_array("uni_states", uni_states, 3)
        points = checked_array("si_states", si_states, 2, poses.shape[1])
        return points - (project_ahead(poses, distance) - poses[:2])

    return uni_to_si_dyn, si_to_uni_states
