"""The end-of-run report in each release's words, with each release's figures."""

from __future__ import annotations

import numpy as np
import pytest

from robotarium_sim.report_text import classic_report, v2_report
from robotarium_sim.safety import SafetyMonitor, SafetyReport

HEADER = "##### DEBUG OUTPUT #####\n"


def test_classic_words_and_totals() -> None:
    report = SafetyReport(
        steps=100, boundary_violations=28, diameter_collisions=30, actuator_violations=10
    )
    assert classic_report(report, "classic") == (
        HEADER + "Your simulation will take approximately 4 real seconds when deployed on the "
        "Robotarium. \n\n"
        "\t Simulation had 28 iteration(s) robots were outside the boundaries.\n\n"
        "\t Simulation had 30 iteration(s) where robots collided.\n\n"
        "\t Simulation had 10 iteration(s) where the actuator limits were exceeded."
    )


def test_v1_words_and_worst_robot_figures() -> None:
    report = SafetyReport(
        steps=31,
        boundary_violations=28,
        worst_robot_boundary_steps=14,
        worst_robot_collision_events=60,
        collisions=90,
        actuator_violations=3,
    )
    text = classic_report(report, "v1")
    assert text.startswith(HEADER + "Your simulation will take approximately 2 real seconds")
    assert "\t Simulation had 14 iteration(s) robots were outside the boundaries.\n\n" in text
    assert "\t Simulation had 60 iteration(s) where robots collided.\n\n" in text
    assert text.endswith(
        "\t Simulation had 3 iteration(s) where the actuator limits of at least one robot were "
        "exceeded and thresholded to their maximum rotational velocity."
    )


def test_classic_clean_run_and_our_extra_counts() -> None:
    clean = classic_report(SafetyReport(steps=10), "classic")
    assert clean.endswith(
        "Robotarium. \n\nNo errors in your simulation! Acceptance of your experiment is likely!"
    )
    # The physics-level counts follow the release's verdict, which they do not change.
    extra = classic_report(SafetyReport(steps=10, body_contacts=4, barrier_failures=2), "v1")
    assert extra.endswith(
        "is likely!\n"
        "\t Simulation had 4 robot-pair contact(s) between bodies in the physics engine.\n"
        "\t Simulation had 2 barrier certificate failure(s); robots braked."
    )


def test_unknown_classic_release_is_rejected() -> None:
    with pytest.raises(ValueError, match="release must be 'classic' or 'v1', got 'v3'"):
        classic_report(SafetyReport(), "v3")


def test_v2_clean_run() -> None:
    assert v2_report(SafetyReport(steps=700)) == (
        "Your simulation took approximately 23.10 real seconds to execute.\n\n"
        "No errors or warnings in your simulation!  Your script will run on the Robotarium!\n"
    )


def test_v2_actuator_warning_gives_the_share_of_steps() -> None:
    text = v2_report(SafetyReport(steps=800, actuator_violations=20))
    assert text == (
        "Your simulation took approximately 26.40 real seconds to execute.\n\n"
        "No hard errors detected, your script will run on the Robotarium!\n\n"
        "WARNING: 20 out of 800 (~2%) timesteps had velocity command(s) exceed actuator "
        "limits.\n"
        "         A large percentage of exceeded actuator commands will cause noticeable\n"
        "         differences between this simulation and the physical Robotarium."
    )


def test_v2_hard_errors_hide_the_actuator_warning() -> None:
    text = v2_report(
        SafetyReport(steps=30, collisions=90, boundary_steps=14, actuator_violations=5)
    )
    assert text == (
        "Your simulation took approximately 0.99 real seconds to execute.\n\n"
        "Errors detected, your script will NOT run on the Robotarium!\n\n"
        "Errors:\n"
        "\t Simulation had 90 time steps where robots were too close (potential collision).\n"
        "\t Simulation had 14 time steps where robots were outside boundaries.\n"
        "\nPlease fix the noted errors in your simulation; otherwise, your experiment will be "
        "rejected."
    )
    only_outside = v2_report(SafetyReport(steps=30, boundary_steps=2))
    assert "too close" not in only_outside
    assert "\t Simulation had 2 time steps where robots were outside boundaries." in only_outside


def test_each_release_counts_the_same_events_its_own_way() -> None:
    # Robots 0, 1 outside; 2, 3, 4 three colliding pairs by the offset check, one pair (2, 4)
    # with centres within a diameter.
    poses = np.array(
        [[1.7, 1.7, 0.0, 0.12, 0.0], [0.0, 0.5, 0.0, 0.0, 0.1], [0.0, 0.0, 0.0, np.pi, 0.0]]
    )
    monitor = SafetyMonitor(5)
    for _ in range(4):
        monitor.record_poses(poses, np.zeros((0, 2), dtype=int))
    report = monitor.report
    assert (report.boundary_violations, report.boundary_steps) == (8, 4)
    assert (report.worst_robot_boundary_steps, report.collisions) == (4, 12)
    assert (report.worst_robot_collision_events, report.worst_robot_collision_steps) == (8, 4)
    assert report.diameter_collisions == 4


def test_paused_monitor_counts_steps_only() -> None:
    monitor = SafetyMonitor(2)
    monitor.paused = True
    monitor.record_command(np.array([True, False]))
    monitor.record_poses(np.array([[5.0, 5.0], [0.0, 0.0], [0.0, 0.0]]), np.array([[0, 1]]))
    monitor.record_barrier_failure("QP infeasible")
    assert monitor.report.steps == 1
    assert monitor.report.ok
