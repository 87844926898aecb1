"""V2.0.0's GTernal beside the GRITSbot: its spec, its URDF, and its fidelity in PyBullet."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator

import numpy as np
import pytest

from robotarium_sim.backends import Backend, KinematicBackend, create_backend
from robotarium_sim.backends.kinematic import wrap_angle
from robotarium_sim.backends.pybullet_backend import PyBulletBackend
from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.constants import TIME_STEP
from robotarium_sim.drive import clip_wheel_speeds, unicycle_to_wheels
from robotarium_sim.model import GTERNAL_URDF, gternal_urdf, urdf_path
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.robots import GRITSBOT, GTERNAL, ROBOTS, RobotSpec, robot_spec

Command = Callable[[float], np.ndarray]  # time (s) -> unicycle velocities (2, N)


def floats(text: str) -> list[float]:
    return [float(value) for value in text.split()]


def drive(backend: Backend, command: Command, steps: int) -> np.ndarray:
    """Poses before and after each of ``steps`` steps, ``(steps + 1, 3, N)``, with the GTernal's
    own wheel conversion and limit."""
    history = [backend.poses()]
    for k in range(steps):
        wheels = unicycle_to_wheels(
            command(k * TIME_STEP), GTERNAL.wheel_radius, GTERNAL.base_length
        )
        clipped, _ = clip_wheel_speeds(wheels, GTERNAL.max_wheel_speed)
        backend.step(clipped)
        history.append(backend.poses())
    return np.array(history)


def constant(v: float, w: float) -> Command:
    return lambda t: np.array([[v], [w]])


@pytest.fixture
def gternal() -> Iterator[Callable[[np.ndarray], PyBulletBackend]]:
    made: list[PyBulletBackend] = []

    def make(poses: np.ndarray) -> PyBulletBackend:
        backend = PyBulletBackend(poses, robot="gternal")
        made.append(backend)
        return backend

    yield make
    for backend in made:
        backend.close()


# -- spec ------------------------------------------------------------------------------------


def test_specs_hold_the_reference_constants() -> None:
    assert ROBOTS == {"gritsbot": GRITSBOT, "gternal": GTERNAL}
    assert (GTERNAL.wheel_radius, GTERNAL.base_length, GTERNAL.diameter) == (0.016, 0.11, 0.11)
    assert GTERNAL.collider_offset == 0.01
    assert GTERNAL.max_wheel_speed == pytest.approx(0.2 / 0.016)
    assert (GRITSBOT.base_length, GRITSBOT.collider_offset) == (0.105, 0.0)
    assert robot_spec("gternal") is GTERNAL
    assert robot_spec(GTERNAL) is GTERNAL
    with pytest.raises(ValueError, match=r"robot 'khepera'.*gritsbot, gternal"):
        robot_spec("khepera")
    with pytest.raises(TypeError, match="robot must be"):
        robot_spec(3)  # type: ignore[arg-type]
    with pytest.raises(AttributeError):
        GTERNAL.base_length = 0.2  # type: ignore[misc]


# -- URDF ------------------------------------------------------------------------------------


def test_gternal_urdf_geometry() -> None:
    root = ET.parse(gternal_urdf()).getroot()
    assert root.get("name") == "gternal"
    assert urdf_path(GTERNAL_URDF).name == "gternal.urdf"
    joints = {joint.get("name"): joint for joint in root.iter("joint")}
    assert list(joints) == ["left_wheel_joint", "right_wheel_joint"]
    left = floats(joints["left_wheel_joint"].find("origin").get("xyz"))
    right = floats(joints["right_wheel_joint"].find("origin").get("xyz"))
    assert left[1] - right[1] == pytest.approx(GTERNAL.base_length)
    for joint in joints.values():
        wheel = root.find(f"link[@name='{joint.find('child').get('link')}']")
        radius = float(wheel.find("collision/geometry/sphere").get("radius"))
        assert radius == pytest.approx(GTERNAL.wheel_radius)
    base = root.find("link[@name='base_link']")
    body = next(c for c in base.findall("collision") if c.find("geometry/cylinder") is not None)
    x, y, _ = floats(body.find("origin").get("xyz"))
    assert (x, y) == (pytest.approx(GTERNAL.collider_offset), 0.0)
    assert 2 * float(body.find("geometry/cylinder").get("radius")) == pytest.approx(0.11)
    # The centre of mass on the vertical through the axle midpoint, as the GRITSbot's.
    com = floats(base.find("inertial/origin").get("xyz"))
    assert com[:2] == [0.0, 0.0] and com[2] < 0.0


def test_pybullet_loads_the_gternal(gternal: Callable[[np.ndarray], PyBulletBackend]) -> None:
    backend = gternal(np.array([[0.3], [-0.2], [1.0]]))
    cid = backend._client
    body = backend._robots[0]
    shapes = pybullet.getCollisionShapeData(body, -1, physicsClientId=cid)
    cylinder = next(shape for shape in shapes if shape[2] == pybullet.GEOM_CYLINDER)
    # Reported relative to the centre of mass, which sits on the axle midpoint's vertical.
    assert cylinder[5][0] == pytest.approx(GTERNAL.collider_offset)
    np.testing.assert_allclose(backend.poses()[:, 0], [0.3, -0.2, 1.0], atol=1e-9)
    assert backend.robot is GTERNAL


# -- fidelity against the exact unicycle -------------------------------------------------------


@pytest.mark.parametrize("heading", [0.3, 2.0])
def test_gternal_straight_line(
    gternal: Callable[[np.ndarray], PyBulletBackend], heading: float
) -> None:
    steps = round(3.0 / TIME_STEP)
    history = drive(gternal(np.array([[0.1], [0.2], [heading]])), constant(0.1, 0.0), steps)
    travelled = np.hypot(*(history[-1, :2, 0] - history[0, :2, 0]))
    assert travelled == pytest.approx(0.1 * steps * TIME_STEP, rel=0.02)
    direction = math.atan2(*(history[-1, 1::-1, 0] - history[0, 1::-1, 0]))
    assert abs(direction - heading) < 0.01
    assert abs(wrap_angle(history[-1, 2, 0] - heading)) < 0.01


@pytest.mark.parametrize("rate", [2.0, -2.0])
def test_gternal_turn_rate(gternal: Callable[[np.ndarray], PyBulletBackend], rate: float) -> None:
    history = drive(gternal(np.array([[0.0], [0.0], [0.7]])), constant(0.0, rate), 60)
    thetas = np.unwrap(history[:, 2, 0])
    start, stop = 10, 10 + round(1.5 / TIME_STEP)
    measured = (thetas[stop] - thetas[start]) / ((stop - start) * TIME_STEP)
    assert measured == pytest.approx(rate, rel=0.03)
    assert np.hypot(*history[-1, :2, 0]) < 0.01


def mixed_command(t: float) -> np.ndarray:
    return np.array(
        [
            [0.1, 0.15, 0.05],
            [1.5 * math.sin(t), 2.0 * math.cos(0.7 * t), -1.0 + 0.5 * math.sin(2.0 * t)],
        ]
    )


MIXED_START = np.array([[-0.5, 0.5, 0.0], [0.0, 0.3, -0.5], [0.0, 1.0, 2.0]])


def test_gternal_tracks_kinematic_on_mixed_commands(
    gternal: Callable[[np.ndarray], PyBulletBackend],
) -> None:
    steps = round(10.0 / TIME_STEP)
    bullet = drive(gternal(MIXED_START), mixed_command, steps)
    exact = drive(KinematicBackend(MIXED_START, robot="gternal"), mixed_command, steps)
    errors = np.hypot(*(bullet[:, :2] - exact[:, :2]).transpose(1, 0, 2))
    assert errors.max() < 0.03
    path = np.hypot(*np.diff(exact[:, :2], axis=0).transpose(1, 0, 2)).sum(axis=0)
    assert np.all(path > 0.45)


# -- the robot's geometry in the simulator ---------------------------------------------------


def test_kinematic_backend_uses_the_gternal_base_length() -> None:
    backend = create_backend("kinematic", np.zeros((3, 1)), robot="gternal")
    backend.step(np.array([[-5.0], [5.0]]))
    # w = r (right - left) / base_length with base_length 0.11
    assert backend.poses()[2, 0] == pytest.approx(0.016 * 10.0 / 0.11 * TIME_STEP)
    np.testing.assert_allclose(backend.wheel_angles()[:, 0], [-5 * TIME_STEP, 5 * TIME_STEP])
    # Its bodies are discs 0.01 m ahead of the pose point.
    pair = KinematicBackend(np.array([[0.0, 0.125], [0.0, 0.0], [0.0, math.pi]]), robot="gternal")
    np.testing.assert_array_equal(pair.touching_pairs(), [[0, 1]])  # centres 0.105 apart
    assert KinematicBackend(
        np.array([[0.0, 0.125], [0.0, 0.0], [0.0, math.pi]])
    ).touching_pairs().shape == (0, 2)


@pytest.mark.parametrize(("robot", "exceeded"), [("gritsbot", 0), ("gternal", 10)])
def test_wheel_conversion_and_limit_use_the_robot(robot: str, exceeded: int) -> None:
    # v = 0.15, w = 0.93: the outer wheel turns (0.15 + 0.93 L / 2) / 0.016, 12.43 rad/s with
    # the GRITSbot's L = 0.105 (within 12.5) and 12.57 rad/s with the GTernal's 0.11 (over).
    robotarium = Robotarium(
        1,
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=np.zeros((3, 1)),
        backend="kinematic",
        robot=robot,
    )
    assert robotarium.base_length == ROBOTS[robot].base_length
    for _ in range(10):
        robotarium.get_poses()
        robotarium.set_velocities([0], np.array([[0.15], [0.93]]))
        robotarium.step()
    assert robotarium.safety_report.actuator_violations == exceeded
    turned = robotarium.poses[2, 0]
    # Clipping the outer wheel slows the turn only for the GTernal.
    if exceeded:
        right, left = 12.5, (0.15 - 0.93 * 0.055) / 0.016
        assert turned == pytest.approx(10 * TIME_STEP * 0.016 * (right - left) / 0.11)
    else:
        assert turned == pytest.approx(10 * TIME_STEP * 0.93)


def test_robotarium_builds_gternals_in_pybullet() -> None:
    robotarium = Robotarium(
        2,
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=np.array([[0.0, 0.4], [0.0, 0.0], [0.0, 0.0]]),
        robot=GTERNAL,
    )
    try:
        assert isinstance(robotarium.robot, RobotSpec) and robotarium.robot.name == "gternal"
        assert robotarium.backend.robot is GTERNAL
        assert robotarium.wheel_radius == 0.016 and robotarium.base_length == 0.11
    finally:
        robotarium.close()
