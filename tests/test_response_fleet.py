"""The phases of a response run on constructed fleet states: stalls, detours, dispatch."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coverage_policies.response import (
    DETOUR_ANGLE,
    DETOUR_REACH,
    DETOUR_SLACK,
    DWELL,
    IDLE,
    RETURN,
    STALL_FRACTION,
    STALL_TIME,
    STATION_TOLERANCE,
    TRAVEL,
    detour_point,
)
from coverage_policies.response_fleet import EventLog, FleetState, ResponseRules
from robotarium_sim.constants import ARENA, TIME_STEP

WALLS = np.array(ARENA, dtype=float)
MARGIN = 0.135
#: Steps of a stall window: round(2.0 / 0.033) = 61.
WINDOW = 61


def _rules() -> ResponseRules:
    return ResponseRules(
        capture_radius=0.05,
        dwell=1.0,
        give_up=(3.0, 10.0),
        bounds=WALLS,
        detour_margin=MARGIN,
        drive_angle=math.pi / 8,
        turn_gain=4.0,
        projection_distance=0.05,
    )


def _fleet(stations: list[list[float]], speeds: list[float]) -> FleetState:
    xy = np.array(stations, dtype=float).T
    return FleetState.at_stations(xy, np.array(speeds, dtype=float), _rules())


def _pose(x: float, y: float, heading: float = 0.0) -> np.ndarray:
    return np.array([[x], [y], [heading]])


def _stall_step(fleet: FleetState, positions: list[np.ndarray], goals: np.ndarray) -> int:
    """First step at which `detect_stalls` starts a detour, the robot at ``positions[k]``
    in step k (-1: none)."""
    on_task = fleet.state == TRAVEL
    for k, x in enumerate(positions):
        fleet.detect_stalls(x, goals, on_task, k)
        if fleet.detour_left[0] > 0:
            return k
    return -1


def test_window_and_detour_lengths() -> None:
    assert round(STALL_TIME / TIME_STEP) == WINDOW
    f = _fleet([[1.0, 0.0], [0.0, 0.5]], [0.2, 0.05])
    # ceil((0.25 / v + 1) / 0.033): 2.25 s -> 69 steps, 6 s -> 182 steps.
    np.testing.assert_array_equal(f.detour_steps, [69, 182])
    assert DETOUR_REACH == 0.25 and DETOUR_SLACK == 1.0


def test_a_returning_robot_that_stands_still_stalls_after_one_window() -> None:
    f = _fleet([[1.0, 0.0]], [0.1])
    f.state[0] = RETURN
    x = _pose(0.0, 0.0)
    goals = f.stations.copy()
    assert _stall_step(f, [x] * (WINDOW + 5), goals) == WINDOW
    assert f.detour_left[0] == f.detour_steps[0] and f.window_start[0] == -1
    # The right-hand rule: DETOUR_ANGLE clockwise of the goal's direction (east).
    a = -DETOUR_ANGLE
    expected = [DETOUR_REACH * math.cos(a), DETOUR_REACH * math.sin(a)]
    np.testing.assert_allclose(f.detour_goal[:, 0], expected, atol=1e-15)
    np.testing.assert_array_equal(
        f.detour_goal[:, 0], detour_point(x[:2, 0], goals[:, 0], WALLS, MARGIN)
    )


@pytest.mark.parametrize(("progress", "stalls"), [(0.049, True), (0.051, False)])
def test_stall_threshold_is_a_quarter_of_what_the_speed_allows(
    progress: float, stalls: bool
) -> None:
    # v = 0.1 m/s: 0.2 m in a window (less than the 0.98 m left), a quarter of it is 0.05 m.
    assert STALL_FRACTION * min(0.1 * STALL_TIME, 1.0 - STATION_TOLERANCE) == pytest.approx(0.05)
    f = _fleet([[1.0, 0.0]], [0.1])
    f.state[0] = RETURN
    path = [_pose(progress * k / WINDOW, 0.0) for k in range(WINDOW + 1)]
    assert _stall_step(f, path, f.stations.copy()) == (WINDOW if stalls else -1)
    if not stalls:  # the window starts again from there
        assert f.window_start[0] == WINDOW
        assert f.window_distance[0] == pytest.approx(1.0 - progress)


def test_near_the_goal_the_threshold_shrinks_with_the_distance_left() -> None:
    # A traveller 0.09 m from its event (capture radius 0.05 m): a quarter of the 0.04 m to
    # the capture circle, 0.01 m, is enough progress; 0.009 m is a stall.
    for progress, expect in ((0.009, WINDOW), (0.011, -1)):
        f = _fleet([[0.0, 0.0]], [0.2])
        f.state[0], f.task[0] = TRAVEL, 0
        goals = np.array([[0.09], [0.0]])
        path = [_pose(progress * k / WINDOW, 0.0) for k in range(WINDOW + 1)]
        assert _stall_step(f, path, goals) == expect


def test_idle_and_dwelling_robots_have_no_stall_window() -> None:
    f = _fleet([[1.0, 0.0], [-1.0, 0.0]], [0.1, 0.1])
    f.state[:] = IDLE, DWELL
    f.window_start[:] = 3
    x = np.array([[0.0, -0.5], [0.0, 0.0], [0.0, 0.0]])
    f.detect_stalls(x, f.stations.copy(), f.state == TRAVEL, 10)
    np.testing.assert_array_equal(f.window_start, [-1, -1])
    np.testing.assert_array_equal(f.detour_left, [0, 0])


def test_detour_away_from_the_wall_when_the_right_is_blocked() -> None:
    # Heading east along the bottom wall: the right-hand point is cut, the left one is taken.
    f = _fleet([[1.0, -0.8]], [0.2])
    f.state[0] = RETURN
    x = _pose(0.0, -0.8)
    assert _stall_step(f, [x] * (WINDOW + 1), f.stations.copy()) == WINDOW
    a = DETOUR_ANGLE
    expected = [DETOUR_REACH * math.cos(a), -0.8 + DETOUR_REACH * math.sin(a)]
    np.testing.assert_allclose(f.detour_goal[:, 0], expected, atol=1e-15)


def test_detour_steps_are_counted_and_end_at_the_point_or_in_time() -> None:
    f = _fleet([[1.0, 0.0], [-1.0, 0.0]], [0.2, 0.2])
    log = EventLog.empty(np.array([[1.0, 0.5]]), None, None)
    f.state[:] = TRAVEL, RETURN
    f.task[:] = 0, -1
    f.detour_left[:] = 2, 5
    f.detour_goal[:] = [[0.0, -0.5], [0.3, 0.0]]
    x = np.array([[0.0, -0.5], [0.0, 0.0], [0.0, 0.0]])
    f.advance_detours(x, log)
    np.testing.assert_array_equal(f.detour_left, [1, 0])  # robot 1 is at its detour point
    assert log.detours[0] == 1 and f.return_detours == 1
    f.advance_detours(x, log)  # robot 0's time is up
    np.testing.assert_array_equal(f.detour_left, [0, 0])
    assert log.detours[0] == 2 and f.return_detours == 1


def test_a_robot_on_a_detour_is_not_a_mover_and_heads_for_its_detour_point() -> None:
    f = _fleet([[1.0, 0.0]], [0.2])
    f.state[0], f.detour_left[0], f.window_start[0] = RETURN, 10, -1
    f.detour_goal[:, 0] = [0.0, 0.25]
    x = _pose(0.0, 0.0, heading=math.pi / 2)
    dxu = f.command(x, np.zeros((0, 2)), 100, np.array([1.0]))
    assert f.window_start[0] == -1 and f.detour_left[0] == 10
    # Straight at it, full speed (no holding gain on a detour).
    np.testing.assert_allclose(dxu[:, 0], [0.2, 0.0], atol=1e-15)


def test_returning_robot_on_a_detour_is_not_free_and_dispatch_hands_over() -> None:
    f = _fleet([[0.0, 0.0], [1.0, 0.0], [-1.0, 0.0]], [0.2, 0.1, 0.1])
    f.state[:] = RETURN, RETURN, IDLE
    f.detour_left[0] = 4
    np.testing.assert_array_equal(f.free(), [1, 2])
    # Event owned by robot 0 (cell_owner): it is on a detour, the quickest free one goes.
    log = EventLog.empty(np.array([[0.5, 0.0]]), None, np.array([0]))
    log.release(0.0, all_idle=True)
    x = np.array([[0.0, 0.9, -1.0], [0.0, 0.0, 0.0], [0.0, math.pi, 0.0]])
    log.dispatch_waiting(f, x, 2.0)
    assert log.owners[0] == 0 and log.responders[0] == 1 and log.dispatch[0] == 2.0
    assert log.predicted[0] == pytest.approx(0.4 / 0.1)
    assert log.from_station[0] == pytest.approx(0.5 / 0.1)
    assert log.heading[0] == pytest.approx(0.0, abs=1e-15)
    assert f.state[1] == TRAVEL and f.task[1] == 0 and not log.queue


def test_single_event_mode_waits_for_every_robot_idle() -> None:
    log = EventLog.empty(np.zeros((2, 2)), None, None)
    log.release(1.0, all_idle=False)
    assert not log.queue and log.next_event == 0
    log.release(1.5, all_idle=True)
    assert list(log.queue) == [0] and log.released[0] == 1.5
    log.release(2.0, all_idle=True)  # one waits: the next is not released
    assert list(log.queue) == [0] and np.isnan(log.released[1])


def test_capture_starts_the_service_and_give_up_abandons() -> None:
    f = _fleet([[0.0, 0.0], [1.0, 0.0]], [0.2, 0.2])
    log = EventLog.empty(np.array([[0.5, 0.0], [1.0, 0.9]]), np.zeros(2), None)
    f.state[:] = TRAVEL
    f.task[:] = 0, 1
    log.dispatch[:] = 0.0
    log.predicted[:] = 1.0, 0.1
    f.window_start[:] = 5
    seen: list[tuple[int, int]] = []
    x = np.array([[0.46, 1.0], [0.0, 0.0], [0.0, 0.0]])
    f.arrive(x, 10.4, log, lambda s, m: seen.append((s, m)))
    # Robot 0 within 0.05 m: captured, dwelling until t + 1 s; robot 1 past 3 * 0.1 + 10 s.
    assert log.capture[0] == 10.4 and f.state[0] == DWELL and f.dwell_end[0] == 10.4 + 1.0
    assert log.abandoned[1] and log.abandon_times[1] == 10.4
    assert f.state[1] == RETURN and f.task[1] == -1
    assert seen == [(1, 2), (2, 2)] and log.served == 2
    np.testing.assert_array_equal(f.window_start, [-1, -1])
    f.finish_service(11.4)
    assert f.state[0] == RETURN and f.task[0] == -1


def test_settle_home_and_pushed_off() -> None:
    f = _fleet([[0.0, 0.0], [1.0, 0.0]], [0.2, 0.2])
    f.state[:] = RETURN, IDLE
    f.detour_left[0] = 3
    x = np.array([[0.019, 1.021], [0.0, 0.0], [0.0, 0.0]])
    d = f.settle(x)
    np.testing.assert_allclose(d, [0.019, 0.021])
    np.testing.assert_array_equal(f.state, [IDLE, RETURN])
    assert f.detour_left[0] == 0
