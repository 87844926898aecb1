"""The rps ``Robotarium`` API on our backends: arguments, contract, clipping, report."""

from __future__ import annotations

import numpy as np
import pytest

from robotarium_sim import events
from robotarium_sim.constants import MAX_ANGULAR_VELOCITY, MAX_LINEAR_VELOCITY, TIME_STEP
from robotarium_sim.robotarium import Robotarium


def kinematic(poses: np.ndarray, **kwargs: object) -> Robotarium:
    return Robotarium(
        poses.shape[1],
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=poses,
        backend="kinematic",
        **kwargs,
    )


ROW = np.array([[-0.5, 0.0, 0.5], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


@pytest.mark.parametrize("count", [0, -3])
def test_non_positive_robot_count_is_rejected(count: int) -> None:
    with pytest.raises(ValueError, match="number_of_robots must be positive"):
        Robotarium(count, show_figure=False, backend="kinematic")


def test_non_integer_robot_count_is_rejected() -> None:
    with pytest.raises(TypeError, match="number_of_robots must be an integer"):
        Robotarium(2.5, show_figure=False, backend="kinematic")  # type: ignore[arg-type]


def test_initial_conditions_of_the_wrong_shape_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"initial_conditions must have shape \(3, 4\)"):
        Robotarium(4, show_figure=False, initial_conditions=ROW, backend="kinematic")


def test_initial_conditions_with_nan_are_rejected() -> None:
    bad = ROW.copy()
    bad[1, 2] = np.nan
    with pytest.raises(ValueError, match="initial_conditions contain NaN"):
        kinematic(bad)


def test_unknown_backend_is_rejected_with_the_valid_names() -> None:
    with pytest.raises(ValueError, match=r"'bullet'.*pybullet, kinematic"):
        Robotarium(3, show_figure=False, initial_conditions=ROW, backend="bullet")


def test_count_taken_from_initial_conditions_and_integers_not_truncated() -> None:
    integer_poses = np.array([[0, 1], [0, 0], [0, 0]])  # int dtype: the reference truncates
    robotarium = Robotarium(
        initial_conditions=integer_poses, show_figure=False, backend="kinematic"
    )
    assert robotarium.number_of_robots == 2
    robotarium.get_poses()
    robotarium.set_velocities([0, 1], np.array([[0.1, 0.1], [0.0, 0.0]]))
    robotarium.step()
    assert robotarium.get_poses()[0, 0] == pytest.approx(0.1 * TIME_STEP, rel=1e-12)


def test_generated_initial_conditions_follow_the_seed() -> None:
    first = Robotarium(8, show_figure=False, backend="kinematic", seed=7).get_poses()
    again = Robotarium(8, show_figure=False, backend="kinematic", seed=7).get_poses()
    other = Robotarium(8, show_figure=False, backend="kinematic", seed=8).get_poses()
    np.testing.assert_array_equal(first, again)
    assert not np.array_equal(first, other)
    gaps = np.linalg.norm(first[:2, :, None] - first[:2, None, :], axis=0)
    assert gaps[np.triu_indices(8, 1)].min() >= 0.2 - 1e-12


def test_get_poses_and_step_alternate_as_on_the_testbed() -> None:
    robotarium = kinematic(ROW)
    robotarium.get_poses()
    with pytest.raises(RuntimeError, match=r"once per call of step\(\)\.$"):
        robotarium.get_poses()
    robotarium.step()
    with pytest.raises(RuntimeError, match=r"call get_poses before calling step\(\) again"):
        robotarium.step()


def test_get_poses_returns_a_copy() -> None:
    robotarium = kinematic(ROW)
    poses = robotarium.get_poses()
    poses[:] = 99.0
    robotarium.step()
    assert robotarium.get_poses()[0, 0] == -0.5


def test_set_velocities_for_a_subset_of_ids() -> None:
    robotarium = kinematic(ROW)
    robotarium.get_poses()
    robotarium.set_velocities([2], np.array([[0.1], [0.0]]))
    robotarium.step()
    moved = robotarium.get_poses() - ROW
    np.testing.assert_allclose(moved[0], [0.0, 0.0, 0.1 * TIME_STEP], atol=1e-15)


@pytest.mark.parametrize(
    ("velocities", "message"),
    [
        (np.zeros((2, 2)), r"shape \(2, 3\)"),
        (np.array([[np.nan, 0, 0], [0, 0, 0]]), "NaN or inf"),
    ],
)
def test_bad_velocities_are_rejected(velocities: np.ndarray, message: str) -> None:
    robotarium = kinematic(ROW)
    with pytest.raises(ValueError, match=message):
        robotarium.set_velocities([0, 1, 2], velocities)


def test_bad_ids_are_rejected() -> None:
    with pytest.raises(ValueError, match=r"ids must lie in \[0, 2\]"):
        kinematic(ROW).set_velocities([3], np.zeros((2, 1)))


def test_commands_are_cut_to_the_speed_limits_and_wheels_clipped() -> None:
    robotarium = kinematic(ROW)
    robotarium.get_poses()
    robotarium.set_velocities([0, 1, 2], np.array([[5.0, -5.0, 0.2], [0.0, 0.0, 50.0]]))
    np.testing.assert_allclose(robotarium.velocities[0, :2], [MAX_LINEAR_VELOCITY, -0.2])
    assert robotarium.velocities[1, 2] == pytest.approx(MAX_ANGULAR_VELOCITY)
    robotarium.step()
    # v = 0.2 with w = 3.64 asks the outer wheel for more than 12.5 rad/s: counted once.
    assert robotarium.safety_report.actuator_violations == 1
    # Robot 2's wheels were clipped: it moved less than the commanded 0.2 m/s.
    travelled = np.hypot(*(robotarium.get_poses()[:2, 2] - ROW[:2, 2]))
    assert travelled < 0.2 * TIME_STEP * 0.9


def test_reports_belong_to_one_instance() -> None:
    wall = np.array([[1.59], [0.0], [0.0]])
    outside = kinematic(wall)
    inside = kinematic(wall.copy() * 0)
    for robotarium in (outside, inside):
        for _ in range(3):
            robotarium.get_poses()
            robotarium.set_velocities([0], np.array([[0.2], [0.0]]))
            robotarium.step()
    # Each step checks the poses the script read before it: 1.59 + k * 0.0066 for k = 0, 1, 2.
    assert outside.safety_report.boundary_violations == 1
    assert inside.safety_report.boundary_violations == 0
    assert inside.safety_report.ok


def test_report_snapshot_does_not_change_afterwards() -> None:
    robotarium = kinematic(ROW)
    snapshot = robotarium.safety_report
    robotarium.get_poses()
    robotarium.step()
    assert snapshot.steps == 0
    assert robotarium.safety_report.steps == 1


def test_barrier_failures_reach_the_newest_instance() -> None:
    older, newer = kinematic(ROW), kinematic(ROW)
    events.report_barrier_failure("QP infeasible")
    assert newer.safety_report.barrier_failures == 1
    assert newer.safety_report.barrier_failure_messages == ["QP infeasible"]
    assert older.safety_report.barrier_failures == 0


def test_two_simulators_in_one_process_count_their_own_barrier_failures() -> None:
    first, second = kinematic(ROW), kinematic(ROW)
    for _ in range(3):  # a certificate runs between get_poses() and step()
        first.get_poses()
        events.report_barrier_failure("first's QP")
        first.step()
        second.get_poses()
        second.step()
    second.get_poses()
    events.report_barrier_failure("second's QP")
    second.step()
    assert first.safety_report.barrier_failure_messages == ["first's QP"] * 3
    assert second.safety_report.barrier_failure_messages == ["second's QP"]


def test_call_at_scripts_end_prints_the_report(capsys: pytest.CaptureFixture[str]) -> None:
    robotarium = kinematic(ROW)
    for _ in range(31):
        robotarium.get_poses()
        robotarium.step()
    robotarium.call_at_scripts_end()
    robotarium.debug()
    out = capsys.readouterr().out
    assert out.count("##### DEBUG OUTPUT #####") == 2
    assert "approximately 2 real seconds when deployed" in out  # ceil(31 * 0.033)
    assert "No errors in your simulation!" in out


def test_show_figure_draws_off_screen(tmp_path) -> None:
    robotarium = Robotarium(
        3, show_figure=True, sim_in_real_time=False, initial_conditions=ROW, backend="kinematic"
    )
    robotarium.get_poses()
    robotarium.step()
    target = tmp_path / "arena.png"
    robotarium.figure.savefig(target)
    assert target.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    robotarium.close()


def test_real_time_pacing_takes_wall_time() -> None:
    import time

    robotarium = kinematic(ROW)
    robotarium.sim_in_real_time = True
    start = time.perf_counter()
    for _ in range(6):
        robotarium.get_poses()
        robotarium.step()
    assert time.perf_counter() - start >= 5 * TIME_STEP


def test_a_braking_certificate_is_counted_in_the_testbed_report() -> None:
    import warnings

    from robotarium_sim.utilities.barrier_certificates import (
        create_single_integrator_barrier_certificate_with_boundary,
    )

    robotarium = kinematic(np.array([[1.75], [0.0], [0.0]]))  # far past the wall margin
    # With every component bounded by 0.2 m/s (opt-in; classic rps has no such bound) the
    # robot cannot come back as fast as the wall asks: the QP is infeasible.
    certificate = create_single_integrator_barrier_certificate_with_boundary(
        bound_components=True, solver="osqp"
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for _ in range(3):
            x = robotarium.get_poses()
            dxi = certificate(np.array([[0.1], [0.0]]), x[:2])
            robotarium.set_velocities([0], dxi)
            robotarium.step()
    np.testing.assert_array_equal(dxi, 0.0)
    assert robotarium.safety_report.barrier_failures == 3
    assert certificate.failures == 3


def test_two_hundred_robots_on_pybullet_by_default_placement() -> None:
    robotarium = Robotarium(200, show_figure=False, sim_in_real_time=False, seed=3)
    start = robotarium.get_poses()
    gaps = np.linalg.norm(start[:2, :, None] - start[:2, None, :], axis=0)
    assert gaps[np.triu_indices(200, 1)].min() >= 0.16 - 1e-9  # widest spacing that holds 200
    assert np.all(np.abs(start[0]) <= 1.5) and np.all(np.abs(start[1]) <= 0.9)
    for _ in range(10):
        robotarium.set_velocities(np.arange(200), np.tile([[0.05], [0.5]], (1, 200)))
        robotarium.step()
        poses = robotarium.get_poses()
    robotarium.close()
    assert np.all(np.isfinite(poses))
    assert robotarium.safety_report.body_contacts == 0


def test_too_many_robots_for_the_arena_is_a_clear_error() -> None:
    with pytest.raises(ValueError, match="number_of_robots=600 do not fit"):
        Robotarium(600, show_figure=False, backend="kinematic")


@pytest.mark.parametrize("release", ["classic", "v1"])
def test_classic_counts_a_wheel_over_the_limit_and_v1_clips_it(release: str) -> None:
    # v = 0.2 m/s and w = 3 rad/s ask the outer wheel for (0.2 + 3 * 0.0525) / 0.016 = 22 rad/s.
    r = Robotarium(
        1,
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=np.zeros((3, 1)),
        backend="euler",
        release=release,
    )
    r.get_poses()
    r.set_velocities([0], np.array([[0.2], [3.0]]))
    r.step()
    heading = r.get_poses()[2, 0]
    assert r.safety_report.actuator_violations == 1
    if release == "classic":  # the classic simulator integrates the command as thresholded
        assert heading == pytest.approx(3.0 * 0.033, abs=1e-12)
    else:  # both wheels scaled into 12.5 rad/s
        assert heading < 0.06
