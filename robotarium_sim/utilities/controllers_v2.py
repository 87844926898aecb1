"""V2.0.0's unicycle and pose controllers (``create_uni_position_controller``,
``create_pose_controller_clf``, ``create_pose_controller_hybrid`` and the parking variants), with
V2.0.0's signatures, defaults and behaviour (checked against the reference by
``tests/test_reference_compat.py``).

Names that exist only in V2.0.0; both :mod:`robotarium_sim.utilities.controllers` (the classic
rps module, whose star import gives them too) and :mod:`robotarium_sim.v2.utilities.controllers`
re-export them. The V2 form of ``create_si_position_controller`` (other defaults) is in the
latter.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from robotarium_sim import validation
from robotarium_sim.utilities.controller_laws import ApproachThenTurn, Controller, limit_norm
from robotarium_sim.utilities.transformations import (
    heading_error_mapping,
    project_ahead,
    unicycle_for_point_velocity,
    wrap_to_pi,
)

__all__ = [
    "create_pose_controller_clf",
    "create_pose_controller_hybrid",
    "create_pose_parking_controller_clf",
    "create_pose_parking_controller_hybrid",
    "create_uni_position_controller",
]


def create_uni_position_controller(
    x_velocity_gain: float = 0.8,
    y_velocity_gain: float = 0.8,
    velocity_magnitude_limit: float = 0.15,
    projection_distance: float = 0.03,
) -> Controller:
    """V2.0.0: drive unicycles to points through the point ``projection_distance`` ahead.

    The projected points ``p = x + d [cos theta; sin theta]`` follow
    ``diag(kx, ky) (goal - p)`` capped at ``velocity_magnitude_limit``, turned into unicycle
    inputs by ``v = heading . dp``, ``w = (normal . dp) / d`` (no angular clip, as V2.0.0).

    Returns
    -------
    callable
        ``position_controller_uni(states (3, N), poses (2, N)) -> dxu (2, N)`` ``[v; w]``.
    """
    kx = validation.real("x_velocity_gain", x_velocity_gain, positive=True)
    ky = validation.real("y_velocity_gain", y_velocity_gain, positive=True)
    limit = validation.real("velocity_magnitude_limit", velocity_magnitude_limit, nonnegative=True)
    d = validation.real("projection_distance", projection_distance, positive=True)
    gains = np.array([[kx], [ky]])

    def position_controller_uni(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 2, x.shape[1], finite=False)
        dxi = limit_norm(gains * (goal - project_ahead(x, d)), limit)
        return unicycle_for_point_velocity(dxi, x, d, np.inf)

    return position_controller_uni


def _pose_clf_velocities(
    x: np.ndarray, goal: np.ndarray, gamma: float, k: float, h: float
) -> np.ndarray:
    """V2.0.0's CLF pose law ``(2, N)`` (no special case on the goal position)."""
    dx, dy = goal[0] - x[0], goal[1] - x[1]
    c, s = np.cos(goal[2]), np.sin(goal[2])
    ex, ey = c * dx + s * dy, -s * dx + c * dy  # R(-theta_goal) (p_goal - p)
    e = np.hypot(ex, ey)
    theta = np.arctan2(ey, ex)
    alpha = wrap_to_pi(theta - (x[2] - goal[2]))
    ca = np.cos(alpha)
    small = np.abs(alpha) < 1e-6  # V2.0.0's threshold for sin(alpha) / alpha -> 1
    sinc_alpha = np.ones_like(alpha)
    np.divide(np.sin(alpha), alpha, out=sinc_alpha, where=~small)
    return np.vstack((gamma * e * ca, k * alpha + gamma * ca * sinc_alpha * (alpha + h * theta)))


def create_pose_controller_clf(
    approach_angle_gain: float = 1,
    desired_angle_gain: float = 2.7,
    rotation_error_gain: float = 1,
    wheel_velocity_limit: float = 10.0,
    wheel_radius: float = 0.016,
    base_length: float = 0.105,
) -> Controller:
    """V2.0.0: the CLF pose controller with each robot's command scaled to a wheel-speed limit.

    The law is that of :func:`create_clf_unicycle_pose_controller` (``sin(alpha) / alpha``
    taken as 1 for ``|alpha| < 1e-6``, as V2.0.0); then, for a differential drive with
    ``wheel_radius`` r and ``base_length`` L, the wheel speeds ``v / r -+ L w / (2 r)``: if the
    larger exceeds ``wheel_velocity_limit`` (rad/s), ``[v; w]`` is scaled down, keeping the
    turning radius.

    Returns
    -------
    callable
        ``controller_clf(states (3, N), poses (3, N)) -> dxu (2, N)``.
    """
    gamma = validation.real("approach_angle_gain", approach_angle_gain)
    k = validation.real("desired_angle_gain", desired_angle_gain)
    h = validation.real("rotation_error_gain", rotation_error_gain)
    wheel_limit = validation.real("wheel_velocity_limit", wheel_velocity_limit, nonnegative=True)
    r = validation.real("wheel_radius", wheel_radius, positive=True)
    base = validation.real("base_length", base_length, positive=True)

    def controller_clf(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
        dxu = _pose_clf_velocities(x, goal, gamma, k, h)
        fastest = np.abs(dxu[0] / r) + np.abs(base * dxu[1] / (2 * r))  # max(|left|, |right|)
        over = fastest > wheel_limit
        scale = np.ones_like(fastest)
        np.divide(wheel_limit, fastest, out=scale, where=over)
        return dxu * scale

    return controller_clf


def create_pose_controller_hybrid(
    linear_velocity_gain: float = 0.8,
    angular_velocity_limit: float = np.pi,
    velocity_magnitude_limit: float = 0.15,
    position_error: float = 0.03,
    position_epsilon: float = 0.01,
    rotation_error: float = 0.05,
    *,
    angular_velocity_gain: float = 2,
) -> Callable[..., Any]:
    """V2.0.0: two-phase pose controller (approach, then rotate) with a remembered phase.

    A robot in the approach phase farther than ``position_error - position_epsilon`` from its
    goal drives towards it: single-integrator velocity ``goal - x`` capped at
    ``velocity_magnitude_limit``, through :func:`create_si_to_uni_dynamics`
    (``linear_velocity_gain``, ``angular_velocity_limit``; V2.0.0's form, see
    :func:`robotarium_sim.v2.utilities.transformations.create_si_to_uni_dynamics`).
    Otherwise, if its heading error exceeds ``rotation_error``, it turns in place at
    ``w = 2 * error`` and its phase becomes "approach" again only if it is farther than
    ``position_error``; otherwise it stops.

    The phase of each robot persists between calls in the returned function (all start in the
    approach phase, and all are reset when the number of robots changes), as in V2.0.0, unless
    the call passes its own ``in_approach_state``.

    Parameters
    ----------
    angular_velocity_gain : float, keyword-only
        Opt-in: the turn-in-place gain (V2.0.0 fixes it at 2).

    Returns
    -------
    callable
        ``controller_hybrid(states (3, N), poses (3, N), in_approach_state=None)`` -> ``dxu``
        ``(2, N)``; with ``in_approach_state`` (``N`` flags, array or list, updated in place)
        it returns ``(dxu, in_approach_state)``.
    """
    gain_v = validation.real("linear_velocity_gain", linear_velocity_gain, positive=True)
    turn_scale = validation.real("angular_velocity_limit", angular_velocity_limit, nonnegative=True)
    speed_cap = validation.real(
        "velocity_magnitude_limit", velocity_magnitude_limit, nonnegative=True
    )
    tol_p = validation.real("position_error", position_error)
    eps = validation.real("position_epsilon", position_epsilon)
    tol_r = validation.real("rotation_error", rotation_error)
    gain_w = validation.real("angular_velocity_gain", angular_velocity_gain)
    # V2.0.0's create_si_to_uni_dynamics: the heading error is measured without the gain.
    si_to_uni = heading_error_mapping(gain_v, turn_scale, gain_in_angle=False)
    law = ApproachThenTurn(si_to_uni, tol_p, eps, tol_r, speed_cap, gain_w)
    remembered = {"approach_state": np.ones(0)}

    def controller_hybrid(
        states: np.ndarray, poses: np.ndarray, in_approach_state: Any = None
    ) -> Any:
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
        n = x.shape[1]
        if in_approach_state is None:
            if remembered["approach_state"].shape[0] != n:
                remembered["approach_state"] = np.ones(n)
            flags = remembered["approach_state"]
        else:
            flags = in_approach_state
            if len(flags) != n:
                raise ValueError(
                    f"in_approach_state must hold one flag per robot ({n}); got {len(flags)}"
                )
        dxu, distance, _, turn = law.step(x, goal, np.asarray(flags, dtype=float) != 0)
        for i in np.flatnonzero(turn):
            flags[i] = 1 if distance[i] > tol_p else 0

        if in_approach_state is not None:
            return dxu, in_approach_state
        return dxu

    return controller_hybrid


def _parking(
    controller: Controller, position_error: float, rotation_error: float, name: str
) -> Controller:
    """``controller`` with the commands of robots strictly inside both tolerances zeroed
    (V2.0.0's parking rule), as a function called ``name``."""
    tol_p = validation.real("position_error", position_error)
    tol_r = validation.real("rotation_error", rotation_error)

    def parking(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        dxu = controller(states, poses)
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 3, finite=False)
        near = np.linalg.norm(x[:2] - goal[:2], axis=0) < tol_p
        aligned = np.abs(wrap_to_pi(x[2] - goal[2])) < tol_r
        dxu[:, near & aligned] = 0.0
        return dxu

    parking.__name__ = parking.__qualname__ = name
    return parking


def create_pose_parking_controller_clf(
    approach_angle_gain: float = 1,
    desired_angle_gain: float = 2.7,
    rotation_error_gain: float = 1,
    wheel_velocity_limit: float = 10.0,
    wheel_radius: float = 0.016,
    base_length: float = 0.105,
    position_error: float = 0.05,
    rotation_error: float = 0.2,
) -> Controller:
    """V2.0.0: :func:`create_pose_controller_clf`, stopped for robots already parked.

    A robot closer than ``position_error`` (strictly) with a heading error below
    ``rotation_error`` (strictly) gets ``[0; 0]``.

    Returns
    -------
    callable
        ``controller_clf_parking(states (3, N), poses (3, N)) -> dxu (2, N)``.
    """
    clf = create_pose_controller_clf(
        approach_angle_gain,
        desired_angle_gain,
        rotation_error_gain,
        wheel_velocity_limit,
        wheel_radius,
        base_length,
    )
    return _parking(clf, position_error, rotation_error, "controller_clf_parking")


def create_pose_parking_controller_hybrid(
    linear_velocity_gain: float = 0.8,
    angular_velocity_limit: float = np.pi,
    velocity_magnitude_limit: float = 0.15,
    position_error: float = 0.05,
    position_epsilon: float = 0.01,
    rotation_error: float = 0.2,
) -> Controller:
    """V2.0.0: :func:`create_pose_controller_hybrid` (its remembered phase), stopped when parked.

    A robot closer than ``position_error`` (strictly) with a heading error below
    ``rotation_error`` (strictly) gets ``[0; 0]``.

    Returns
    -------
    callable
        ``controller_hybrid_parking(states (3, N), poses (3, N)) -> dxu (2, N)``.
    """
    hybrid = create_pose_controller_hybrid(
        linear_velocity_gain,
        angular_velocity_limit,
        velocity_magnitude_limit,
        position_error,
        position_epsilon,
        rotation_error,
    )
    return _parking(hybrid, position_error, rotation_error, "controller_hybrid_parking")
