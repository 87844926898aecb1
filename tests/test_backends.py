"""Physics backends: the exact kinematic twin, and PyBullet measured against it."""

from __future__ import annotations

import math
import re
import subprocess
import sys
import textwrap
from collections.abc import Callable

import numpy as np
import pytest

from robotarium_sim.backends import BACKENDS, Backend, KinematicBackend, create_backend
from robotarium_sim.backends.kinematic import discs_overlapping, wrap_angle
from robotarium_sim.backends.pybullet_backend import PyBulletBackend
from robotarium_sim.constants import TIME_STEP
from robotarium_sim.drive import clip_wheel_speeds, unicycle_to_wheels

Command = Callable[[float], np.ndarray]  # time (s) -> unicycle velocities (2, N)


def drive(backend: Backend, command: Command, steps: int) -> np.ndarray:
    """Run ``steps`` control steps; return the poses before and after each, ``(steps+1, 3, N)``."""
    history = [backend.poses()]
    for k in range(steps):
        wheels, _ = clip_wheel_speeds(unicycle_to_wheels(command(k * TIME_STEP)))
        backend.step(wheels)
        history.append(backend.poses())
    return np.array(history)


def constant(v: float, w: float) -> Command:
    return lambda t: np.array([[v], [w]])


def two_robots(distance: float) -> np.ndarray:
    return np.array([[0.0, distance], [0.0, 0.0], [0.0, 1.0]])


# -- registry ---------------------------------------------------------------------------------


def test_backend_names() -> None:
    assert BACKENDS == ("pybullet", "kinematic", "euler")


@pytest.mark.parametrize(
    ("name", "cls"), [("kinematic", KinematicBackend), ("pybullet", PyBulletBackend)]
)
def test_create_backend_builds_each_name(name: str, cls: type) -> None:
    backend = create_backend(name, two_robots(0.5), time_step=0.05)
    try:
        assert isinstance(backend, cls)
        assert isinstance(backend, Backend)
        assert backend.number_of_robots == 2
        assert backend.time_step == 0.05
    finally:
        backend.close()


def test_create_backend_rejects_unknown_name() -> None:
    with pytest.raises(ValueError, match=r"'bullet'.*pybullet, kinematic, euler"):
        create_backend("bullet", two_robots(0.5))


# -- input checks (both backends) -------------------------------------------------------------


@pytest.fixture(params=["kinematic", "pybullet"])
def backend_name(request: pytest.FixtureRequest) -> str:
    return request.param


@pytest.mark.parametrize(
    "poses",
    [
        np.zeros((2, 3)),
        np.zeros(3),
        np.zeros((3, 0)),
        np.zeros((3, 2, 1)),
        np.array([[0.0, 1.0], [0.0, np.nan], [0.0, 0.0]]),
        np.array([[0.0, np.inf], [0.0, 0.0], [0.0, 0.0]]),
        [["a"], ["b"], ["c"]],
    ],
    ids=["2xN", "1d", "empty", "3d", "nan", "inf", "text"],
)
def test_bad_initial_poses_raise(backend_name: str, poses: object) -> None:
    with pytest.raises(ValueError, match="initial_poses"):
        create_backend(backend_name, poses)


def test_nan_message_names_the_robot() -> None:
    with pytest.raises(ValueError, match=r"robots \[1\]"):
        KinematicBackend(np.array([[0.0, 1.0], [0.0, np.nan], [0.0, 0.0]]))


@pytest.mark.parametrize(
    "speeds",
    [np.zeros((2, 3)), np.zeros(2), np.zeros((3, 2)), np.full((2, 2), np.nan)],
    ids=["wrong-N", "1d", "3xN", "nan"],
)
def test_bad_wheel_speeds_raise(backend_name: str, speeds: np.ndarray) -> None:
    backend = create_backend(backend_name, two_robots(0.5))
    try:
        with pytest.raises(ValueError, match="wheel_speeds"):
            backend.step(speeds)
    finally:
        backend.close()


def test_integer_initial_poses_are_not_truncated(backend_name: str) -> None:
    backend = create_backend(backend_name, np.array([[0, 1], [0, 0], [0, 0]]))
    try:
        assert backend.poses().dtype == np.float64
        after = drive(backend, lambda t: np.array([[0.1, 0.1], [0.0, 0.0]]), 10)[-1]
        # 10 steps at 0.1 m/s: 0.033 m, which integer state would lose entirely.
        np.testing.assert_allclose(after[0], [0.033, 1.033], atol=1.5e-3)
    finally:
        backend.close()


def test_poses_are_copies(backend_name: str) -> None:
    backend = create_backend(backend_name, two_robots(0.5))
    try:
        poses = backend.poses()
        poses[:] = 7.0
        assert backend.poses()[0, 1] == pytest.approx(0.5, abs=1e-9)
    finally:
        backend.close()


# -- kinematic backend: exact arcs ------------------------------------------------------------


def test_kinematic_straight_line_is_exact() -> None:
    history = drive(KinematicBackend(np.array([[0.2], [-0.1], [0.5]])), constant(0.1, 0.0), 91)
    distance = 0.1 * 91 * TIME_STEP
    np.testing.assert_allclose(
        history[-1, :, 0],
        [0.2 + distance * math.cos(0.5), -0.1 + distance * math.sin(0.5), 0.5],
        atol=1e-12,
    )


def test_kinematic_arc_matches_closed_form() -> None:
    v, w, steps = 0.12, 1.3, 57
    history = drive(KinematicBackend(np.zeros((3, 1))), constant(v, w), steps)
    t = steps * TIME_STEP
    radius = v / w
    expected = [radius * math.sin(w * t), radius * (1.0 - math.cos(w * t)), wrap_angle(w * t)]
    np.testing.assert_allclose(history[-1, :, 0], expected, atol=1e-12)
    # Every intermediate pose lies on the circle of radius v / w about (0, v / w).
    distances = np.hypot(history[:, 0, 0], history[:, 1, 0] - radius)
    np.testing.assert_allclose(distances, radius, atol=1e-12)


def test_euler_backend_steps_as_rps_does() -> None:
    # rps: x += v T cos(theta), y += v T sin(theta), then theta += w T, wrapped by arctan2.
    v, w, steps = 0.12, 1.3, 57
    backend = create_backend("euler", np.array([[0.1], [0.2], [3.1]]))
    assert isinstance(backend, KinematicBackend) and backend.integration == "euler"
    history = drive(backend, constant(v, w), steps)
    x, y, theta = 0.1, 0.2, 3.1
    for _ in range(steps):
        x, y = x + v * TIME_STEP * math.cos(theta), y + v * TIME_STEP * math.sin(theta)
        theta = math.atan2(math.sin(theta + w * TIME_STEP), math.cos(theta + w * TIME_STEP))
    np.testing.assert_allclose(history[-1, :, 0], [x, y, theta], atol=1e-12)
    # One step off the exact arc by about v T^2 w / 2 sideways.
    arc = drive(KinematicBackend(np.zeros((3, 1))), constant(v, w), 1)[-1, :2, 0]
    euler = drive(create_backend("euler", np.zeros((3, 1))), constant(v, w), 1)[-1, :2, 0]
    assert np.linalg.norm(arc - euler) == pytest.approx(v * TIME_STEP**2 * w / 2, rel=1e-3)
    with pytest.raises(
        ValueError, match=r"integration must be one of \('arc', 'euler'\); got 'rk4'"
    ):
        KinematicBackend(np.zeros((3, 1)), integration="rk4")


def test_kinematic_tiny_turn_rate_is_the_straight_line_limit() -> None:
    straight = drive(KinematicBackend(np.zeros((3, 1))), constant(0.2, 0.0), 30)[-1]
    almost = drive(KinematicBackend(np.zeros((3, 1))), constant(0.2, 1e-10), 30)[-1]
    # No 0/0 blow-up near w = 0: the arc is the line up to terms of order w.
    np.testing.assert_allclose(almost, straight, atol=1e-9)
    assert np.all(np.isfinite(almost))


def test_kinematic_turn_in_place_and_wrap() -> None:
    history = drive(KinematicBackend(np.array([[0.3], [0.4], [3.0]])), constant(0.0, 2.0), 50)
    np.testing.assert_allclose(history[:, :2, 0], [[0.3, 0.4]] * 51, atol=1e-12)
    thetas = history[:, 2, 0]
    assert np.all((thetas > -math.pi) & (thetas <= math.pi))
    assert np.unwrap(thetas)[-1] == pytest.approx(3.0 + 2.0 * 50 * TIME_STEP, abs=1e-12)


def test_wrap_angle_range() -> None:
    wrapped = wrap_angle(np.array([math.pi, -math.pi, 3 * math.pi, 0.0, -4.0]))
    np.testing.assert_allclose(wrapped, [math.pi, math.pi, math.pi, 0.0, 2 * math.pi - 4.0])


def test_kinematic_touching_pairs() -> None:
    poses = np.array([[0.0, 0.10, 0.2, 1.0], [0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 0.0, 0.0]])
    pairs = KinematicBackend(poses).touching_pairs()
    np.testing.assert_array_equal(pairs, [[0, 1], [1, 2]])
    assert KinematicBackend(two_robots(0.3)).touching_pairs().shape == (0, 2)


def test_discs_overlapping_threshold() -> None:
    positions = np.array([[0.0, 0.1099, 1.0, 1.1101], [0.0, 0.0, 0.0, 0.0]])
    np.testing.assert_array_equal(discs_overlapping(positions, 0.11), [[0, 1]])


# -- PyBullet against the kinematic reference -------------------------------------------------


@pytest.fixture
def bullet_factory() -> Callable[..., PyBulletBackend]:
    made: list[PyBulletBackend] = []

    def make(poses: np.ndarray, **options: object) -> PyBulletBackend:
        backend = PyBulletBackend(poses, **options)
        made.append(backend)
        return backend

    yield make
    for backend in made:
        backend.close()


def test_pybullet_reads_back_initial_poses(bullet_factory: Callable[..., PyBulletBackend]) -> None:
    initial = np.array([[0.0, 0.5, -1.2], [0.0, -0.3, 0.7], [0.0, math.pi, -2.0]])
    backend = bullet_factory(initial)
    np.testing.assert_allclose(backend.poses(), initial, atol=1e-9)
    # Standing still, the robots settle without drifting.
    history = drive(backend, lambda t: np.zeros((2, 3)), 30)
    assert np.max(np.hypot(*(history[-1, :2] - initial[:2]))) < 1e-3


@pytest.mark.parametrize("heading", [0.3, 2.0])
def test_pybullet_straight_line(
    bullet_factory: Callable[..., PyBulletBackend], heading: float
) -> None:
    steps = round(3.0 / TIME_STEP)  # 91 steps
    elapsed = steps * TIME_STEP
    history = drive(bullet_factory(np.array([[0.1], [0.2], [heading]])), constant(0.1, 0.0), steps)
    travelled = np.hypot(*(history[-1, :2, 0] - history[0, :2, 0]))
    assert travelled == pytest.approx(0.1 * elapsed, rel=0.02)
    direction = math.atan2(*(history[-1, 1::-1, 0] - history[0, 1::-1, 0]))
    assert abs(direction - heading) < 0.01
    assert abs(wrap_angle(history[-1, 2, 0] - heading)) < 0.01


@pytest.mark.parametrize("rate", [2.0, -2.0])
def test_pybullet_turn_rate(bullet_factory: Callable[..., PyBulletBackend], rate: float) -> None:
    history = drive(bullet_factory(np.array([[0.0], [0.0], [0.7]])), constant(0.0, rate), 60)
    thetas = np.unwrap(history[:, 2, 0])
    start, stop = 10, 10 + round(1.5 / TIME_STEP)  # after a short start-up
    measured = (thetas[stop] - thetas[start]) / ((stop - start) * TIME_STEP)
    assert measured == pytest.approx(rate, rel=0.03)
    assert np.hypot(*history[-1, :2, 0]) < 0.01  # turns on the spot


def mixed_command(t: float) -> np.ndarray:
    return np.array(
        [
            [0.1, 0.15, 0.05],
            [1.5 * math.sin(t), 2.0 * math.cos(0.7 * t), -1.0 + 0.5 * math.sin(2.0 * t)],
        ]
    )


MIXED_START = np.array([[-0.5, 0.5, 0.0], [0.0, 0.3, -0.5], [0.0, 1.0, 2.0]])


def test_pybullet_tracks_kinematic_on_mixed_commands(
    bullet_factory: Callable[..., PyBulletBackend],
) -> None:
    steps = round(10.0 / TIME_STEP)
    bullet = drive(bullet_factory(MIXED_START), mixed_command, steps)
    exact = drive(KinematicBackend(MIXED_START), mixed_command, steps)
    errors = np.hypot(*(bullet[:, :2] - exact[:, :2]).transpose(1, 0, 2))
    assert errors.max() < 0.03
    # The robots really went somewhere: half a metre of path or more each (robot 1's wheels
    # are clipped in the sharp turns, so it covers less than 1.5 m).
    path = np.hypot(*np.diff(exact[:, :2], axis=0).transpose(1, 0, 2)).sum(axis=0)
    np.testing.assert_allclose(path[[0, 2]], [1.0, 0.5], rtol=0.01)
    assert 1.2 < path[1] < 1.5


DETERMINISM_SCRIPT = textwrap.dedent(
    """
    import numpy as np
    from robotarium_sim.backends.pybullet_backend import PyBulletBackend

    rng = np.random.default_rng(7)
    start = np.array([[0.0, 0.3, -0.4, 0.12], [0.0, 0.1, 0.5, 0.0], [0.0, 1.0, 2.0, 3.0]])
    backend = PyBulletBackend(start)
    for _ in range(40):
        backend.step(rng.uniform(-12.5, 12.5, (2, 4)))
    print(backend.poses().tobytes().hex())
    """
)


def run_determinism_script_here() -> str:
    printed: list[str] = []
    exec(DETERMINISM_SCRIPT, {"print": printed.append})
    return printed[-1]


def test_pybullet_is_deterministic_within_a_process(
    bullet_factory: Callable[..., PyBulletBackend],
) -> None:
    rng = np.random.default_rng(11)
    # Random wheel speeds, each held for 10 steps.
    commands = np.repeat(rng.uniform(-12.5, 12.5, (6, 2, 5)), 10, axis=0)
    start = np.array([[0, 0.13, 0.3, -0.4, 0.8], [0, 0.0, 0.1, 0.5, -0.2], [0, 1, 2, 3, -1]])
    first, second = bullet_factory(start), bullet_factory(start)
    other = bullet_factory(two_robots(0.3))  # a third server stepped in between
    for command in commands:
        first.step(command)
        other.step(np.full((2, 2), 5.0))
        second.step(command)
    assert first.poses().tobytes() == second.poses().tobytes()
    assert np.max(np.abs(first.poses()[:2] - start[:2])) > 0.05  # they did move


def test_pybullet_is_deterministic_across_processes() -> None:
    outputs = []
    for _ in range(2):
        result = subprocess.run(
            [sys.executable, "-c", DETERMINISM_SCRIPT],
            capture_output=True,
            text=True,
            timeout=120,
            check=True,
        )
        # PyBullet's C code prints a banner to stdout too; pick out the 4 x 3 doubles.
        found = re.search(r"[0-9a-f]{192}", result.stdout)
        assert found is not None, result.stdout
        outputs.append(found.group())
    assert outputs[0] == outputs[1]
    assert outputs[0] == run_determinism_script_here()


def test_pybullet_touching_pairs(bullet_factory: Callable[..., PyBulletBackend]) -> None:
    overlapping = bullet_factory(two_robots(0.10))
    overlapping.step(np.zeros((2, 2)))
    np.testing.assert_array_equal(overlapping.touching_pairs(), [[0, 1]])
    # The overlap pushes them apart.
    assert np.hypot(*np.diff(overlapping.poses()[:2], axis=1)[:, 0]) > 0.10

    apart = bullet_factory(two_robots(0.3))
    apart.step(np.zeros((2, 2)))
    pairs = apart.touching_pairs()
    assert pairs.shape == (0, 2)
    assert pairs.dtype == np.int64


def test_pybullet_robot_pushes_another(bullet_factory: Callable[..., PyBulletBackend]) -> None:
    backend = bullet_factory(np.array([[0.0, 0.25, 1.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]))
    forward = np.array([[10.0, 0.0, 0.0], [10.0, 0.0, 0.0]])
    touched = False
    for _ in range(60):
        backend.step(forward)
        touched = touched or [0, 1] in backend.touching_pairs().tolist()
    assert touched
    assert backend.poses()[0, 1] > 0.27  # the standing robot was shoved along
    assert backend.poses()[0, 2] == pytest.approx(1.0, abs=1e-3)  # the far one was not


def test_pybullet_instances_are_independent_and_close_twice() -> None:
    a = PyBulletBackend(two_robots(0.5))
    b = PyBulletBackend(two_robots(0.5))
    assert a._client != b._client
    a.close()
    a.close()
    b.step(np.ones((2, 2)))
    assert b.poses()[0, 0] > 0.0
    with pytest.raises(RuntimeError, match="closed"):
        a.step(np.ones((2, 2)))
    b.close()
    with PyBulletBackend(two_robots(0.5)) as c:
        c.step(np.zeros((2, 2)))
    with pytest.raises(RuntimeError, match="closed"):
        c.poses()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="display detection is Linux")
def test_pybullet_gui_falls_back_without_display(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    with pytest.warns(RuntimeWarning, match="no display"):
        backend = PyBulletBackend(two_robots(0.5), gui=True)
    try:
        assert backend.gui is False
        backend.step(np.zeros((2, 2)))
    finally:
        backend.close()


@pytest.mark.parametrize(
    ("option", "value"),
    [
        ("substeps", 0),
        ("substeps", 1.5),
        ("solver_iterations", 0),
        ("time_step", -0.1),
        ("motor_torque", 0.0),
    ],
)
def test_pybullet_rejects_bad_options(option: str, value: float) -> None:
    with pytest.raises(ValueError, match=option):
        PyBulletBackend(two_robots(0.5), **{option: value})


def test_pybullet_backend_prints_no_banner_and_keeps_stderr() -> None:
    # PyBullet's C module prints "pybullet build time: ..." on descriptor 2 when imported;
    # through the backend it must not, while the process's own stderr still works afterwards.
    code = textwrap.dedent(
        """
        import sys
        from robotarium_sim.backends.pybullet_backend import PyBulletBackend
        import pybullet
        backend = PyBulletBackend([[0.0], [0.0], [0.0]])
        backend.close()
        print("stdout ok")
        print("stderr ok", file=sys.stderr)
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=True
    )
    assert done.stdout == "stdout ok\n"
    assert done.stderr == "stderr ok\n"
