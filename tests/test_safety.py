"""The testbed's safety checks by its own definitions."""

from __future__ import annotations

import numpy as np
import pytest

from robotarium_sim.constants import COLLISION_CHECK_OFFSET, COLLISION_DIAMETER
from robotarium_sim.safety import SafetyMonitor, SafetyReport, colliding_pairs

NO_CONTACTS = np.zeros((0, 2), dtype=int)


def test_collision_uses_points_ahead_of_the_robots() -> None:
    # Facing each other, centres 0.18 apart: check points are 0.18 - 2 * 0.025 = 0.13 apart.
    facing = np.array([[0.0, 0.18], [0.0, 0.0], [0.0, np.pi]])
    assert colliding_pairs(facing).tolist() == [[0, 1]]
    # Back to back at the same distance the check points are 0.23 apart: no collision.
    back_to_back = np.array([[0.0, 0.18], [0.0, 0.0], [np.pi, 0.0]])
    assert colliding_pairs(back_to_back).shape == (0, 2)


def test_collision_threshold_is_the_testbed_diameter() -> None:
    gap = COLLISION_DIAMETER
    side_by_side = np.array([[0.0, 0.0], [0.0, gap - 1e-6], [0.0, 0.0]])
    assert len(colliding_pairs(side_by_side)) == 1
    side_by_side[1, 1] = gap + 1e-6
    assert len(colliding_pairs(side_by_side)) == 0
    assert COLLISION_CHECK_OFFSET == 0.025


def test_monitor_counts_boundary_collision_and_actuator_events() -> None:
    monitor = SafetyMonitor(3)
    poses = np.array([[1.7, 0.0, 0.1], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])  # robot 0 out; 1-2 hit
    for _ in range(4):
        monitor.record_command(np.array([False, True, False]))
        monitor.record_poses(poses, np.array([[1, 2]]))
    monitor.record_command(np.zeros(3, dtype=bool))
    report = monitor.report
    assert report.steps == 4
    assert report.boundary_violations == 4
    assert report.collisions == 4
    assert report.actuator_violations == 4
    assert report.body_contacts == 4
    assert report.worst_robot_boundary_steps == 4
    assert report.worst_robot_collision_steps == 4
    assert not report.ok


def test_report_text_names_each_kind_of_event() -> None:
    clean = SafetyReport(steps=100).format()
    assert "No errors" in clean
    assert "approximately 4 real seconds" in clean  # ceil(100 * 0.033)
    text = SafetyReport(
        steps=10,
        worst_robot_collision_events=3,
        actuator_violations=2,
        barrier_failures=1,
        body_contacts=5,
    ).format()
    assert "\t Simulation had 3 iteration(s) where robots collided.\n" in text
    assert "\t Simulation had 2 iteration(s) where the actuator limits of at least one" in text
    assert "\t Simulation had 5 robot-pair contact(s) between bodies" in text
    assert "\t Simulation had 1 barrier certificate failure(s)" in text
    assert "No errors" not in text


def test_report_as_dict_is_plain_data() -> None:
    data = SafetyReport(steps=2, collisions=1).to_dict()
    assert data["collisions"] == 1
    assert data["ok"] is False
    assert all(isinstance(v, (int, bool, list)) for v in data.values())


def test_monitor_without_events_is_ok() -> None:
    monitor = SafetyMonitor(2)
    monitor.record_poses(np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, 0.0]]), NO_CONTACTS)
    assert monitor.report.ok


def test_scaling_to_the_wheel_limit_keeps_the_curvature() -> None:
    from robotarium_sim.drive import scale_to_wheel_limit, unicycle_to_wheels

    commands = np.array([[0.2, 0.05, -0.15], [np.pi, 0.1, 2.0]])
    scaled = scale_to_wheel_limit(commands)
    wheels = unicycle_to_wheels(scaled)
    assert np.max(np.abs(wheels[:, [0, 2]]), axis=0) == pytest.approx([12.5, 12.5])
    assert np.all(np.abs(wheels) <= 12.5)
    np.testing.assert_array_equal(scaled[:, 1], commands[:, 1])  # within the limit: untouched
    np.testing.assert_allclose(scaled[1] / scaled[0], commands[1] / commands[0])
