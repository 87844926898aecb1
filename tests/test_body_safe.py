"""The body-safe unicycle certificate: geometry, safety in hard encounters, recovery, liveness."""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np
import pytest

from robotarium_sim.barriers.body_safe import (
    BODY_RADIUS,
    build_body_safe_qp,
    class_k,
    covering_disc,
    recovery_time_bound,
    scale_to_limits,
)
from robotarium_sim.barriers.body_safe_certificate import RelaxedCertificateWarning
from robotarium_sim.barriers.failures import BarrierFailureWarning
from robotarium_sim.constants import (
    ARENA,
    BASE_LENGTH,
    COLLISION_CHECK_OFFSET,
    COLLISION_DIAMETER,
    MAX_ANGULAR_VELOCITY,
    MAX_WHEEL_SPEED,
    ROBOT_DIAMETER,
    TIME_STEP,
    WHEEL_RADIUS,
)
from robotarium_sim.drive import unicycle_to_wheels
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.safety import colliding_pairs
from robotarium_sim.utilities.barrier_certificates import create_body_safe_unicycle_certificate
from robotarium_sim.utilities.misc import generate_initial_conditions
from robotarium_sim.utilities.transformations import create_si_to_uni_mapping


def min_centre_distance(poses: np.ndarray) -> float:
    d = poses[:2, :, None] - poses[:2, None, :]
    dist = np.hypot(d[0], d[1])
    dist[np.diag_indices(poses.shape[1])] = np.inf
    return float(dist.min())


def covering_distance(poses: np.ndarray, offset: float) -> float:
    ahead = poses[:2] + offset * np.vstack((np.cos(poses[2]), np.sin(poses[2])))
    return min_centre_distance(np.vstack((ahead, poses[2])))


@dataclass
class Trace:
    """What a closed-loop run recorded, step by step (``T`` steps)."""

    centre: np.ndarray  # (T,) closest centres
    covering: np.ndarray  # (T,) closest covering centres
    collisions: np.ndarray  # (T,) pairs by the testbed's rule
    wheels: np.ndarray  # (T,) largest commanded wheel speed, rad/s
    turn: np.ndarray  # (T,) largest commanded turn rate, rad/s
    final: np.ndarray  # (3, N) poses at the end
    robotarium: Robotarium


def drive(
    start: np.ndarray,
    goals: np.ndarray | None,
    steps: int,
    *,
    commands: np.ndarray | None = None,
    **options: object,
) -> tuple[Trace, object]:
    """Run the certificate in closed loop on the kinematic backend.

    Goals ``(2, N)`` are reached with the README's loop (SI controller at the points 0.05 m
    ahead, ``create_si_to_uni_mapping``); fixed ``commands`` ``(2, N)`` replace it.
    """
    n = start.shape[1]
    robotarium = Robotarium(
        n, show_figure=False, sim_in_real_time=False, initial_conditions=start, backend="kinematic"
    )
    certificate = create_body_safe_unicycle_certificate(**options)
    si_to_uni, uni_to_si = create_si_to_uni_mapping()
    rows: list[tuple[float, float, int, float, float]] = []
    for _ in range(steps):
        x = robotarium.get_poses()
        if commands is None:
            dxi = goals - uni_to_si(x)
            norms = np.hypot(dxi[0], dxi[1])
            dxi = dxi * np.minimum(1.0, 0.2 / np.maximum(norms, 1e-9))
            dxu = si_to_uni(dxi, x)
        else:
            dxu = commands
        safe = certificate(dxu, x)
        rows.append(
            (
                min_centre_distance(x),
                covering_distance(x, certificate.covering_offset),
                len(colliding_pairs(x)),
                float(np.max(np.abs(unicycle_to_wheels(safe)))),
                float(np.max(np.abs(safe[1]))),
            )
        )
        robotarium.set_velocities(np.arange(n), safe)
        robotarium.step()
    final = robotarium.get_poses()
    data = np.array(rows)
    trace = Trace(data[:, 0], data[:, 1], data[:, 2], data[:, 3], data[:, 4], final, robotarium)
    return trace, certificate


def reached(final: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """Distance ``(N,)`` of each robot's controlled point (0.05 m ahead) from its goal."""
    ahead = final[:2] + 0.05 * np.vstack((np.cos(final[2]), np.sin(final[2])))
    return np.hypot(*(ahead - goals))


def assert_safe(trace: Trace, after: int = 0) -> None:
    """The testbed's rule, bodies and limits hold in every step from ``after`` on."""
    assert trace.collisions[after:].sum() == 0
    assert trace.centre[after:].min() > 2 * BODY_RADIUS
    assert trace.wheels.max() <= MAX_WHEEL_SPEED
    assert trace.turn.max() <= MAX_ANGULAR_VELOCITY
    report = trace.robotarium.safety_report
    assert report.actuator_violations == 0
    assert report.boundary_violations == 0


def test_covering_disc_holds_the_body_and_the_collision_disc() -> None:
    # The GRITSbot's own body: 0.01875 m ahead, radius 0.07375 m.
    offset, radius = covering_disc(ROBOT_DIAMETER / 2, COLLISION_CHECK_OFFSET, COLLISION_DIAMETER)
    assert (offset, radius) == pytest.approx((0.01875, 0.07375))
    # The default body (5 mm for PyBullet's tilt): body and collision disc inside, touching the
    # covering circle at the back and at the front.
    offset, radius = covering_disc(BODY_RADIUS, COLLISION_CHECK_OFFSET, COLLISION_DIAMETER)
    assert (offset, radius) == pytest.approx((0.01625, 0.07625))
    assert offset + BODY_RADIUS == pytest.approx(radius)
    assert abs(COLLISION_CHECK_OFFSET - offset) + COLLISION_DIAMETER / 2 == pytest.approx(radius)
    certificate = create_body_safe_unicycle_certificate()
    assert certificate.safety_radius == pytest.approx(2 * 0.07625 + 0.005)


def test_covering_distance_implies_both_rules() -> None:
    # Random pose pairs whose covering centres are 2 rho apart: never a collision, never bodies.
    offset, radius = covering_disc(BODY_RADIUS, COLLISION_CHECK_OFFSET, COLLISION_DIAMETER)
    rng = np.random.default_rng(0)
    headings = rng.uniform(-np.pi, np.pi, (2, 5000))
    bearing = rng.uniform(-np.pi, np.pi, 5000)
    q1 = np.zeros((2, 5000))
    q2 = 2 * radius * (1 + 1e-9) * np.vstack((np.cos(bearing), np.sin(bearing)))
    c1 = q1 - offset * np.vstack((np.cos(headings[0]), np.sin(headings[0])))
    c2 = q2 - offset * np.vstack((np.cos(headings[1]), np.sin(headings[1])))
    assert np.hypot(*(c1 - c2)).min() >= 2 * BODY_RADIUS - 1e-12
    p1 = c1 + COLLISION_CHECK_OFFSET * np.vstack((np.cos(headings[0]), np.sin(headings[0])))
    p2 = c2 + COLLISION_CHECK_OFFSET * np.vstack((np.cos(headings[1]), np.sin(headings[1])))
    assert np.hypot(*(p1 - p2)).min() >= COLLISION_DIAMETER - 1e-12


def test_nominal_that_breaks_nothing_is_returned_unchanged() -> None:
    poses = np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, 0.0]])
    dxu = np.array([[0.1, -0.05], [0.5, -0.3]])
    certificate = create_body_safe_unicycle_certificate()
    np.testing.assert_allclose(certificate(dxu, poses), dxu, rtol=0, atol=1e-12)
    assert certificate.last_status == "nominal feasible"


def test_limits_are_constraints_of_the_qp() -> None:
    # Nominal commands far over the wheel and turn limits, robots close together.
    rng = np.random.default_rng(3)
    poses = generate_initial_conditions(30, spacing=0.2, width=1.2, height=1.0, rng=rng)
    certificate = create_body_safe_unicycle_certificate()
    for _ in range(20):
        dxu = np.vstack((rng.uniform(-1.0, 1.0, 30), rng.uniform(-20.0, 20.0, 30)))
        safe = certificate(dxu, poses)
        assert np.max(np.abs(unicycle_to_wheels(safe))) <= MAX_WHEEL_SPEED
        assert np.max(np.abs(safe[1])) <= MAX_ANGULAR_VELOCITY
    assert certificate.failures == 0


def test_scaling_the_nominal_keeps_its_curvature() -> None:
    dxu = np.array([[0.4, 0.01], [2.0, 10.0]])
    scaled = scale_to_limits(dxu, BASE_LENGTH, WHEEL_RADIUS * MAX_WHEEL_SPEED, MAX_ANGULAR_VELOCITY)
    np.testing.assert_allclose(scaled[1] / scaled[0], dxu[1] / dxu[0])
    assert np.max(np.abs(unicycle_to_wheels(scaled))) <= MAX_WHEEL_SPEED
    assert np.max(np.abs(scaled[1])) <= MAX_ANGULAR_VELOCITY


def test_head_on_robots_stay_apart_and_pass() -> None:
    start = np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, np.pi]])
    goals = np.array([[0.5, -0.5], [0.0, 0.0]])
    trace, certificate = drive(start, goals, 450)
    assert_safe(trace)
    assert trace.covering.min() >= 2 * certificate.covering_radius
    # The detour rule passed them: both at the other's start after 15 s.
    assert reached(trace.final, goals).max() < 0.02


def test_head_on_without_the_liveness_rule_deadlocks() -> None:
    start = np.array([[-0.5, 0.5], [0.0, 0.0], [0.0, np.pi]])
    goals = np.array([[0.5, -0.5], [0.0, 0.0]])
    trace, _ = drive(start, goals, 300, liveness=False)
    assert_safe(trace)
    # The symmetric equilibrium: neither moved off the line, both stopped short of the other.
    assert np.abs(trace.final[1]).max() < 1e-6
    assert reached(trace.final, goals).min() > 0.5


def test_back_to_back_while_reversing() -> None:
    # Backs 0.2 m apart, both reversing at full speed: the backs are what would touch.
    start = np.array([[-0.1, 0.1], [0.0, 0.0], [np.pi, 0.0]])
    commands = np.array([[-0.2, -0.2], [0.0, 0.0]])
    trace, certificate = drive(start, None, 120, commands=commands)
    assert_safe(trace)
    assert trace.covering.min() >= 2 * certificate.covering_radius
    # They closed in until the covering discs stopped them: to within 1 cm of the closest
    # centres that allows (backs 0.125 m apart; points 0.05 m ahead held 0.17 m apart would
    # have let the centres come to 0.07 m).
    closest = certificate.safety_radius - 2 * certificate.covering_offset
    assert closest <= trace.centre.min() < closest + 0.01


def test_four_way_crossing() -> None:
    start = np.array(
        [[-0.7, 0.7, 0.0, 0.0], [0.0, 0.0, -0.7, 0.7], [0.0, np.pi, np.pi / 2, -np.pi / 2]]
    )
    goals = -start[:2]
    trace, _ = drive(start, goals, 600)
    assert_safe(trace)
    assert reached(trace.final, goals).max() < 0.02


def test_robot_pinned_in_a_corner_by_another() -> None:
    xmin, _, ymin, _ = ARENA
    # Robot 0 holds the corner (its body touches neither wall); robot 1 drives at it.
    corner = np.array([xmin + 0.08, ymin + 0.08])
    start = np.array([[corner[0], 0.0], [corner[1], 0.0], [np.pi / 4, -3 * np.pi / 4]])
    goals = np.column_stack((corner, corner + 0.01))
    trace, certificate = drive(start, goals, 300)
    assert_safe(trace)
    # Every body stays inside the arena: centres at least the body radius from both walls.
    assert trace.final[0].min() - xmin >= BODY_RADIUS - 1e-9
    assert trace.final[1].min() - ymin >= BODY_RADIUS - 1e-9
    assert trace.covering.min() >= 2 * certificate.covering_radius


def test_start_inside_the_safety_distance_is_recovered_within_2_s() -> None:
    # Facing each other, centres 0.14 m apart: the testbed's rule fires at the start.
    start = np.array([[-0.07, 0.07, 0.5], [0.0, 0.0, 0.3], [0.0, np.pi, 1.0]])
    goals = start[:2].copy()
    trace, certificate = drive(start, goals, 120)
    assert trace.collisions[0] == 1
    within = round(2.0 / TIME_STEP)
    assert_safe(trace, after=within)
    recovered = int(np.argmax(trace.covering >= 2 * certificate.covering_radius))
    assert 0 < recovered * TIME_STEP <= 2.0
    depth = certificate.safety_radius - covering_distance(start, certificate.covering_offset)
    bound = recovery_time_bound(
        depth,
        certificate.barrier_gain,
        certificate.recovery_speed,
        certificate.safety_margin,
        certificate.dead_zone,
    )
    assert bound < 2.0
    assert recovered * TIME_STEP <= bound + 2 * TIME_STEP
    # The report's per-robot violation time: robots 0 and 1 only, and under 2 s.
    seconds = trace.robotarium.safety_report.robot_violation_seconds
    assert seconds[2] == 0.0
    assert 0.0 < max(seconds) <= 2.0


def test_hundred_robots_random_goals_kinematic() -> None:
    n = 100
    robotarium_start = Robotarium(n, show_figure=False, sim_in_real_time=False, seed=4)
    start = robotarium_start.get_poses()
    robotarium_start.close()
    goals = generate_initial_conditions(n, spacing=0.2, width=3.0, height=1.8, rng=5)[:2]
    trace, certificate = drive(start, goals, 150)
    assert_safe(trace, after=round(2.0 / TIME_STEP))
    assert trace.robotarium.safety_report.body_contacts == 0
    assert certificate.failures == 0


@pytest.mark.slow
def test_hundred_robots_random_goals_pybullet() -> None:
    n = 100
    robotarium = Robotarium(n, show_figure=False, sim_in_real_time=False, seed=4)
    certificate = create_body_safe_unicycle_certificate()
    si_to_uni, uni_to_si = create_si_to_uni_mapping()
    goals = generate_initial_conditions(n, spacing=0.2, width=3.0, height=1.8, rng=5)[:2]
    closest = []
    for k in range(450):
        x = robotarium.get_poses()
        if k >= round(2.0 / TIME_STEP):
            closest.append(min_centre_distance(x))
            assert len(colliding_pairs(x)) == 0
        dxi = goals - uni_to_si(x)
        dxi *= np.minimum(1.0, 0.2 / np.maximum(np.hypot(dxi[0], dxi[1]), 1e-9))
        robotarium.set_velocities(np.arange(n), certificate(si_to_uni(dxi, x), x))
        robotarium.step()
    report = robotarium.safety_report
    robotarium.close()
    assert min(closest) > 2 * BODY_RADIUS
    assert report.body_contacts == 0
    assert report.actuator_violations == 0 and report.boundary_violations == 0
    assert certificate.failures == 0


def squeezed() -> tuple[np.ndarray, np.ndarray]:
    """Two robots too close between two walls too close: no input satisfies every row."""
    poses = np.array([[-0.05, 0.05], [0.0, 0.0], [np.pi / 2, np.pi / 2]])
    boundary = np.array([-0.12, 0.12, -1.0, 1.0])
    return poses, boundary


def test_infeasible_instant_brakes_counts_and_warns_once() -> None:
    poses, boundary = squeezed()
    certificate = create_body_safe_unicycle_certificate(
        boundary_points=boundary, relax_infeasible=False
    )
    dxu = np.array([[0.1, 0.1], [0.0, 0.0]])
    with pytest.warns(BarrierFailureWarning, match="Commanding zero velocities"):
        safe = certificate(dxu, poses)
    np.testing.assert_array_equal(safe, np.zeros((2, 2)))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        certificate(dxu, poses)
        certificate(dxu, poses)
    assert certificate.failures == 3


def test_infeasible_instant_is_relaxed_by_default() -> None:
    poses, boundary = squeezed()
    certificate = create_body_safe_unicycle_certificate(boundary_points=boundary)
    dxu = np.array([[0.1, 0.1], [0.0, 0.0]])
    with pytest.warns(RelaxedCertificateWarning):
        safe = certificate(dxu, poses)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        certificate(dxu, poses)
    assert certificate.relaxations == 2 and certificate.failures == 0
    # The relaxed answer still separates the pair or pulls a robot in from its wall.
    built = build_body_safe_qp(
        dxu,
        poses,
        gain=certificate.barrier_gain,
        recovery_speed=certificate.recovery_speed,
        radius=certificate.safety_radius,
        offset=certificate.covering_offset,
        boundary=boundary,
        wall_margin=certificate.boundary_margin,
        base_length=BASE_LENGTH,
        rim_limit=certificate.rim_limit,
        angular_limit=MAX_ANGULAR_VELOCITY,
    )
    assert built.violated_rows.size == 3
    assert np.max(np.abs(unicycle_to_wheels(safe))) <= MAX_WHEEL_SPEED


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="barrier_gain"):
        create_body_safe_unicycle_certificate(barrier_gain=0)
    with pytest.raises(ValueError, match="safety_margin"):
        create_body_safe_unicycle_certificate(safety_margin=-1)
    with pytest.raises(ValueError, match="boundary_points"):
        create_body_safe_unicycle_certificate(boundary_points=[0, 0.1, 0, 0.1])
    certificate = create_body_safe_unicycle_certificate()
    with pytest.raises(ValueError, match="poses"):
        certificate(np.zeros((2, 3)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match="dxu"):
        certificate(np.full((2, 3), np.nan), np.zeros((3, 3)))


def test_recovery_time_bound() -> None:
    # 2.5 cm deep: 1.5 cm at 0.05 m/s, then from 1 cm to the 5 mm margin at rate 5 /s.
    assert recovery_time_bound(0.025, 5.0, 0.05, 0.005) == pytest.approx(0.3 + math.log(2.0) / 5.0)
    assert recovery_time_bound(0.004, 5.0, 0.05, 0.005) == 0.0
    # With the default dead zone (half the margin) the pair is driven to h = -2.5 mm.
    assert recovery_time_bound(0.025, 5.0, 0.05, 0.005, 0.0025) == pytest.approx(
        (0.0225 - 0.01) / 0.05 + math.log(0.01 / 0.0025) / 5.0
    )
    assert recovery_time_bound(0.025, 5.0, 0.05, 0.005, 0.005) == math.inf


def test_class_k_is_linear_with_a_dead_zone_and_a_floor() -> None:
    h = np.array([0.02, 0.0, -0.001, -0.0025, -0.004, -0.1])
    np.testing.assert_allclose(
        class_k(h, 5.0, 0.05, 0.0025), [0.1, 0.0, 0.0, 0.0, -0.0075, -0.05], atol=1e-15
    )
