"""Bad input refused up front, with the same answer everywhere (robotarium_sim.validation):
robot ids, velocities, scalars, closed backends, starting poses, certificate inputs."""

from __future__ import annotations

import warnings
from collections.abc import Callable

import numpy as np
import pytest

from robotarium_sim import robotarium as robotarium_module
from robotarium_sim import validation
from robotarium_sim.backends import create_backend
from robotarium_sim.report_text import classic_report, v2_report
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.safety import SafetyReport, StartingPosesWarning, starting_violations
from robotarium_sim.utilities import barrier_certificates as classic_barriers
from robotarium_sim.utilities.graph import cycle_GL
from robotarium_sim.utilities.misc import generate_initial_conditions
from robotarium_sim.utilities.transformations import create_si_to_uni_mapping
from robotarium_sim.v2.robotarium import Robotarium as V2Robotarium
from robotarium_sim.v2.utilities import barrier_certificates as v2_barriers

ROW = np.array([[-0.6, -0.2, 0.2, 0.6], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])


def classic(poses: np.ndarray = ROW, **kwargs: object) -> Robotarium:
    return Robotarium(
        poses.shape[1],
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=poses,
        backend=kwargs.pop("backend", "kinematic"),
        **kwargs,
    )


def v2(poses: np.ndarray = ROW, **kwargs: object) -> V2Robotarium:
    return V2Robotarium(
        number_of_robots=poses.shape[1],
        initial_conditions=poses,
        backend=kwargs.pop("backend", "kinematic"),
        sim_in_real_time=False,
        skip_initialization=True,
        **kwargs,
    )


FACADES: list[Callable[..., Robotarium]] = [classic, v2]

# -- robot ids -------------------------------------------------------------------------------

BAD_IDS = [
    ([True, False, True], TypeError, r"ids must be integer robot indices \(for a mask give "),
    (np.array([True, False, True, False]), TypeError, "got booleans"),
    ([0.7, 1.9], TypeError, r"ids must be integer robot indices; got floats \[0.7, 1.9\]"),
    (np.array([0.0, 1.0]), TypeError, "got floats"),
    ([1 + 0j], TypeError, "got complex numbers"),
    (["0", "1"], TypeError, "got strings"),
    ("01", TypeError, "ids must be integer robot indices; got '01'"),
    ([0, True], TypeError, "got True among them"),
    ([0, None], TypeError, "got None among them"),
    (True, TypeError, "ids must be integer robot indices; got True"),
    ([1, 2, 1], ValueError, r"ids must be unique; got \[1\] more than once"),
    ([0, 4], ValueError, r"ids must lie in \[0, 3\]; got \[4\]"),
    ([-1, 0], ValueError, r"ids must lie in \[0, 3\]; got \[-1\]"),
    ([2**70], ValueError, r"ids must lie in \[0, 3\]; got \[1180591620717411303424\]"),
    ([[0], [1, 2]], ValueError, "ids must be a flat sequence of robot indices"),
]


@pytest.mark.parametrize("facade", FACADES)
@pytest.mark.parametrize(("ids", "error", "message"), BAD_IDS)
def test_bad_ids_are_refused_alike_by_both_facades(
    facade: Callable[..., Robotarium], ids: object, error: type, message: str
) -> None:
    robotarium = facade()
    before = robotarium.velocities.copy()
    k = np.asarray(ids, dtype=object).size if not isinstance(ids, str) else 1
    with pytest.raises(error, match=message):
        robotarium.set_velocities(ids, np.full((2, max(k, 1)), 0.05))
    np.testing.assert_array_equal(robotarium.velocities, before)  # nothing half-done


@pytest.mark.parametrize("facade", FACADES)
@pytest.mark.parametrize(
    "ids",
    [[2, 0], np.array([2, 0]), np.array([2, 0], dtype=np.uint8), (2, 0), [np.int32(2), 0]],
)
def test_integer_ids_command_their_robots_in_order(
    facade: Callable[..., Robotarium], ids: object
) -> None:
    robotarium = facade()
    robotarium.set_velocities(ids, np.array([[0.1, -0.05], [0.5, -1.0]]))
    np.testing.assert_array_equal(
        robotarium.velocities, [[-0.05, 0.0, 0.1, 0.0], [-1.0, 0.0, 0.5, 0.0]]
    )


def test_range_scalar_and_empty_ids() -> None:
    assert validation.robot_ids(range(4), 4).tolist() == [0, 1, 2, 3]
    assert validation.robot_ids(np.int64(3), 4).tolist() == [3]
    assert validation.robot_ids(np.array(1), 4).tolist() == [1]
    assert validation.robot_ids([], 4).dtype == np.int64
    assert validation.robot_ids(np.array([]), 4).size == 0
    assert validation.robot_ids(np.array([[0, 1], [2, 3]]), 4).tolist() == [0, 1, 2, 3]


def test_many_bad_ids_give_a_short_message() -> None:
    with pytest.raises(ValueError) as caught:
        validation.robot_ids(list(range(10, 100_010)), 4)
    assert str(caught.value) == (
        "ids must lie in [0, 3]; got [10, 11, 12, 13, 14, 15, 16, 17] and 99992 more"
    )


# -- velocities ------------------------------------------------------------------------------


@pytest.mark.parametrize("facade", FACADES)
@pytest.mark.parametrize(
    ("velocities", "error", "message"),
    [
        (np.array([[0.1 + 0.2j], [0.0]]), TypeError, "velocities must be an array of real "),
        ([[0.1j], [0.0]], TypeError, "got complex numbers"),
        (np.array([[True], [False]]), TypeError, "got booleans"),
        ([["0.1"], ["0"]], TypeError, "got strings"),
        ([[0.1], [None]], TypeError, "velocities must hold real numbers; got None among them"),
        (np.array([[np.nan], [0.0]]), ValueError, "velocities must be finite; got NaN or inf"),
        (np.array([[np.inf], [0.0]]), ValueError, "velocities must be finite"),
        ([[0.1], [0.2, 0.3]], ValueError, "velocities must be a rectangular array"),
        (np.zeros((3, 1)), ValueError, r"velocities (must have shape|of shape)"),
    ],
)
def test_bad_velocities_are_refused(
    facade: Callable[..., Robotarium], velocities: object, error: type, message: str
) -> None:
    robotarium = facade()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning: complex is refused, not cut
        with pytest.raises(error, match=message):
            robotarium.set_velocities([1], velocities)
    assert not robotarium.velocities.any()


def test_v2_broadcasts_one_column_and_the_classic_api_does_not() -> None:
    robotarium = v2()
    robotarium.set_velocities([0, 3], np.array([[0.1], [0.2]]))
    np.testing.assert_array_equal(robotarium.velocities[:, [0, 3]], [[0.1, 0.1], [0.2, 0.2]])
    with pytest.raises(ValueError, match=r"velocities of shape \(2, 2\) do not fit 3 ids"):
        robotarium.set_velocities([0, 1, 2], np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"velocities must have shape \(2, 2\) for 2 ids"):
        classic().set_velocities([0, 3], np.array([[0.1], [0.2]]))


# -- scalars: one rule, one message form -----------------------------------------------------


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda: create_si_to_uni_mapping(projection_distance=True), TypeError,
         "projection_distance must be a real number; got True"),
        (lambda: create_si_to_uni_mapping(projection_distance="0.05"), TypeError,
         "projection_distance must be a real number; got '0.05'"),
        (lambda: create_si_to_uni_mapping(projection_distance=-1), ValueError,
         "projection_distance must be finite and positive; got -1"),
        (lambda: create_si_to_uni_mapping(angular_velocity_limit=-1.0), ValueError,
         r"angular_velocity_limit must be non-negative \(inf allowed\); got -1.0"),
        (lambda: generate_initial_conditions(True), TypeError, "N must be an integer; got True"),
        (lambda: generate_initial_conditions(3.0), TypeError, "N must be an integer; got 3.0"),
        (lambda: generate_initial_conditions(3, spacing=np.nan), ValueError,
         "spacing must be finite and positive; got nan"),
        (lambda: cycle_GL(0), ValueError, "N must be positive; got 0"),
        (lambda: Robotarium(True, backend="kinematic", show_figure=False), TypeError,
         "number_of_robots must be an integer; got True"),
        (lambda: V2Robotarium(number_of_robots=2.0, backend="kinematic"), TypeError,
         "number_of_robots must be an integer; got 2.0"),
    ],
)  # fmt: skip
def test_scalar_arguments_share_one_rule(call: Callable[[], object], error: type, message: str):
    with pytest.raises(error, match=f"^{message}$"):
        call()


def test_numpy_scalars_and_zero_d_arrays_are_numbers() -> None:
    assert validation.real("gain", np.float32(0.5), positive=True) == 0.5
    assert validation.real("gain", np.array(2), positive=True) == 2.0
    assert validation.count("N", np.uint8(3)) == 3
    assert validation.real("limit", np.inf, nonnegative=True, allow_inf=True) == np.inf
    with pytest.raises(TypeError, match=r"^gain must be a real number; got (np\.)?True_?$"):
        validation.real("gain", np.bool_(True))


# -- closed backends -------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["kinematic", "pybullet"])
def test_a_closed_backend_refuses_to_run(name: str) -> None:
    backend = create_backend(name, ROW[:, :2])
    backend.step(np.zeros((2, 2)))
    backend.close()
    backend.close()  # twice is fine
    kind = type(backend).__name__
    for call in (lambda: backend.step(np.zeros((2, 2))), backend.poses, backend.touching_pairs):
        with pytest.raises(
            RuntimeError, match=rf"^\w+\(\) after close\(\): this {kind} is closed$"
        ):
            call()


@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
@pytest.mark.parametrize("facade", FACADES)
def test_a_closed_robotarium_refuses_step_and_set_velocities(
    facade: Callable[..., Robotarium], backend: str
) -> None:
    robotarium = facade(ROW[:, :2], backend=backend)
    robotarium.get_poses()
    robotarium.close()
    name = type(robotarium).__name__
    with pytest.raises(
        RuntimeError, match=rf"^step\(\) after close\(\): this {name} and its {backend} backend"
    ):
        robotarium.step()
    with pytest.raises(RuntimeError, match=r"^set_velocities\(\) after close\(\)"):
        robotarium.set_velocities([0], np.zeros((2, 1)))
    robotarium.debug()  # the report still prints


# -- starting poses --------------------------------------------------------------------------

#: Robots 0 and 1 at the same point; 2 and 3 facing each other 0.12 m apart (their check
#: points 0.07 m apart: a collision by the 0.025/0.135 rule, not by the classic one, whose
#: centres must be within 0.11 m); robot 4 outside the arena; robot 5 fine.
BAD_START = np.array(
    [
        [0.0, 0.0, 0.8, 0.92, 1.7, -1.0],
        [0.0, 0.0, 0.5, 0.5, 0.0, -0.5],
        [0.0, 1.0, 0.0, np.pi, 0.0, 0.0],
    ]
)


@pytest.mark.parametrize("facade", FACADES)
def test_bad_starts_warn_once_and_are_counted(facade: Callable[..., Robotarium]) -> None:
    with pytest.warns(StartingPosesWarning) as caught:
        robotarium = facade(BAD_START)
    assert len(caught) == 1
    name = type(robotarium).__name__
    assert str(caught[0].message) == (
        f"{name}: robots 0 and 1 start at the same point; robots 2 and 3 start overlapping "
        "(points 0.025 m ahead closer than 0.135 m); robot 4 starts outside the arena; "
        "the safety report counts 3 starting violation(s)"
    )
    assert caught[0].filename == __file__  # points at the caller's line
    report = robotarium.safety_report
    assert report.starting_violations == 3
    assert report.to_dict()["starting_violations"] == 3
    assert not report.ok


def test_the_classic_release_uses_its_own_collision_rule() -> None:
    with pytest.warns(StartingPosesWarning, match=r"robots 0 and 1 start at the same point; ro"):
        robotarium = classic(BAD_START, release="classic")
    assert robotarium.safety_report.starting_violations == 2  # 2 and 3 are 0.12 m apart
    found = starting_violations(BAD_START, "classic")
    assert found.coinciding.tolist() == [[0, 1]] and found.overlapping.size == 0
    assert found.outside.tolist() == [4]


def test_good_starts_say_nothing_and_the_report_words_are_unchanged() -> None:
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        robotarium = classic()
        v2_robotarium = v2()
    assert robotarium.safety_report.starting_violations == 0
    clean = SafetyReport(steps=10)
    assert "starting" not in classic_report(clean) + v2_report(clean)
    v2_robotarium.close()


def test_the_end_report_prints_starting_violations_only_when_there_are_some() -> None:
    line = (
        "\t Simulation had 3 starting violation(s): robots placed overlapping, at the same "
        "point or outside the arena."
    )
    text = classic_report(SafetyReport(steps=10, starting_violations=3), "classic")
    assert text.splitlines()[-1] == line
    assert v2_report(SafetyReport(steps=10, starting_violations=3)).splitlines()[-1] == line


def test_v2_checks_the_initial_conditions_it_drives_to() -> None:
    goals = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    with (
        pytest.warns(StartingPosesWarning, match="robots 0 and 1 start at the same point"),
        pytest.raises(RuntimeError, match="max_initialization_steps=2"),
    ):
        V2Robotarium(
            number_of_robots=2,
            initial_conditions=goals,
            backend="kinematic",
            sim_in_real_time=False,
            max_initialization_steps=2,
            seed=1,
        )


def test_many_bad_starts_give_a_short_message() -> None:
    found = starting_violations(np.zeros((3, 60)))
    assert found.count == 60 * 59 // 2
    assert found.message() == (
        "robots 0 and 1, 0 and 2, 0 and 3, 0 and 4, 0 and 5, and 1765 more pair(s) start at "
        "the same point; the safety report counts 1770 starting violation(s)"
    )


def test_a_start_warning_turned_error_leaves_no_backend_behind(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    made = []
    monkeypatch.setattr(robotarium_module, "create_backend", lambda *a, **k: made.append(a))
    with warnings.catch_warnings():
        warnings.simplefilter("error", StartingPosesWarning)
        with pytest.raises(StartingPosesWarning):
            classic(BAD_START, backend="pybullet")
    assert made == []  # the check runs before the physics server starts


# -- certificates ----------------------------------------------------------------------------

POSES = np.array([[0.0, 0.5, -0.5], [0.0, 0.0, 0.3], [0.0, 1.0, 2.0]])


@pytest.mark.parametrize(
    ("make", "name", "dxu", "x", "message"),
    [
        (v2_barriers.create_uni_barrier_certificate_with_boundary, "dxu",
         np.full((2, 3), 1e300), POSES, r"dxu holds values too large to compute with: "
         r"\|value\| > 1e\+06 \(column\(s\) \[0, 1, 2\]\)"),
        (v2_barriers.create_uni_barrier_certificate_with_boundary, "x",
         np.zeros((2, 3)), np.where(np.eye(3, dtype=bool), np.inf, POSES),
         r"x contains NaN/inf \(column\(s\) \[0, 1, 2\]\)"),
        (v2_barriers.create_si_barrier_certificate, "x", np.zeros((2, 3)), POSES * 1e20,
         r"x holds values too large"),
        (classic_barriers.create_unicycle_differential_drive_barrier_certificate, "dxu",
         np.full((2, 3), 1e160), POSES, r"dxu holds values too large"),
        (classic_barriers.create_single_integrator_barrier_certificate_with_boundary, "dxi",
         np.full((2, 3), -1e300), POSES[:2], r"dxi holds values too large"),
    ],
)  # fmt: skip
def test_certificates_refuse_inputs_they_cannot_compute_with_silently(
    make: Callable[[], Callable[..., np.ndarray]],
    name: str,
    dxu: np.ndarray,
    x: np.ndarray,
    message: str,
) -> None:
    certificate = make()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no overflow warnings, no braking
        with pytest.raises(ValueError, match=f"^{message}"):
            certificate(dxu, x)
        # The largest accepted inputs still give a finite answer, silently.
        out = certificate(np.full_like(dxu, 1e6 * np.sign(dxu.sum() or 1.0)), x.clip(-1, 1))
    assert np.all(np.isfinite(out))
