"""V2.0.0's Robotarium on the testbed: constructor, initialization phase, commands, report."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robotarium_sim.utilities.random_draws import random_source
from robotarium_sim.v2.robotarium import DeadlockBreaker, Robotarium
from robotarium_sim.v2.robotarium_abc import ARobotarium

GOALS = np.array([[0.3, -0.3], [0.2, -0.2], [0.0, np.pi / 2]])


def placed(poses: np.ndarray = GOALS, **kwargs: object) -> Robotarium:
    """Robots placed at ``poses`` directly (no initialization phase), kinematic, unpaced."""
    options = {"backend": "kinematic", "sim_in_real_time": False, "skip_initialization": True}
    options.update(kwargs)
    return Robotarium(number_of_robots=poses.shape[1], initial_conditions=poses, **options)


class Recording(Robotarium):
    """Records where the initialization phase starts, and reports every command of the phase
    as over the actuator limit (without changing the motion): the report must count none."""

    def initialize(self, initial_conditions: np.ndarray) -> None:
        self.start = self.poses.copy()
        self.flagged = 0
        super().initialize(initial_conditions)

    def _threshold(self) -> tuple[np.ndarray, np.ndarray]:
        speeds, exceeded = super()._threshold()
        if self.initializing:
            self.flagged += 1
            exceeded = np.ones_like(exceeded)
        return speeds, exceeded


def test_constructor_is_keyword_only_and_draws_nothing_by_default() -> None:
    with pytest.raises(TypeError):
        Robotarium(2)  # type: ignore[misc]
    robotarium = placed()
    assert isinstance(robotarium, ARobotarium)
    assert robotarium.show_figure is False
    assert not hasattr(robotarium, "_fig") and not hasattr(robotarium, "_axes_handle")


def test_skip_initialization_places_the_robots_exactly(capsys: pytest.CaptureFixture[str]) -> None:
    robotarium = placed()
    np.testing.assert_array_equal(robotarium.get_poses(), GOALS)
    assert robotarium.initialization_steps == 0
    assert robotarium.safety_report.steps == 0
    assert capsys.readouterr().out == ""


def test_initialization_drives_from_the_chargers_to_the_poses(
    capsys: pytest.CaptureFixture[str],
) -> None:
    robotarium = Recording(
        number_of_robots=2,
        initial_conditions=GOALS,
        backend="kinematic",
        sim_in_real_time=False,
        seed=1,
    )
    out = capsys.readouterr().out
    assert out == (
        "Initializing 2 robots to initial conditions...\n"
        "At initial conditions... Starting Experiment\n"
    )
    # The charger slots: two rows 0.945 m off the centre line, facing the arena, 11 per row.
    start = robotarium.start
    np.testing.assert_allclose(np.abs(start[1]), 0.945)
    np.testing.assert_allclose(start[2], -np.sign(start[1]) * np.pi / 2)
    slots = np.linspace(-1.545, 1.545, 11)
    assert np.abs(start[0][:, None] - slots).min(axis=1).max() < 1e-12
    # Arrived, by V2's at_pose tolerances (0.05 m, 0.2 rad).
    x, goals = robotarium.get_poses(), GOALS
    assert np.linalg.norm(x[:2] - goals[:2], axis=0).max() <= 0.05
    heading = np.angle(np.exp(1j * (x[2] - goals[2])))
    assert np.abs(heading).max() <= 0.2
    # Its steps count towards the duration, not towards the checks.
    report = robotarium.safety_report
    assert report.steps == robotarium.initialization_steps == robotarium.flagged > 100
    assert report.actuator_violations == 0 and report.ok
    assert robotarium.initializing is False
    robotarium.set_velocities([0], np.array([[0.2], [1.0]]))
    robotarium.step()
    assert robotarium.safety_report.actuator_violations == 1


def test_a_seed_reproduces_the_initialization() -> None:
    runs = [
        Robotarium(number_of_robots=2, backend="kinematic", sim_in_real_time=False, seed=4)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].initial_conditions, runs[1].initial_conditions)
    assert runs[0].initialization_steps == runs[1].initialization_steps
    # Generated goals: V2's generate_random_poses(spacing=0.5, width=2.75, height=1.75).
    goals = runs[0].initial_conditions
    assert np.linalg.norm(goals[:2, 0] - goals[:2, 1]) >= 0.5
    assert np.all(np.abs(goals[0]) <= 1.375) and np.all(np.abs(goals[1]) <= 0.875)


def test_max_initialization_steps_stops_a_phase_that_does_not_end() -> None:
    with pytest.raises(RuntimeError, match=r"max_initialization_steps=5 steps"):
        Robotarium(
            number_of_robots=2,
            initial_conditions=GOALS,
            backend="kinematic",
            sim_in_real_time=False,
            max_initialization_steps=5,
        )


def test_commands_reach_the_actuator_check_uncut() -> None:
    robotarium = placed()
    robotarium.get_poses()
    robotarium.set_velocities([0, 1], np.array([[0.5, 0.0], [0.0, 3.7]]))
    np.testing.assert_array_equal(robotarium.velocities, [[0.5, 0.0], [0.0, 3.7]])
    robotarium.step()
    assert robotarium.safety_report.actuator_violations == 1
    x = robotarium.get_poses()
    # Both wheels clipped to 12.5 rad/s: 0.2 m/s straight on.
    assert x[0, 0] - GOALS[0, 0] == pytest.approx(0.2 * 0.033, abs=1e-12)
    # The turn by V2's wheel base of 0.11 m: each wheel at 12.5 rad/s, w = 2 * 0.2 / 0.11.
    assert x[2, 1] - GOALS[2, 1] == pytest.approx(2 * 0.2 / 0.11 * 0.033, abs=1e-12)
    # V2 keeps the clipped command: the next step is within the limit.
    np.testing.assert_allclose(robotarium.velocities, [[0.2, 0.0], [0.0, 0.4 / 0.11]])
    robotarium.step()
    assert robotarium.safety_report.actuator_violations == 1


def test_velocities_that_do_not_fit_are_rejected() -> None:
    robotarium = placed()
    with pytest.raises(ValueError, match=r"velocities must have shape \(2, K\) with K <= 2"):
        robotarium.set_velocities([0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="do not fit 1 ids"):
        robotarium.set_velocities([0], np.zeros((2, 2)))
    robotarium.set_velocities([0, 1], np.array([[0.1], [0.0]]))  # one column for both
    np.testing.assert_array_equal(robotarium.velocities[0], [0.1, 0.1])


def test_get_poses_and_step_alternate_with_v2s_words() -> None:
    robotarium = placed()
    with pytest.raises(
        RuntimeError, match=r"^Make sure you call get_poses before calling step\(\)!$"
    ):
        robotarium.step()
    robotarium.get_poses()
    with pytest.raises(
        RuntimeError, match=r"^Can only call get_poses\(\) once per call of step\(\)!$"
    ):
        robotarium.get_poses()


def test_debug_prints_v2s_report(capsys: pytest.CaptureFixture[str]) -> None:
    robotarium = placed()
    for k in range(10):
        robotarium.get_poses()
        if k == 0:
            robotarium.set_velocities([0, 1], np.array([[0.2, 0.0], [1.0, 0.0]]))
        robotarium.step()
    robotarium.debug()
    robotarium.call_at_scripts_end()
    out = capsys.readouterr().out
    expected = (
        "Your simulation took approximately 0.33 real seconds to execute.\n\n"
        "No hard errors detected, your script will run on the Robotarium!\n\n"
        "WARNING: 1 out of 10 (~10%) timesteps had velocity command(s) exceed actuator limits.\n"
    )
    # v = 0.2 with w = 1 asks 13.2 rad/s of the outer wheel, clipped and kept: counted once.
    assert out.startswith(expected)
    assert out.count(expected) == 2


def test_unknown_keywords_are_ignored_with_a_warning() -> None:
    with pytest.warns(UserWarning, match=r"ignores the keyword argument\(s\) show_robots"):
        placed(show_robots=True)


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"number_of_robots": 2.0}, TypeError, "number_of_robots must be an integer"),
        ({"number_of_robots": -1}, ValueError, "number_of_robots must be positive"),
        ({"number_of_robots": 3, "initial_conditions": GOALS}, ValueError, r"shape \(3, 3\)"),
        ({"number_of_robots": 2, "show_figure": 1}, TypeError, "show_figure must be a bool"),
    ],
)
def test_bad_arguments_name_themselves(kwargs: dict, error: type, match: str) -> None:
    kwargs.setdefault("skip_initialization", True)
    with pytest.raises(error, match=match):
        Robotarium(backend="kinematic", **kwargs)


def test_figure_is_v2s_and_draws_the_leds() -> None:
    robotarium = placed(show_figure=True)
    try:
        assert tuple(robotarium._fig.get_size_inches()) == pytest.approx((8.25, 5.25))
        assert robotarium._axes_handle.get_xlim() == pytest.approx((-1.65, 1.65))
        assert robotarium.robot_colormap().name == "tab20"
        robotarium._leds[:, 1] = [255, 0, 0]
        robotarium.get_poses()
        robotarium.step()
        lights = robotarium._v2_view._robots[2]  # type: ignore[union-attr]
        np.testing.assert_allclose(lights.get_facecolor()[:, :3], [[0, 0, 0], [1, 0, 0]])
    finally:
        robotarium.close()


def test_class_constants_are_v2s() -> None:
    assert (Robotarium.BASE_LENGTH, Robotarium.WHEEL_RADIUS) == (0.11, 0.016)
    assert Robotarium.MAX_WHEEL_VELOCITY == pytest.approx(12.5)
    assert Robotarium.MAX_ANGULAR_VELOCITY == pytest.approx(2 * 0.016 / 0.11 * 12.5)
    assert Robotarium.BOUNDARIES.tolist() == [-1.6, 1.6, -1.0, 1.0]
    assert Robotarium.DISTANCE_SENSORS_ORIENTATION[2, 2] == pytest.approx(math.pi / 4)


def test_a_stuck_robot_detours_to_a_waypoint_near_it() -> None:
    start = np.array([[1.55, 0.0], [0.0, 0.0], [0.0, 0.0]])
    goals = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    breaker = DeadlockBreaker(start, Robotarium.BOUNDARIES, random_source(7))
    calls = []

    def controller(x: np.ndarray, goal: np.ndarray) -> np.ndarray:
        calls.append(goal[:, 0].copy())
        # Robot 0 keeps asking to move; robot 1 is turning on the spot (|dxu| <= 0.1).
        return np.array([[0.15], [0.0]]) if x[0, 0] > 1 else np.array([[0.0], [0.1]])

    dxu = np.zeros((2, 2))
    for step in range(152):
        for i in (0, 1):
            breaker.update(i, step, start, goals, dxu, controller)
    # Robot 0 stuck for more than 150 steps: a detour, to a waypoint within 0.25 m (inside
    # the arena in x: 1.55 + 0.25 is cut at the wall); robot 1's small command is progress.
    assert breaker.detouring.tolist() == [True, False]
    waypoint = breaker.waypoints[:, 0]
    assert 1.3 <= waypoint[0] <= 1.6 and abs(waypoint[1]) <= 0.25 and abs(waypoint[2]) <= np.pi
    # While detouring the robot is steered to the waypoint; once 0.1 m on, the detour ends.
    calls.clear()
    moved = start.copy()
    moved[0, 0] -= 0.11
    breaker.update(0, 152, moved, goals, dxu, controller)
    np.testing.assert_array_equal(calls[0], waypoint)
    np.testing.assert_array_equal(dxu[:, 0], [0.15, 0.0])
    assert breaker.detouring.tolist() == [False, False]


def test_without_a_seed_the_sensors_draw_the_references_global_stream() -> None:
    """V2 draws its sensor noise from np.random at every step, in this order: encoders
    randn(2, N), accelerometer, gyro and magnetometer randn(3, N) each, orientation randn(N)
    (and, with distance sensors, the readings first). A robot at rest, seeded: the readings
    are those numbers, so a script's own np.random draws see the reference's stream."""
    from robotarium_sim.sensors import parameters as p

    r = Robotarium(
        number_of_robots=2,
        initial_conditions=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, math.pi / 2]]),
        skip_initialization=True,
        backend="euler",
        sim_in_real_time=False,
    )
    np.random.seed(7)  # noqa: NPY002 - the reference's global state is the point
    r.get_poses()
    r.set_velocities(np.arange(2), np.zeros((2, 2)))
    r.step()
    after = np.random.random_sample()  # noqa: NPY002
    np.random.seed(7)  # noqa: NPY002
    z_encoders = np.random.randn(2, 2)  # noqa: NPY002
    z_accel, z_gyro, z_magnet = (np.random.randn(3, 2) for _ in range(3))  # noqa: NPY002
    z_orientation = np.random.randn(2)  # noqa: NPY002
    assert after == np.random.random_sample()  # noqa: NPY002 - no other draw was made
    np.testing.assert_array_equal(r.get_encoders(), np.round(p.ENCODER_NOISE_STD * z_encoders))
    gravity = np.array([[0.0], [0.0], [-9.81]])
    stds = p.ACCELEROMETER_NOISE_STDS[:, None]
    np.testing.assert_allclose(r.get_accelerations(), gravity + stds * z_accel, atol=1e-12)
    np.testing.assert_allclose(r.get_gyros(), p.GYRO_NOISE_STDS[:, None] * z_gyro, atol=1e-12)
    field = np.array([[p.MAGNETOMETER_XY_AVG, 0.0], [0.0, -p.MAGNETOMETER_XY_AVG]])
    field = np.vstack((field, [p.MAGNETOMETER_Z_AVG] * 2))
    expected = field + p.MAGNETOMETER_NOISE_STDS[:, None] * z_magnet
    np.testing.assert_allclose(r.get_magnetic_fields(), expected, atol=1e-9)
    degrees = np.mod(np.array([0.0, 90.0]) + p.ORIENTATION_NOISE_STD * z_orientation, 360.0)
    np.testing.assert_allclose(r.get_orientations(), degrees, atol=1e-9)
    # With a seed, the sensors keep a Generator of their own and leave np.random alone.
    seeded = Robotarium(number_of_robots=1, skip_initialization=True, seed=3, backend="euler")
    np.random.seed(7)  # noqa: NPY002
    seeded.get_poses()
    seeded.set_velocities(np.arange(1), np.zeros((2, 1)))
    seeded.step()
    untouched = np.random.random_sample()  # noqa: NPY002
    np.random.seed(7)  # noqa: NPY002
    assert np.random.random_sample() == untouched  # noqa: NPY002
