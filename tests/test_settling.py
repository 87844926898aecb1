"""PyBullet robots at rest stay at rest, and pose controllers converge as on the exact unicycle.

The classic CLF pose controller is ill-conditioned near its goal: within a tenth of a millimetre
the polar angle of the goal swings with any sideways motion of the pose point. Measured on the
kinematic twin, random pose noise of 1e-6 m and 1e-5 rad per step is enough to keep the
``uni_go_to_pose_clf`` example from ending within 3,000 steps (it ends in about 400 without
noise), so these bounds are tight on purpose.
"""

from __future__ import annotations

import numpy as np
import pytest

from robotarium_sim.backends import KinematicBackend
from robotarium_sim.backends.kinematic import wrap_angle
from robotarium_sim.backends.pybullet_backend import PyBulletBackend
from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.drive import unicycle_to_wheels
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.utilities.barrier_certificates import create_unicycle_barrier_certificate
from robotarium_sim.utilities.controllers import create_clf_unicycle_pose_controller
from robotarium_sim.utilities.misc import at_pose, generate_initial_conditions

TEN_SECONDS = 303  # control steps of 0.033 s

#: Headings on and off the world axes: the friction pyramid is aligned with the latter.
REST_START = np.array([[0.0, 0.5, -1.2, 0.3], [0.0, -0.3, 0.7, 0.5], [0.0, np.pi, -2.0, 1.0]])


def drift(history: np.ndarray) -> tuple[float, float]:
    """Largest change of position (m) and heading (rad) over poses ``(T, 3, N)``."""
    change = history - history[0]
    return float(np.abs(change[:, :2]).max()), float(np.abs(wrap_angle(change[:, 2])).max())


def hold_still(backend: PyBulletBackend, steps: int) -> np.ndarray:
    zero = np.zeros((2, backend.number_of_robots))
    history = [backend.poses()]
    for _ in range(steps):
        backend.step(zero)
        history.append(backend.poses())
    return np.array(history)


def test_robots_at_rest_stay_at_rest() -> None:
    with PyBulletBackend(REST_START) as backend:
        moved, turned = drift(hold_still(backend, TEN_SECONDS))
    # Measured: 3e-9 m and 2e-8 rad in 10 s (before: 8e-6 m and 1.1e-4 rad).
    assert moved < 1e-6
    assert turned < 1e-6


def stop_from_full_speed(tilt_damping: float) -> np.ndarray:
    """Drive 1 s at 0.2 m/s (one robot) and turning (the other), stop, wait 1 s; then hold
    still for 10 s and return those poses ``(304, 3, 2)``."""
    start = np.array([[0.0, 0.5], [0.0, -0.3], [0.0, 1.0]])
    with PyBulletBackend(start, tilt_damping=tilt_damping) as backend:
        wheels = unicycle_to_wheels(np.array([[0.2, 0.0], [0.0, 3.0]]))
        for _ in range(30):
            backend.step(wheels)
        hold_still(backend, 30)
        return hold_still(backend, TEN_SECONDS)


def test_robots_settle_after_a_stop() -> None:
    moved, turned = drift(stop_from_full_speed(0.005))
    assert moved < 1e-5  # measured 5e-7 m
    assert turned < 1e-5  # measured 1e-8 rad


def test_undamped_body_rocks_after_a_stop() -> None:
    # Why the tilt damping exists: the body hangs between its wheels and rocks after a stop,
    # rolling the robot to and fro (measured 2.4 mm over the 10 s).
    moved, _ = drift(stop_from_full_speed(0.0))
    assert moved > 1e-4


def test_turning_on_the_spot_with_reversals_keeps_the_pose_point() -> None:
    # Random turn rates, reversing often: with the wheels on a plane, stale contact points threw
    # the robot off the ground and it fell through it for a substep (0.4 mm of drift here).
    rng = np.random.default_rng(1)
    with PyBulletBackend(np.array([[0.0], [0.0], [0.3]])) as backend:
        for _ in range(60):
            backend.step(unicycle_to_wheels(np.array([[0.0], [rng.uniform(-3.14, 3.14)]])))
        position = backend.poses()[:2, 0]
    assert np.hypot(*position) < 1e-4  # measured 2e-5 m


def test_first_substep_already_stands_on_the_ground() -> None:
    # A wheel touching its ground sphere at exactly zero distance gets no contact: placed at the
    # resting depth, the robot does not drop (it fell 2.6 mm before it landed).
    with PyBulletBackend(np.zeros((3, 1))) as backend:
        backend.step(np.zeros((2, 1)))
        height = pybullet.getBasePositionAndOrientation(
            backend._robots[0], physicsClientId=backend._client
        )[0][2]
    # The centre of mass rests 4 mm above the ground (12 mm below the axle).
    assert height == pytest.approx(0.004 - 1e-5, abs=2e-6)


def clf_example_steps(backend: str, seed: int, limit: int = 1000) -> int:
    """Steps until ``at_pose`` holds for all 5 robots in the classic ``uni_go_to_pose_clf``
    example (its start, random goals drawn with ``seed``), at most ``limit``."""
    start = np.array(
        [[1.0, 0.5, -0.5, 0.0, 0.28], [0.8, -0.3, -0.75, 0.1, 0.34], [0.0, 0.0, 0.0, 0.0, 0.0]]
    )
    goals = generate_initial_conditions(5, rng=seed)
    controller = create_clf_unicycle_pose_controller()
    certificate = create_unicycle_barrier_certificate()
    with Robotarium(5, False, False, start, backend=backend) as r:
        x = r.get_poses()
        r.step()
        steps = 0
        while np.size(at_pose(x, goals)) != 5 and steps < limit:
            x = r.get_poses()
            r.set_velocities(np.arange(5), certificate(controller(x, goals), x))
            r.step()
            steps += 1
    return steps


@pytest.mark.parametrize("seed", [0, 1])
def test_clf_pose_example_ends_as_on_the_exact_unicycle(seed: int) -> None:
    exact = clf_example_steps("kinematic", seed)
    physics = clf_example_steps("pybullet", seed)
    # Measured: 403 / 404 and 479 / 481 (before: PyBullet never ended, 55,519 steps once).
    assert exact < 1000
    assert abs(physics - exact) <= 0.1 * exact


def test_tilt_damping_must_not_be_negative() -> None:
    with pytest.raises(ValueError, match="tilt_damping"):
        PyBulletBackend(np.zeros((3, 1)), tilt_damping=-0.1)


def test_kinematic_twin_is_exact_at_rest() -> None:
    # The reference the PyBullet bounds are read against.
    backend = KinematicBackend(REST_START)
    for _ in range(10):
        backend.step(np.zeros((2, 4)))
    np.testing.assert_array_equal(backend.poses()[:2], REST_START[:2])
