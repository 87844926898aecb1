"""Response runs: physics of one event, dispatch of busy robots, Poisson streams."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coverage_policies.domain import Domain
from coverage_policies.policies import PAPER_DENSITY
from coverage_policies.response import (
    DEFAULT_DRIVE_ANGLE,
    DETOUR_ANGLE,
    DETOUR_REACH,
    STATION_TOLERANCE,
    detour_point,
    poisson_arrivals,
    run_response,
    summarize,
)
from coverage_policies.targets import sample_targets
from robotarium_sim.constants import MAX_ANGULAR_VELOCITY, TIME_STEP

# Start-up transient allowed on top of (d - r) / v: PyBullet's wheel spin-up plus one step
# of capture discretisation.
TRANSIENT = 0.15


def _one_robot(heading: float, speed: float, backend: str = "pybullet"):
    return run_response(
        np.array([[-0.5], [0.0], [heading]]), [speed], [[0.5, 0.0]], backend=backend, dwell=0.2
    )


@pytest.mark.parametrize("speed", [0.2, 0.1])
def test_straight_ahead_matches_distance_over_speed(speed: float) -> None:
    r = _one_robot(0.0, speed)
    d = 1.0
    assert r.completed and r.captured.all()
    assert r.predicted[0] == pytest.approx(d / speed)
    assert r.predicted_from_station[0] == pytest.approx(d / speed)
    # Within 5% of d / v (the capture radius takes 5% off a metre) ...
    assert abs(r.measured[0] / (d / speed) - 1.0) <= 0.05
    # ... and (d - r) / v plus no more than the start-up transient.
    excess = r.measured[0] - (d - 0.05) / speed
    assert -TIME_STEP <= excess <= TRANSIENT
    assert 1.0 - TIME_STEP <= r.capture_ratios[0] <= 1.0 + TRANSIENT * speed / (d - 0.05)
    assert r.heading_error[0] == pytest.approx(0.0, abs=1e-9)
    assert r.safety.ok and r.barrier_steps[0] == 0


def test_event_behind_costs_the_turn() -> None:
    r = _one_robot(math.pi, 0.2)
    d, v = 1.0, 0.2
    assert r.completed and r.heading_error[0] == pytest.approx(math.pi)
    turn = (math.pi - DEFAULT_DRIVE_ANGLE) / MAX_ANGULAR_VELOCITY  # in place, at the limit
    # At least the turn on top of the straight drive to the capture circle, (d - r) / v.
    assert r.measured[0] - (d - 0.05) / v >= turn
    assert r.measured[0] - d / v >= turn - 0.05 / v
    assert r.measured[0] - (d - 0.05) / v <= math.pi / MAX_ANGULAR_VELOCITY + 2 * TRANSIENT
    assert r.safety.ok and r.barrier_steps[0] == 0  # alone: the barrier never acts


def test_robot_returns_to_station_after_dwell() -> None:
    r = _one_robot(0.0, 0.2, backend="kinematic")
    end = r.poses[-1][:, 0]
    assert math.hypot(end[0] + 0.5, end[1]) <= 0.02
    # The run ends after the dwell and the drive back (about 1 m at 0.2 m/s plus the turn).
    assert r.steps * r.dt >= r.capture_times[0] + 0.2 + 0.95 / 0.2


def test_busy_owner_hands_over_to_next_best_free_robot() -> None:
    stations = np.array([[-1.0, 1.0, 0.0], [0.0, 0.0, 0.7], [0.0, math.pi, -math.pi / 2]])
    speeds = np.array([0.1, 0.2, 0.1])
    # Event 0 and 1 both lie in robot 0's cell (MW, stations); 1 arrives while 0 is busy.
    events = np.array([[-0.9, -0.5], [-1.1, 0.4]])
    r = run_response(
        stations, speeds, events, [0.0, 0.5], backend="kinematic", dwell=0.5, rule="owner"
    )
    assert r.completed
    np.testing.assert_array_equal(r.owners, [0, 0])
    np.testing.assert_array_equal(r.handed_over, [False, True])
    # Next-best by ||q - p_i|| / v_i from where the free robots are at dispatch.
    x = r.poses[round(r.dispatch_times[1] / r.dt)]
    t = np.hypot(events[1, 0] - x[0], events[1, 1] - x[1]) / speeds
    t[0] = np.inf
    assert r.responders[1] == int(np.argmin(t))
    assert r.predicted[1] == pytest.approx(t[r.responders[1]])
    np.testing.assert_allclose(r.waiting, [0.0, 0.0], atol=TIME_STEP)
    assert r.safety.collisions == 0 and r.barrier_failures == 0


def test_event_waits_when_no_robot_is_free() -> None:
    stations = np.array([[-0.8, 0.8], [0.0, 0.0], [0.0, math.pi]])
    events = np.array([[-0.8, 0.5], [0.8, -0.5], [0.0, 0.6]])
    r = run_response(stations, [0.2, 0.2], events, [0.0, 0.0, 0.1], backend="kinematic", dwell=1.0)
    assert r.completed and r.captured.all()
    # Event 2 waits until the first robot finishes its dwell, then is served from there.
    first_free = min(r.capture_times[:2]) + 1.0
    assert r.dispatch_times[2] == pytest.approx(first_free, abs=1.5 * TIME_STEP)
    assert r.waiting[2] == pytest.approx(r.dispatch_times[2] - 0.1)
    assert r.waiting[2] > 1.0
    assert r.responders[2] == r.responders[int(np.argmin(r.capture_times[:2]))]


def _stream(seed: int, backend: str = "kinematic"):
    rng = np.random.default_rng(seed)
    inner = Domain(-1.45, 1.45, -0.85, 0.85)  # reachable through the walls' barrier
    events = sample_targets(PAPER_DENSITY, 10, inner, rng)
    arrivals = poisson_arrivals(0.6, 10, rng)
    stations = np.array(
        [[-1.0, 0.0, 1.0, -0.4, 0.5], [-0.5, 0.5, -0.5, -0.1, 0.3], [0.0, 1.0, 2.0, 3.0, -1.0]]
    )
    speeds = np.array([0.05, 0.1, 0.15, 0.1, 0.2])
    return run_response(
        stations, speeds, events, arrivals, backend=backend, dwell=0.5, max_time=300.0
    )


def test_poisson_stream_serves_every_event_once_without_collisions() -> None:
    r = _stream(3)
    m = r.events.shape[0]
    assert r.completed and r.captured.all()
    assert np.all(r.responders >= 0)
    assert np.all(r.dispatch_times >= r.arrival_times - 1e-12)
    assert np.all(r.capture_times > r.dispatch_times)
    # Each capture: the responder's centre is within the capture radius at that step.
    for j in range(m):
        x = r.poses[round(r.capture_times[j] / r.dt)]
        i = r.responders[j]
        assert math.hypot(*(x[:2, i] - r.events[j])) <= 0.05
    # A robot travels to one event at a time: its trips do not overlap.
    for i in range(r.speeds.size):
        mine = np.flatnonzero(r.responders == i)
        order = mine[np.argsort(r.dispatch_times[mine])]
        assert np.all(r.dispatch_times[order[1:]] >= r.capture_times[order[:-1]])
    assert r.safety.collisions == 0 and r.safety.boundary_violations == 0
    assert r.barrier_failures == 0
    assert np.all(r.ratios[np.isfinite(r.ratios)] >= 0.8)


def test_seeded_runs_repeat_bit_identically() -> None:
    a, b = _stream(7), _stream(7)
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.capture_times, b.capture_times)
    np.testing.assert_array_equal(a.responders, b.responders)
    c, d = _one_robot(2.0, 0.15), _one_robot(2.0, 0.15)
    np.testing.assert_array_equal(c.poses, d.poses)


def test_single_event_mode_releases_after_all_are_home() -> None:
    stations = np.array([[-0.6, 0.6], [0.0, 0.0], [0.0, 0.0]])
    events = np.array([[-0.6, 0.5], [0.6, 0.5], [-0.2, -0.4]])
    r = run_response(stations, [0.2, 0.1], events, backend="kinematic", dwell=0.3)
    assert r.completed and r.captured.all()
    np.testing.assert_array_equal(r.waiting, 0.0)
    # The next event appears no earlier than the previous capture, dwell and drive home.
    assert np.all(r.arrival_times[1:] > r.capture_times[:-1] + 0.3)


def test_fastest_rule_owner_is_the_quickest_robot() -> None:
    stations = np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, math.pi]])
    # Nearer robot 0 but robot 1 is four times faster.
    r = run_response(stations, [0.05, 0.2], [[-0.2, 0.0]], rule="fastest", backend="kinematic")
    assert r.owners[0] == 1 and r.responders[0] == 1
    assert r.predicted[0] == pytest.approx(0.7 / 0.2)


def test_poisson_arrivals_are_seeded_exponential_gaps() -> None:
    t = poisson_arrivals(2.0, 20_000, 11)
    np.testing.assert_array_equal(t, poisson_arrivals(2.0, 20_000, np.random.default_rng(11)))
    gaps = np.diff(np.concatenate(([0.0], t)))
    assert np.all(gaps > 0)
    assert gaps.mean() == pytest.approx(0.5, rel=0.03)
    assert gaps.std() == pytest.approx(0.5, rel=0.03)
    with pytest.raises(ValueError, match="rate"):
        poisson_arrivals(0.0, 3, 1)
    with pytest.raises(ValueError, match="rng"):
        poisson_arrivals(1.0, 3, None)  # type: ignore[arg-type]


def test_bad_arguments_are_named() -> None:
    st = np.zeros((3, 1))
    with pytest.raises(ValueError, match="GRITSbot limit"):
        run_response(st, [0.25], [[0.5, 0.0]], backend="kinematic")
    with pytest.raises(ValueError, match="speeds"):
        run_response(st, [0.1, 0.1], [[0.5, 0.0]], backend="kinematic")
    with pytest.raises(ValueError, match="rule"):
        run_response(st, [0.1], [[0.5, 0.0]], rule="nearest", backend="kinematic")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="arrival_times"):
        run_response(st, [0.1], [[0.5, 0.0]], [-1.0], backend="kinematic")
    with pytest.raises(ValueError, match="capture_radius"):
        run_response(st, [0.1], [[0.5, 0.0]], capture_radius=0.0, backend="kinematic")
    with pytest.raises(ValueError, match="events"):
        run_response(st, [0.1], [[0.5, 0.0, 1.0]], backend="kinematic")


def test_event_the_walls_keep_out_of_reach_is_abandoned_not_lost() -> None:
    # 0.02 m from the wall: the barrier keeps the projected point 0.085 m inside, so the
    # centre cannot come within 0.05 m when driving at the wall.
    st = np.array([[1.0], [0.0], [0.0]])
    r = run_response(st, [0.2], [[1.58, 0.0]], backend="kinematic", dwell=0.2, give_up=(1.0, 2.0))
    assert r.completed and r.abandoned[0] and not r.captured[0]
    assert r.wall_distance[0] == pytest.approx(0.02)
    assert np.isnan(r.ratios[0])
    assert r.steps * r.dt >= r.predicted[0] + 2.0
    assert r.safety.boundary_violations == 0


def test_departures_group_the_ratios() -> None:
    r = _stream(3)
    groups = r.departures()
    assert groups["all"]["count"] == r.captured.sum()
    assert groups["turn"]["count"] == np.sum(r.captured & (r.heading_error > math.pi / 2))
    assert groups["clear"]["count"] + groups["barrier"]["count"] <= groups["all"]["count"]
    np.testing.assert_allclose(groups["all"]["mean"], np.nanmean(r.ratios))
    empty = summarize([np.nan])
    assert empty["count"] == 0 and math.isnan(empty["mean"])
    assert summarize([1.0, 3.0])["median"] == 2.0


@pytest.mark.slow
def test_poisson_stream_on_pybullet_has_no_collisions() -> None:
    r = _stream(3, backend="pybullet")
    assert r.completed and r.captured.all()
    assert r.safety.collisions == 0 and r.safety.body_contacts == 0
    assert r.safety.boundary_violations == 0 and r.barrier_failures == 0


def test_rate_and_rng_draw_the_poisson_stream() -> None:
    st = np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, math.pi]])
    q = np.array([[-0.5, 0.4], [0.5, -0.4]])
    r = run_response(st, [0.2, 0.2], q, rate=0.5, rng=5, backend="kinematic", dwell=0.1)
    np.testing.assert_array_equal(r.arrival_times, poisson_arrivals(0.5, 2, 5))
    with pytest.raises(ValueError, match="rng is required"):
        run_response(st, [0.2, 0.2], q, rate=0.5, backend="kinematic")
    with pytest.raises(ValueError, match="not both"):
        run_response(st, [0.2, 0.2], q, [0.0, 1.0], rate=0.5, rng=1, backend="kinematic")


def _head_on(backend: str):
    # A (fast, owner of the event by its weight) at one end of the line y = 0, B holding its
    # station between A and the event: the certificate stops A head-on. Before the deadlock
    # detour A crept against B until give_up (3 x 7 s + 10 s) and abandoned the event.
    stations = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    return run_response(
        stations,
        [0.2, 0.2],
        [[0.4, 0.0]],
        kind="mw",
        weights=[1.0, 0.01],
        backend=backend,
        dwell=0.2,
        max_time=60.0,
    )


@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
def test_head_on_deadlock_is_resolved_by_a_detour(backend: str) -> None:
    r = _head_on(backend)
    assert r.owners[0] == 0 and r.responders[0] == 0
    assert r.captured[0] and not r.abandoned[0] and np.isnan(r.abandon_times[0])
    assert r.predicted[0] == pytest.approx(1.4 / 0.2)
    assert r.measured[0] < 3.0 * r.predicted[0] + 5.0
    # It went round B on the way out and on the way back.
    assert r.detours[0] > 0 and r.return_detours > 0
    assert r.departures()["detour"]["count"] == 1
    assert r.completed and r.capture_radius == 0.05
    # Both robots home again (B was pushed aside), no contact.
    end = r.poses[-1]
    home = np.hypot(end[0] - r.stations[0], end[1] - r.stations[1])
    assert np.all(home <= STATION_TOLERANCE)
    assert r.safety.collisions == 0 and r.safety.body_contacts == 0
    assert r.safety.boundary_violations == 0 and r.barrier_failures == 0


def test_head_on_detour_repeats_bit_identically() -> None:
    a, b = _head_on("pybullet"), _head_on("pybullet")
    np.testing.assert_array_equal(a.poses, b.poses)
    np.testing.assert_array_equal(a.detours, b.detours)
    assert a.return_detours == b.return_detours


def test_detour_point_turns_right_and_keeps_off_the_walls() -> None:
    walls = np.array([-1.6, 1.6, -1.0, 1.0])
    p = detour_point(np.array([0.0, 0.0]), np.array([1.0, 0.0]), walls, 0.135)
    a = -DETOUR_ANGLE
    np.testing.assert_allclose(p, [DETOUR_REACH * math.cos(a), DETOUR_REACH * math.sin(a)])
    # Heading east along the bottom wall: no room on the right, so the detour is on the left.
    q = detour_point(np.array([0.0, -0.8]), np.array([1.0, -0.8]), walls, 0.135)
    np.testing.assert_allclose(q, [DETOUR_REACH * math.cos(a), -0.8 - DETOUR_REACH * math.sin(a)])
    # Clipped inside the margin.
    c = detour_point(np.array([1.4, 0.0]), np.array([1.4, -1.0]), walls, 0.135)
    assert c[0] <= 1.6 - 0.135 + 1e-12


def test_abandon_times_are_when_the_responder_gave_up() -> None:
    st = np.array([[1.0], [0.0], [0.0]])
    r = run_response(st, [0.2], [[1.58, 0.0]], backend="kinematic", dwell=0.2, give_up=(1.0, 2.0))
    assert r.abandoned[0]
    # Given up at the first step past predicted + 2 s of travel.
    limit = r.dispatch_times[0] + r.predicted[0] + 2.0
    assert limit < r.abandon_times[0] <= limit + 1.5 * TIME_STEP
    assert r.detours.shape == (1,) and r.capture_radius == 0.05
