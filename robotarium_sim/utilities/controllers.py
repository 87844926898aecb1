"""Go-to-point and go-to-pose controllers of Robotarium scripts (``rps.utilities.controllers``).

Each ``create_*`` factory takes the reference simulator's gains (same names and defaults) and
returns a function of the robots' states and goals that gives velocities ``(2, N)``: ``[dx; dy]``
for single integrators, ``[v; w]`` for unicycles. Everything is vectorised over robots.

Departures from the reference: the CLF pose controller uses ``sin(alpha) / alpha -> 1`` where the
reference divides by a zero angle ``alpha`` (robot heading straight at the goal gave NaN), and
takes the polar angle as 0 when the robot sits exactly on the goal position; the hybrid pose
controller's hysteresis flag is an optional argument updated in place instead of a mutable default.
Bad arguments raise ``ValueError`` / ``TypeError`` naming the argument instead of ``assert``.

The V2.0.0-only controllers (``create_uni_position_controller``, ``create_pose_controller_clf``,
``create_pose_controller_hybrid`` and the parking variants) are re-exported here from
:mod:`robotarium_sim.utilities.controllers_v2`, with V2.0.0's signatures, defaults and behaviour;
:mod:`robotarium_sim.v2.utilities.controllers` is the V2.0.0 module. The star import also gives
the mappings of :mod:`.transformations` and ``np``, as the reference's does.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robotarium_sim import validation
from robotarium_sim.utilities.controller_laws import ApproachThenTurn, Controller, limit_norm
from robotarium_sim.utilities.controllers_v2 import (
    create_pose_controller_clf,
    create_pose_controller_hybrid,
    create_pose_parking_controller_clf,
    create_pose_parking_controller_hybrid,
    create_uni_position_controller,
)
from robotarium_sim.utilities.transformations import (
    create_si_to_uni_dynamics,
    create_si_to_uni_dynamics_with_backwards_motion,
    create_si_to_uni_mapping,
    create_uni_to_si_dynamics,
    create_uni_to_si_mapping,
    wrap_to_pi,
)

# The reference module starts with ``from rps.utilities.transformations import *``, so its star
# import hands scripts the mappings and ``np`` as well; scripts rely on that.
__all__ = [
    "create_clf_unicycle_pose_controller",
    "create_clf_unicycle_position_controller",
    "create_hybrid_unicycle_pose_controller",
    "create_pose_controller_clf",
    "create_pose_controller_hybrid",
    "create_pose_parking_controller_clf",
    "create_pose_parking_controller_hybrid",
    "create_si_position_controller",
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_position_controller",
    "create_uni_to_si_dynamics",
    "create_uni_to_si_mapping",
    "np",
]

#: Distance (m) under which the CLF pose controller counts a robot as on its goal position.
_ON_GOAL = 1e-9


def create_si_position_controller(
    x_velocity_gain: float = 1,
    y_velocity_gain: float = 1,
    velocity_magnitude_limit: float = 0.15,
) -> Controller:
    """Proportional position controller for single integrators.

    ``u = diag(kx, ky) (goal - x)``, each column scaled down to norm ``velocity_magnitude_limit``
    if longer.

    Parameters
    ----------
    x_velocity_gain, y_velocity_gain : float
        Positive gains on the x and y errors, 1/s.
    velocity_magnitude_limit : float
        Largest speed produced, m/s (non-negative).

    Returns
    -------
    callable
        ``si_position_controller(xi, positions)``: states ``(2, N)``, goal points ``(2, N)``
        -> velocities ``(2, N)`` ``[dx; dy]``.
    """
    kx = validation.real("x_velocity_gain", x_velocity_gain, positive=True)
    ky = validation.real("y_velocity_gain", y_velocity_gain, positive=True)
    limit = validation.real("velocity_magnitude_limit", velocity_magnitude_limit, nonnegative=True)
    gains = np.array([[kx], [ky]])

    def si_position_controller(xi: np.ndarray, positions: np.ndarray) -> np.ndarray:
        x = validation.real_matrix("xi", xi, 2, finite=False)
        goal = validation.real_matrix("positions", positions, 2, x.shape[1], finite=False)
        return limit_norm(gains * (goal - x), limit)

    return si_position_controller


def create_clf_unicycle_position_controller(
    linear_velocity_gain: float = 0.8, angular_velocity_gain: float = 3
) -> Controller:
    """Control-Lyapunov-function position controller for unicycles.

    With ``d`` the distance to the goal and ``phi`` the heading error towards it,
    ``v = k_v d cos(phi)``, ``w = k_w d sin(phi)`` (the robot backs up to goals behind it).

    Parameters
    ----------
    linear_velocity_gain, angular_velocity_gain : float
        Non-negative gains ``k_v`` (1/s) and ``k_w`` (1/(m s)).

    Returns
    -------
    callable
        ``position_uni_clf_controller(states, positions)``: poses ``(3, N)``, goal points
        ``(2, N)`` -> unicycle velocities ``(2, N)`` ``[v; w]``.
    """
    kv = validation.real("linear_velocity_gain", linear_velocity_gain, nonnegative=True)
    kw = validation.real("angular_velocity_gain", angular_velocity_gain, nonnegative=True)

    def position_uni_clf_controller(states: np.ndarray, positions: np.ndarray) -> np.ndarray:
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("positions", positions, 2, x.shape[1], finite=False)
        error = goal - x[:2]
        distance = np.linalg.norm(error, axis=0)
        # atan2(0, 0) is 0, and then distance is 0 too: no special case needed.
        heading_error = np.arctan2(error[1], error[0]) - x[2]
        return np.vstack(
            (kv * distance * np.cos(heading_error), kw * distance * np.sin(heading_error))
        )

    return position_uni_clf_controller


def create_clf_unicycle_pose_controller(
    approach_angle_gain: float = 1,
    desired_angle_gain: float = 2.7,
    rotation_error_gain: float = 1,
) -> Controller:
    """Control-Lyapunov-function pose controller for unicycles (position and heading).

    In the goal's frame, with ``e`` the distance to the goal, ``theta`` the polar angle of the goal
    seen from the robot and ``alpha = wrap(theta - (heading - goal heading))``:
    ``v = gamma e cos(alpha)``,
    ``w = k alpha + gamma cos(alpha) (sin(alpha) / alpha) (alpha + h theta)``,
    with ``sin(alpha) / alpha`` taken as its limit 1 at ``alpha = 0`` and ``theta = 0`` when the
    robot is on the goal position (``e`` below 1e-9 m: the polar angle is undefined there, or
    rounding noise, and 0 makes the robot turn to the goal heading and stay).

    Parameters
    ----------
    approach_angle_gain : float
        ``gamma``, how the robot approaches the goal position.
    desired_angle_gain : float
        ``k``, how fast ``alpha`` is driven to zero.
    rotation_error_gain : float
        ``h``, weight of the polar angle (the final heading error).

    Returns
    -------
    callable
        ``pose_uni_clf_controller(states, poses)``: poses ``(3, N)``, goal poses ``(3, N)``
        -> unicycle velocities ``(2, N)`` ``[v; w]`` (not saturated; the testbed clips).
    """
    gamma = validation.real("approach_angle_gain", approach_angle_gain)
    k = validation.real("desired_angle_gain", desired_angle_gain)
    h = validation.real("rotation_error_gain", rotation_error_gain)

    def pose_uni_clf_controller(states: np.ndarray, poses: np.ndarray) -> np.ndarray:
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
        dx, dy = goal[0] - x[0], goal[1] - x[1]
        c, s = np.cos(goal[2]), np.sin(goal[2])
        # Goal position relative to the robot, in the goal's frame: R(-theta_goal) (p_g - p).
        ex, ey = c * dx + s * dy, -s * dx + c * dy
        e = np.hypot(ex, ey)
        # Below a nanometre the polar angle is rounding noise: count the robot as on the goal
        # (e = 0, theta = 0) so that it only turns to the goal heading instead of wandering.
        on_goal = e <= _ON_GOAL
        e = np.where(on_goal, 0.0, e)
        theta = np.where(on_goal, 0.0, np.arctan2(ey, ex))
        alpha = wrap_to_pi(theta - (x[2] - goal[2]))
        ca = np.cos(alpha)
        sinc_alpha = np.sinc(alpha / np.pi)  # sin(alpha) / alpha, equal to 1 at alpha = 0
        v = gamma * e * ca
        w = k * alpha + gamma * ca * sinc_alpha * (alpha + h * theta)
        return np.vstack((v, w))

    return pose_uni_clf_controller


def _approaching(approach_state: np.ndarray | None, n: int) -> np.ndarray:
    """The approach flags ``(N,)`` of the classic hybrid controller: all set without a state."""
    if approach_state is None:
        return np.ones(n, dtype=bool)
    if not isinstance(approach_state, np.ndarray) or approach_state.shape != (n,):
        raise ValueError(
            f"approach_state must be a numpy array of shape ({n},); got "
            f"{getattr(approach_state, 'shape', type(approach_state).__name__)}"
        )
    return approach_state.astype(bool)


def create_hybrid_unicycle_pose_controller(
    linear_velocity_gain: float = 1,
    angular_velocity_gain: float = 2,
    velocity_magnitude_limit: float = 0.15,
    angular_velocity_limit: float = np.pi,
    position_error: float = 0.05,
    position_epsilon: float = 0.02,
    rotation_error: float = 0.05,
) -> Callable[..., np.ndarray]:
    """Two-phase pose controller: drive to the point, then turn in place to the heading.

    A robot farther than ``position_error - position_epsilon`` from its goal drives towards it
    (single-integrator velocity ``goal - x`` capped at ``velocity_magnitude_limit``, mapped to a
    unicycle by :func:`~robotarium_sim.utilities.transformations.create_si_to_uni_dynamics`);
    otherwise, if its heading error exceeds ``rotation_error``, it turns in place with
    ``w = angular_velocity_gain * error``; otherwise it stops.

    Parameters
    ----------
    linear_velocity_gain : float
        Gain of the single-integrator-to-unicycle map.
    angular_velocity_gain : float
        Turn-in-place gain, 1/s.
    velocity_magnitude_limit : float
        Speed cap of the approach, m/s.
    angular_velocity_limit : float
        Scale of the approach's turn rate, rad/s.
    position_error : float
        Position tolerance, metres; a robot that is turning restarts its approach only when
        pushed farther than this (with ``approach_state``).
    position_epsilon : float
        The approach continues until ``position_error - position_epsilon``. The default 0.02 is
        the classic release's; v1.0.0 changed it to 0.03 (pass it to get v1.0.0's behaviour).
    rotation_error : float
        Heading tolerance, radians.

    Returns
    -------
    callable
        ``pose_uni_hybrid_controller(states, poses, approach_state=None)``: poses ``(3, N)``,
        goal poses ``(3, N)`` -> ``[v; w]`` ``(2, N)``; ``input_approach_state`` (the classic
        release's name of the argument) is accepted as well. Without ``approach_state`` every call
        starts in the approach phase (the reference's actual behaviour). A boolean array of shape
        ``(N,)`` passed as ``approach_state`` carries the phase between calls: it is cleared when a
        robot starts turning and set again when the robot is farther than ``position_error``.
    """
    gain_v = validation.real("linear_velocity_gain", linear_velocity_gain, positive=True)
    gain_w = validation.real("angular_velocity_gain", angular_velocity_gain, nonnegative=True)
    speed_cap = validation.real(
        "velocity_magnitude_limit", velocity_magnitude_limit, nonnegative=True
    )
    turn_scale = validation.real("angular_velocity_limit", angular_velocity_limit, nonnegative=True)
    tol_p = validation.real("position_error", position_error, nonnegative=True)
    eps = validation.real("position_epsilon", position_epsilon, nonnegative=True)
    tol_r = validation.real("rotation_error", rotation_error, nonnegative=True)
    si_to_uni = create_si_to_uni_dynamics(gain_v, turn_scale)
    law = ApproachThenTurn(si_to_uni, tol_p, eps, tol_r, speed_cap, gain_w)

    def pose_uni_hybrid_controller(
        states: np.ndarray,
        poses: np.ndarray,
        approach_state: np.ndarray | None = None,
        input_approach_state: np.ndarray | None = None,
    ) -> np.ndarray:
        if approach_state is None:
            approach_state = input_approach_state
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
        dxu, distance, drive, _ = law.step(x, goal, _approaching(approach_state, x.shape[1]))
        if approach_state is not None:
            # Robots not driving re-arm the approach only once pushed beyond the tolerance.
            approach_state[~drive] = distance[~drive] > tol_p
        return dxu

    return pose_uni_hybrid_controller
