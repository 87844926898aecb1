"""Controllers of robotarium_sim.utilities.controllers: formulas, limits and closed-loop runs.

Closed-loop runs integrate the unicycle exactly over each 0.033 s control step (constant v, w
give a circular arc) after clipping the commands to the testbed's speed limits, as the classic
simulator does.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Iterator
from contextlib import contextmanager

import numpy as np
import pytest

from robotarium_sim.constants import MAX_ANGULAR_VELOCITY, MAX_LINEAR_VELOCITY, TIME_STEP
from robotarium_sim.utilities.controllers import (
    create_clf_unicycle_pose_controller,
    create_clf_unicycle_position_controller,
    create_hybrid_unicycle_pose_controller,
    create_si_position_controller,
)


@contextmanager
def strict_numerics() -> Iterator[None]:
    """Turn every floating-point warning (division by zero, invalid, overflow) into an error."""
    with np.errstate(all="raise"), warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


def wrap(angle: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(angle), np.cos(angle))


def unicycle_step(x: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
    """Exact unicycle motion over ``dt`` with constant ``[v; w]`` (arc, or segment if w = 0)."""
    v, w = u
    th = x[2]
    straight = np.abs(w) < 1e-12
    w_safe = np.where(straight, 1.0, w)
    dx = np.where(straight, v * dt * np.cos(th), v / w_safe * (np.sin(th + w * dt) - np.sin(th)))
    dy = np.where(straight, v * dt * np.sin(th), -v / w_safe * (np.cos(th + w * dt) - np.cos(th)))
    return np.vstack((x[0] + dx, x[1] + dy, x[2] + w * dt))


def closed_loop(
    controller: Callable[[np.ndarray, np.ndarray], np.ndarray],
    x0: np.ndarray,
    goal: np.ndarray,
    seconds: float,
) -> np.ndarray:
    """Poses after ``seconds`` of control with the testbed's velocity clipping."""
    x = x0.astype(float).copy()
    for _ in range(round(seconds / TIME_STEP)):
        u = controller(x, goal)
        assert np.all(np.isfinite(u))
        u = np.vstack(
            (
                np.clip(u[0], -MAX_LINEAR_VELOCITY, MAX_LINEAR_VELOCITY),
                np.clip(u[1], -MAX_ANGULAR_VELOCITY, MAX_ANGULAR_VELOCITY),
            )
        )
        x = unicycle_step(x, u, TIME_STEP)
    return x


def test_unicycle_step_is_exact_on_a_circle() -> None:
    # v = 0.1, w = 1 for pi seconds: half a circle of radius 0.1 from (0, 0) heading +x.
    x = np.array([[0.0], [0.0], [0.0]])
    steps = 1000
    for _ in range(steps):
        x = unicycle_step(x, np.array([[0.1], [1.0]]), math.pi / steps)
    np.testing.assert_allclose(x[:, 0], [0.0, 0.2, math.pi], atol=1e-12)


# --------------------------------------------------------------------------- SI position


def test_si_position_controller_gain_and_magnitude_limit() -> None:
    ctrl = create_si_position_controller()  # gains 1, limit 0.15
    xi = np.array([[0.0, 0.0, 1.0], [0.0, 0.0, 1.0]])
    goals = np.array([[0.1, 1.0, 1.0], [0.05, 0.0, 1.0]])
    with strict_numerics():
        u = ctrl(xi, goals)
    np.testing.assert_allclose(u, [[0.1, 0.15, 0.0], [0.05, 0.0, 0.0]], atol=1e-15)

    ctrl = create_si_position_controller(
        x_velocity_gain=2, y_velocity_gain=0.5, velocity_magnitude_limit=1
    )
    np.testing.assert_allclose(ctrl(np.zeros((2, 1)), np.array([[0.3], [0.4]])), [[0.6], [0.2]])


def test_si_position_controller_saturates_along_the_command() -> None:
    rng = np.random.default_rng(7)
    xi = rng.uniform(-1.5, 1.5, (2, 200))
    goals = rng.uniform(-1.5, 1.5, (2, 200))
    ctrl = create_si_position_controller(x_velocity_gain=2, y_velocity_gain=1)
    u = ctrl(xi, goals)
    raw = np.array([[2.0], [1.0]]) * (goals - xi)
    norms = np.linalg.norm(u, axis=0)
    assert norms.max() <= 0.15 + 1e-15
    np.testing.assert_allclose(norms, np.minimum(np.linalg.norm(raw, axis=0), 0.15), rtol=1e-12)
    # Same direction as the unsaturated command.
    cross = u[0] * raw[1] - u[1] * raw[0]
    assert np.max(np.abs(cross)) < 1e-12
    assert np.all(np.sum(u * raw, axis=0) > 0)


def test_si_position_controller_zero_limit_gives_zero_without_warnings() -> None:
    ctrl = create_si_position_controller(velocity_magnitude_limit=0)
    with strict_numerics():
        u = ctrl(np.zeros((2, 2)), np.array([[0.0, 1.0], [0.0, 1.0]]))
    np.testing.assert_array_equal(u, np.zeros((2, 2)))


def test_si_position_controller_rejects_bad_input() -> None:
    ctrl = create_si_position_controller()
    with pytest.raises(ValueError, match="xi"):
        ctrl(np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="positions"):
        ctrl(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="x_velocity_gain"):
        create_si_position_controller(x_velocity_gain=0)
    with pytest.raises(ValueError, match="velocity_magnitude_limit"):
        create_si_position_controller(velocity_magnitude_limit=-0.1)


# --------------------------------------------------------------------- CLF unicycle position


def test_clf_position_controller_formula() -> None:
    ctrl = create_clf_unicycle_position_controller()  # k_v 0.8, k_w 3
    states = np.array([[0.0, 0.0, 0.5], [0.0, 0.0, 0.5], [0.0, 0.0, 1.0]])
    goals = np.array([[1.0, -1.0, 0.5], [1.0, 0.0, 0.5]])
    with strict_numerics():
        u = ctrl(states, goals)
    # Goal at 45 degrees, distance sqrt(2): v = 0.8, w = 3. Goal behind: back up. On goal: 0.
    np.testing.assert_allclose(u, [[0.8, -0.8, 0.0], [3.0, 0.0, 0.0]], atol=1e-12)


def test_clf_position_controller_reaches_goals() -> None:
    # Headings towards, across and away from the goal; 30 s of clipped, exactly integrated motion.
    x0 = np.array(
        [
            [-1.2, 1.0, 0.0, -0.5, 1.3],
            [-0.6, 0.7, -0.8, 0.5, -0.2],
            [0.0, math.pi, 1.5, -2.5, math.pi / 2],
        ]
    )
    goals = np.array([[1.0, -1.0, 0.2, 0.8, 1.3], [0.5, -0.6, 0.8, -0.7, -0.2]])
    with strict_numerics():
        x = closed_loop(create_clf_unicycle_position_controller(), x0, goals, 30.0)
    distance = np.linalg.norm(x[:2] - goals, axis=0)
    assert distance.max() < 0.05, distance


def test_clf_position_controller_rejects_bad_input() -> None:
    ctrl = create_clf_unicycle_position_controller()
    with pytest.raises(ValueError, match="states"):
        ctrl(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="positions"):
        ctrl(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="linear_velocity_gain"):
        create_clf_unicycle_position_controller(linear_velocity_gain=-1)


# ------------------------------------------------------------------------- CLF unicycle pose


def _clf_pose_scalar(
    state: np.ndarray, pose: np.ndarray, gamma: float, k: float, h: float
) -> tuple[float, float]:
    """The pose law for one robot, written out with scalars (non-degenerate alpha only)."""
    c, s = math.cos(pose[2]), math.sin(pose[2])
    dx, dy = pose[0] - state[0], pose[1] - state[1]
    ex, ey = c * dx + s * dy, -s * dx + c * dy
    e = math.hypot(ex, ey)
    theta = math.atan2(ey, ex)
    a = theta - (state[2] - pose[2])
    a = math.atan2(math.sin(a), math.cos(a))
    return gamma * e * math.cos(a), k * a + gamma * math.cos(a) * math.sin(a) / a * (a + h * theta)


def test_clf_pose_controller_matches_scalar_formula() -> None:
    rng = np.random.default_rng(11)
    states = np.vstack((rng.uniform(-1.5, 1.5, (2, 50)), rng.uniform(-np.pi, np.pi, 50)))
    poses = np.vstack((rng.uniform(-1.5, 1.5, (2, 50)), rng.uniform(-np.pi, np.pi, 50)))
    ctrl = create_clf_unicycle_pose_controller(
        approach_angle_gain=1.3, desired_angle_gain=2.1, rotation_error_gain=0.7
    )
    u = ctrl(states, poses)
    expected = np.array(
        [_clf_pose_scalar(states[:, i], poses[:, i], 1.3, 2.1, 0.7) for i in range(50)]
    ).T
    np.testing.assert_allclose(u, expected, rtol=1e-10, atol=1e-12)


def test_clf_pose_controller_degenerate_angles_are_finite_limits() -> None:
    ctrl = create_clf_unicycle_pose_controller()  # gamma 1, k 2.7, h 1
    states = np.array(
        [
            [-1.0, -1.0, 0.3, 0.3, 0.5],
            [0.0, -1.0, -0.2, -0.2, 0.5],
            [0.0, math.pi / 4, -1.0, 2.0, 1.0],
        ]
    )
    poses = np.array(
        [
            [0.0, 0.0, 0.3, 0.3, 0.5],
            [0.0, 0.0, -0.2, -0.2, 0.5],
            [0.0, 0.0, 2.0, 2.0, 1.0],
        ]
    )
    with strict_numerics():
        u = ctrl(states, poses)
    # 0: straight behind the goal, facing it (alpha = 0, theta = 0; the reference gives NaN).
    # 1: heading at the goal with theta = pi/4 (alpha = 0): w = gamma h theta.
    # 2: on the goal position, heading off by 3 rad: turn only, w = k a + gamma cos a sin a.
    # 3, 4: exactly at the goal pose: stop.
    expected = np.array(
        [
            [1.0, math.sqrt(2), 0.0, 0.0, 0.0],
            [0.0, math.pi / 4, 2.7 * 3.0 + math.cos(3.0) * math.sin(3.0), 0.0, 0.0],
        ]
    )
    np.testing.assert_allclose(u, expected, atol=1e-12)


def test_clf_pose_controller_reaches_and_holds_poses() -> None:
    x0 = np.array(
        [
            [-1.2, 0.3, -1.0, 1.0, 0.0, -0.6],
            [-0.6, -0.2, 0.0, 0.8, 0.0, 0.4],
            [0.0, -1.0, 0.0, 0.0, 2.5, -2.0],
        ]
    )
    goals = np.array(
        [
            [0.8, 0.3, 0.0, -1.0, 0.0, 0.9],
            [0.5, -0.2, 0.0, -0.7, 0.0, -0.5],
            [math.pi / 2, 2.0, 0.0, math.pi, -0.5, 3.0],
        ]
    )  # robot 1 starts on its goal position, robot 2 right behind its goal facing it
    with strict_numerics():
        x = closed_loop(create_clf_unicycle_pose_controller(), x0, goals, 30.0)
        assert np.linalg.norm(x[:2] - goals[:2], axis=0).max() < 0.01
        assert np.abs(wrap(x[2] - goals[2])).max() < 0.05
        # ... and stays: a controller that chases the polar angle at rounding-noise distances
        # wanders off in heading here.
        x = closed_loop(create_clf_unicycle_pose_controller(), x, goals, 30.0)
    assert np.linalg.norm(x[:2] - goals[:2], axis=0).max() < 0.01
    assert np.abs(wrap(x[2] - goals[2])).max() < 0.05


def test_clf_pose_controller_rejects_bad_input() -> None:
    ctrl = create_clf_unicycle_pose_controller()
    with pytest.raises(ValueError, match="poses"):
        ctrl(np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="states"):
        ctrl(np.zeros(3), np.zeros((3, 1)))


# ------------------------------------------------------------------------ hybrid unicycle pose


def test_hybrid_controller_phases() -> None:
    ctrl = create_hybrid_unicycle_pose_controller()
    states = np.array(
        [[0.0, 0.0, 0.5, 0.5], [0.0, 0.0, 0.5, 0.5], [0.0, 0.0, 0.0, 1.0]],
    )
    poses = np.array(
        [[1.0, 0.0, 0.51, 0.5], [0.0, 1.0, 0.5, 0.5], [0.0, 0.0, 1.0, 1.03]],
    )
    with strict_numerics():
        u = ctrl(states, poses)
    # 0: goal straight ahead, speed capped at 0.15. 1: goal 90 degrees left: the reference map
    # gives w = limit * (pi/2) / (pi/2) = pi. 2: 0.01 m away (< 0.05 - 0.02), heading off 1 rad:
    # turn in place with gain 2. 3: on the goal, heading off 0.03 < 0.05: stop.
    np.testing.assert_allclose(u, [[0.15, 0.0, 0.0, 0.0], [0.0, math.pi, 2.0, 0.0]], atol=1e-12)


def test_hybrid_controller_reaches_poses() -> None:
    x0 = np.array(
        [[-1.2, 0.3, 1.0, 0.0], [-0.6, -0.2, 0.8, 0.0], [0.0, -1.0, 0.0, 2.5]],
    )
    goals = np.array(
        [[0.8, 0.3, -1.0, 0.0], [0.5, -0.2, -0.7, 0.0], [math.pi / 2, 2.0, math.pi, -0.5]],
    )
    with strict_numerics():
        x = closed_loop(create_hybrid_unicycle_pose_controller(), x0, goals, 30.0)
    distance = np.linalg.norm(x[:2] - goals[:2], axis=0)
    rotation = np.abs(wrap(x[2] - goals[2]))
    assert distance.max() <= 0.05 - 0.02 + 1e-9, distance
    assert rotation.max() <= 0.05 + 1e-9, rotation


def test_hybrid_controller_approach_state_hysteresis() -> None:
    ctrl = create_hybrid_unicycle_pose_controller()
    goal = np.array([[0.0], [0.0], [1.0]])
    state = np.ones(1, dtype=bool)
    # 0.01 m away with a heading error: turns and clears the approach flag.
    u = ctrl(np.array([[0.01], [0.0], [0.0]]), goal, state)
    np.testing.assert_allclose(u[:, 0], [0.0, 2.0])
    assert not state[0]
    # Pushed to 0.04 m (inside position_error): keeps turning instead of re-approaching...
    u = ctrl(np.array([[0.04], [0.0], [0.0]]), goal, state)
    np.testing.assert_allclose(u[:, 0], [0.0, 2.0])
    assert not state[0]
    # ...whereas without the flag the controller approaches again (the reference's behaviour).
    u = ctrl(np.array([[0.04], [0.0], [0.0]]), goal)
    assert u[0, 0] < 0  # goal behind: the reference map backs up
    # Pushed beyond 0.05 m: the flag is set again and the next call approaches.
    ctrl(np.array([[0.06], [0.0], [0.0]]), goal, state)
    assert state[0]
    u = ctrl(np.array([[0.06], [0.0], [0.0]]), goal, state)
    assert u[0, 0] < 0
    with pytest.raises(ValueError, match="approach_state"):
        ctrl(np.zeros((3, 2)), np.zeros((3, 2)), np.ones(3, dtype=bool))
