"""Coverage and response runs through the body-safe certificate (``barrier.kind: body_safe``)."""

from __future__ import annotations

import numpy as np
import pytest

from coverage_policies.policies import paper_setting
from coverage_policies.response import run_response
from coverage_policies.runs import initial_poses, run_testbed
from robotarium_experiments.scenario import BarrierSpec, ScenarioError, validate_data
from robotarium_sim.constants import ROBOT_DIAMETER

SETTING = paper_setting(resolution=(40, 64))


def test_coverage_run_through_the_body_safe_certificate() -> None:
    poses = initial_poses(10, 0)
    run = run_testbed(
        "temporal", SETTING, poses, backend="kinematic", max_steps=300, barrier_kind="body_safe"
    )
    report = run.safety
    assert report is not None and report.steps == 300
    assert report.collisions == 0 and report.body_contacts == 0
    # No scaling after the certificate, and still no wheel over its limit.
    assert report.actuator_violations == 0 and report.boundary_violations == 0
    assert run.barrier_failures == 0
    assert run.distances[-1].mean() < 0.3 * run.distances[0].mean()
    centres = run.positions  # policy point "centre": the robot centres
    gaps = np.hypot(*(centres[:, :, None, :] - centres[:, None, :, :]).transpose(3, 0, 1, 2))
    gaps[:, np.arange(10), np.arange(10)] = np.inf
    assert gaps.min() > ROBOT_DIAMETER


def test_coverage_run_rejects_an_unknown_barrier_kind() -> None:
    with pytest.raises(ValueError, match="barrier_kind"):
        run_testbed("temporal", SETTING, rng=0, backend="kinematic", barrier_kind="cbf")


def test_response_run_through_the_body_safe_certificate() -> None:
    stations = np.array([[-0.8, 0.8], [0.0, 0.0], [0.0, np.pi]])
    events = np.array([[0.6, 0.0], [-0.6, 0.0]])  # each robot's event lies past the other
    r = run_response(
        stations,
        [0.2, 0.2],
        events,
        [0.0, 0.0],
        kind="voronoi",
        rule="fastest",
        backend="kinematic",
        dwell=0.2,
        barrier_kind="body_safe",
        barrier_gain=5.0,
    )
    assert r.completed and r.captured.all()
    assert r.safety.collisions == 0 and r.safety.actuator_violations == 0
    assert r.barrier_failures == 0


def test_barrier_section_of_a_scenario() -> None:
    spec = BarrierSpec(kind="body_safe")
    assert spec.resolved_gain == 5.0
    assert spec.body_safe_options() == {
        "recovery_speed": 0.05,
        "safety_margin": 0.005,
        "liveness": True,
    }
    assert BarrierSpec().resolved_gain == 100.0 and BarrierSpec().body_safe_options() is None
    with pytest.raises(ScenarioError, match=r"barrier\.gain: kind 'body_safe' needs gain"):
        validate_data({"barrier": {"kind": "body_safe", "gain": 100}})
