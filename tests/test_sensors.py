"""Sensors from the physics: distance sensors, wheel encoders, IMU, obstacles; the V2 utilities."""

# The V2 utilities draw from numpy's global state, as the reference; their tests seed it.
# ruff: noqa: NPY002

from __future__ import annotations

import math
from dataclasses import replace

import matplotlib
import numpy as np
import pytest

from robotarium_sim.backends.pybullet_backend import OBSTACLE_THICKNESS, PyBulletBackend
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.sensors import SENSOR_MODELS, SensorModel, sensor_model
from robotarium_sim.sensors import parameters as p
from robotarium_sim.sensors.geometry import (
    ray_circle_distances,
    ray_segment_distances,
    segment_point_distances,
)
from robotarium_sim.sensors.noise import (
    encoder_increments,
    single_draw_distance_readings,
    two_draw_distance_readings,
)
from robotarium_sim.sensors.obstacles import obstacle_segments
from robotarium_sim.sensors.odometry import dead_reckoning
from robotarium_sim.sensors.suite import noise_generator
from robotarium_sim.utilities.sensors import (
    simulate_distance_sensors,
    simulate_distance_sensors_without_robots,
)

RANGE = p.DISTANCE_SENSOR_RANGE
FRONT = 3  # index of the sensor looking straight ahead, 0.05 m in front of the collider
LEFT = 1  # the one looking left, 0.06 m to the left
# A wall across the x axis at x = 0.65 in each layout.
WALL_ROWS = np.array([[[0.65, -0.5], [0.65, 0.5]]])
WALL_COLUMNS = WALL_ROWS.transpose(0, 2, 1)
# Four walls around the origin, 0.5 m and 0.4 m away: every sensor of a robot at the origin
# sees one of them.
BOX_ROWS = np.array(
    [
        [[-0.5, -0.4], [0.5, -0.4]],
        [[0.5, -0.4], [0.5, 0.4]],
        [[0.5, 0.4], [-0.5, 0.4]],
        [[-0.5, 0.4], [-0.5, -0.4]],
    ]
)


TWO = np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]])


def make(
    poses: np.ndarray,
    backend: str = "kinematic",
    **kwargs: object,
) -> Robotarium:
    kwargs.setdefault("seed", 0)
    return Robotarium(
        poses.shape[1],
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=poses,
        backend=backend,
        **kwargs,
    )


def run(robotarium: Robotarium, velocities: np.ndarray, steps: int) -> None:
    ids = np.arange(robotarium.number_of_robots)
    for _ in range(steps):
        robotarium.get_poses()
        robotarium.set_velocities(ids, velocities)
        robotarium.step()


def still(n: int) -> np.ndarray:
    return np.zeros((2, n))


def binomial_interval(p_true: float, n: int) -> tuple[float, float]:
    """99 % normal-approximation interval of a binomial fraction."""
    half = 2.576 * math.sqrt(p_true * (1.0 - p_true) / n)
    return p_true - half, p_true + half


@pytest.fixture(params=["kinematic", "pybullet"])
def backend_name(request: pytest.FixtureRequest) -> str:
    return request.param


# -- geometry --------------------------------------------------------------------------------


def test_ray_meets_segment_at_its_parameter() -> None:
    origins = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.6]])
    rays = np.array([[1.2, 0.0], [0.0, 1.2], [-1.2, 0.0], [1.2, 0.0]])
    distances = ray_segment_distances(origins, rays, WALL_ROWS)
    # ahead: 0.65 m; sideways and behind: missed; above the segment's end: missed
    np.testing.assert_allclose(distances[:, 0], [0.65, np.inf, np.inf, np.inf])
    parallel = ray_segment_distances(
        np.zeros((1, 2)), np.array([[1.2, 0.0]]), np.array([[[0.1, 0.0], [0.5, 0.0]]])
    )
    assert np.isinf(parallel[0, 0])


def test_ray_enters_disc_at_the_near_side() -> None:
    origins = np.zeros((3, 2))
    rays = np.array([[1.2, 0.0], [1.2, 0.0], [-1.2, 0.0]])
    centres = np.array([[0.5, 0.03], [1.22, 0.0]])
    distances = ray_circle_distances(origins, rays, centres, 0.055)
    assert distances[0, 0] == pytest.approx(0.5 - math.sqrt(0.055**2 - 0.03**2))
    # A disc centred just past the end is seen by its entry, not under the V2 rule.
    assert distances[1, 1] == pytest.approx(1.22 - 0.055)
    v2_rule = ray_circle_distances(origins, rays, centres, 0.055, rule="centre_in_range")
    assert np.isinf(v2_rule[1, 1])
    assert np.all(np.isinf(distances[2]))  # behind
    inside = ray_circle_distances(np.zeros((1, 2)), np.array([[1.2, 0.0]]), np.zeros((1, 2)), 0.1)
    assert np.isinf(inside[0, 0])  # a ray starting inside a disc does not see it
    with pytest.raises(ValueError, match="rule"):
        ray_circle_distances(origins, rays, centres, 0.055, rule="nearest")  # type: ignore[arg-type]


def test_segment_point_distances() -> None:
    points = np.array([[0.65, 0.0], [0.65, 0.7], [0.0, 0.0]])
    np.testing.assert_allclose(segment_point_distances(points, WALL_ROWS)[:, 0], [0, 0.2, 0.65])


# -- noise models ----------------------------------------------------------------------------


def test_v2_mixture_rates_and_error_over_many_readings() -> None:
    rng = np.random.default_rng(1)
    true = np.full(20_000, 0.6)
    readings = two_draw_distance_readings(
        true,
        distance_range=RANGE,
        error=0.03,
        dropout_prob=0.035,
        outlier_prob=0.014,
        rng=rng,
    )
    n = len(true)
    dropouts = np.mean(readings == -1.0)
    low, high = binomial_interval(0.035, n)
    assert low <= dropouts <= high
    # Outliers are uniform over the range; those outside the nominal band are counted.
    band = 5 * 0.03 * 0.6
    outside = np.mean((readings >= 0) & (np.abs(readings - 0.6) > band))
    expected = (1 - 0.035) * 0.014 * (1 - 2 * band / RANGE)
    low, high = binomial_interval(expected, n)
    assert low <= outside <= high
    nominal = readings[np.abs(readings - 0.6) <= band]
    assert np.std(nominal) == pytest.approx(0.03 * 0.6, rel=0.05)
    assert np.mean(nominal) == pytest.approx(0.6, abs=3 * 0.018 / math.sqrt(len(nominal)))
    nothing = two_draw_distance_readings(
        np.array([np.inf, 1.3]),
        distance_range=RANGE,
        error=0.03,
        dropout_prob=0.0,
        outlier_prob=0.0,
        rng=rng,
    )
    np.testing.assert_array_equal(nothing, [-1.0, -1.0])


def test_v1_mixture_uses_one_draw_and_clips_the_error_at_three_sigma() -> None:
    rng = np.random.default_rng(2)
    n = 20_000
    readings = single_draw_distance_readings(
        np.full(n, 0.6),
        distance_range=RANGE,
        unit=1.2,
        error=0.03,
        dropout_prob=0.035,
        outlier_prob=0.014,
        rng=rng,
    )
    low, high = binomial_interval(0.035, n)
    assert low <= np.mean(np.isnan(readings)) <= high
    t = 0.5  # 0.6 m in units of the 1.2 m range, as v1.0.0 reports
    # Outliers are uniform over [0, 1.2) in reading units: 3/5 of them fall beyond 0.6 + 3 sigma.
    beyond = np.mean(np.abs(readings - t) > 3 * 0.03 * t + 1e-12)
    expected = 0.014 * (1 - 6 * 0.03 * t / 1.2)
    low, high = binomial_interval(expected, n)
    assert low <= beyond <= high
    assert np.nanmax(readings) <= RANGE
    nominal = readings[np.abs(readings - t) <= 3 * 0.03 * t + 1e-12]
    assert np.max(np.abs(nominal - t)) == pytest.approx(3 * 0.03 * t, rel=1e-9)  # clipped


def test_encoder_increments_follow_the_reference_error() -> None:
    rng = np.random.default_rng(3)
    counts = np.full((2, 50_000), 40.0)
    increments = encoder_increments(counts, 0.25, rng)
    assert np.all(increments == np.round(increments))
    # std of N(0, 0.25 sqrt(40)) plus the rounding's 1/sqrt(12)
    assert np.std(increments) == pytest.approx(math.hypot(0.25 * math.sqrt(40), 12**-0.5), rel=0.02)
    assert np.mean(increments) == pytest.approx(40.0, abs=0.01)


# -- models and obstacles ----------------------------------------------------------------------


def test_sensor_models_by_name_and_errors() -> None:
    assert sensor_model("v1") is SENSOR_MODELS["v1"]
    custom = replace(SENSOR_MODELS["v1"], distance_unit=1.0)
    assert sensor_model(custom) is custom
    with pytest.raises(ValueError, match=r"sensor_model 'v3'.*v1, v2"):
        sensor_model("v3")
    with pytest.raises(TypeError, match="sensor_model"):
        sensor_model(2)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="distance_unit"):
        sensor_model(replace(custom, distance_unit=0.0))
    with pytest.raises(ValueError, match="obstacle_layout"):
        sensor_model(replace(custom, obstacle_layout="diagonal"))  # type: ignore[arg-type]


def test_obstacle_layouts_and_checks() -> None:
    np.testing.assert_array_equal(obstacle_segments(WALL_COLUMNS, "columns"), WALL_ROWS)
    np.testing.assert_array_equal(obstacle_segments(WALL_ROWS, "rows"), WALL_ROWS)
    assert obstacle_segments(None, "rows").shape == (0, 2, 2)
    # v1.0.0's default obstacle is one all-NaN segment, never seen.
    assert obstacle_segments(np.full((1, 2, 2), np.nan), "columns").shape == (0, 2, 2)
    with pytest.raises(ValueError, match=r"obstacles must have shape \(M, 2, 2\), got \(2, 2\)"):
        obstacle_segments(np.zeros((2, 2)), "rows")
    with pytest.raises(ValueError, match="inf"):
        obstacle_segments(np.full((1, 2, 2), np.inf), "rows")


# -- distance sensors in the simulator ----------------------------------------------------------


@pytest.mark.parametrize("robot", ["gritsbot", "gternal"])
def test_robot_facing_a_wall_reads_it_within_the_error_model(backend_name: str, robot: str) -> None:
    offset = 0.01 if robot == "gternal" else 0.0
    true = 0.65 - offset - 0.05  # wall minus collider offset and the front sensor's mounting
    robotarium = make(
        np.zeros((3, 1)),
        backend_name,
        robot=robot,
        use_distance_sensors=True,
        obstacles=WALL_ROWS,
        sensor_model="v2",
    )
    readings = []
    for _ in range(60):
        run(robotarium, still(1), 1)
        readings.append(robotarium.get_distances()[FRONT, 0])
    robotarium.close()
    readings = np.array(readings)
    good = readings[np.abs(readings - true) < 5 * 0.03 * true]
    assert len(good) >= 50  # the rest are dropouts (-1) and outliers
    assert np.mean(good) == pytest.approx(true, abs=4 * 0.03 * true / math.sqrt(len(good)))
    assert np.std(good) == pytest.approx(0.03 * true, rel=0.35)


def test_true_distances_in_pybullet_match_the_plane() -> None:
    # Robots at random poses among walls: what PyBullet's rays meet (faces of the bodies,
    # obstacles measured on to their segments) equals the exact planar answer; on a body's
    # face to Bullet's ray-test accuracy (GJK: up to 1.5 mm off-centre), on walls exactly.
    rng = np.random.default_rng(5)
    poses = np.vstack(
        (rng.uniform(-0.45, 0.45, 6), rng.uniform(-0.35, 0.35, 6), rng.uniform(-3, 3, 6))
    )
    poses[:2] = np.array(
        [[-0.3, 0.0, 0.3, -0.3, 0.0, 0.3], [-0.18, -0.18, -0.18, 0.18, 0.18, 0.18]]
    )
    poses[:2] += rng.uniform(-0.04, 0.04, (2, 6))
    diagonal = np.array([[[-0.2, 0.0], [0.0, 0.3]]])
    walls = np.concatenate((BOX_ROWS, diagonal))
    sim = make(poses, "pybullet", use_distance_sensors=True, obstacles=walls, sensor_model="v2")
    exact = make(poses, "kinematic", use_distance_sensors=True, obstacles=walls, sensor_model="v2")
    try:
        hits = []
        for r in (sim, exact):
            origins, directions = r._sensors.distance_sensors.rays(r.backend.body_motion(), r.poses)
            owners = np.repeat(np.arange(6), 7)
            hits.append(r.backend.cast_rays(origins, directions, RANGE, owners))
    finally:
        sim.close()
        exact.close()
    bullet, plane = hits
    np.testing.assert_array_equal(bullet.robot, plane.robot)
    np.testing.assert_array_equal(bullet.obstacle, plane.obstacle)
    walls_hit, robots_hit = plane.obstacle >= 0, plane.robot >= 0
    assert walls_hit.sum() >= 30 and robots_hit.sum() >= 5
    np.testing.assert_allclose(bullet.distance[walls_hit], plane.distance[walls_hit], atol=1e-9)
    np.testing.assert_allclose(bullet.distance[robots_hit], plane.distance[robots_hit], atol=2e-3)
    assert np.all(np.isinf(bullet.distance[~walls_hit & ~robots_hit]))


def test_another_robot_in_the_ray_is_seen_at_its_hull(backend_name: str) -> None:
    # Robot 1 stands 0.4 m to the left of robot 0, facing away, and a wall lies behind it.
    poses = np.array([[0.0, 0.01], [0.0, 0.4], [0.0, math.pi / 2]])
    wall = np.array([[[-0.5, 0.8], [0.5, 0.8]]])
    robotarium = make(
        poses,
        backend_name,
        robot="gternal",
        use_distance_sensors=True,
        obstacles=wall,
        sensor_model="v2",
    )
    motion = robotarium.backend.body_motion()
    true = robotarium._sensors.distance_sensors.true_distances(
        robotarium.backend, motion, robotarium.poses
    )
    robotarium.close()
    # Left sensor of robot 0 at (0.01, 0.06); robot 1's collider centred at (0.01, 0.41).
    assert true[LEFT, 0] == pytest.approx(0.41 - 0.055 - 0.06, abs=1e-6)
    # Robot 1 looks along +y at the wall from its front sensor at y = 0.4 + 0.01 + 0.05.
    assert true[FRONT, 1] == pytest.approx(0.8 - 0.46, abs=1e-9)


def test_v1_readings_are_fractions_of_the_range_and_end_points_are_metres() -> None:
    robotarium = make(np.zeros((3, 1)), use_distance_sensors=True, obstacles=WALL_COLUMNS)
    np.testing.assert_array_equal(robotarium.get_distances(), -np.ones((7, 1)))
    assert np.all(np.isnan(robotarium.transform_distance_readings()))
    run(robotarium, still(1), 40)
    reading = robotarium.get_distances()[FRONT, 0]
    ends = robotarium.transform_distance_readings()
    assert ends.shape == (2, 7)
    np.testing.assert_array_equal(robotarium.distance_end_points, ends)
    if reading >= 0:
        assert reading == pytest.approx(0.6 / 1.2, abs=3 * 0.03 * 0.5 + 1e-9)
        np.testing.assert_allclose(ends[:, FRONT], [0.05 + 1.2 * reading, 0.0], atol=1e-12)
    # Sensors that see nothing read -1 and have no end point.
    assert robotarium.get_distances()[0, 0] == -1.0
    assert np.all(np.isnan(ends[:, 0]))
    # In metres with the unit changed.
    metres = make(
        np.zeros((3, 1)),
        use_distance_sensors=True,
        obstacles=WALL_COLUMNS,
        sensor_model=replace(SENSOR_MODELS["v1"], distance_unit=1.0),
    )
    run(metres, still(1), 40)
    good = metres.get_distances()[FRONT, 0]
    assert good == -1.0 or good == pytest.approx(0.6, abs=3 * 0.03 * 0.6 + 1e-9)


def test_v2_readings_start_nan_and_end_points_come_from_the_pose() -> None:
    poses = np.array([[0.0, 0.0], [0.0, 0.6], [0.0, 0.0]])
    robotarium = make(
        poses, robot="gternal", use_distance_sensors=True, obstacles=WALL_ROWS, sensor_model="v2"
    )
    assert np.all(np.isnan(robotarium.get_distances()))
    assert robotarium.get_distance_endpoints().shape == (2, 7, 2)
    assert np.all(np.isnan(robotarium.get_distance_endpoints()))
    found = False
    for _ in range(20):
        run(robotarium, still(2), 1)
        reading = robotarium.get_distances()[LEFT, 0]
        if reading >= 0:
            ends = robotarium.get_distance_endpoints()
            # Measured from the collider's centre, drawn from the pose (0.01 m behind), as V2.
            np.testing.assert_allclose(ends[:, LEFT, 0], [0.0, 0.06 + reading], atol=1e-12)
            found = True
            break
    assert found
    distances = robotarium.get_distances()
    assert np.all(np.isnan(robotarium.get_distance_endpoints()[:, distances[:, 0] < 0, 0]))


@pytest.mark.parametrize(("model", "initial"), [("v1", -1.0), ("v2", math.nan)])
def test_sensors_off(model: str, initial: float) -> None:
    robotarium = make(TWO, sensor_model=model)
    run(robotarium, still(2), 3)
    np.testing.assert_array_equal(robotarium.get_distances(), np.full((7, 2), initial))
    with pytest.raises(RuntimeError, match="use_distance_sensors=True"):
        robotarium.get_distance_endpoints()
    with pytest.raises(RuntimeError, match="use_distance_sensors=True"):
        robotarium.transform_distance_readings()
    assert not hasattr(robotarium, "distance_end_points")  # as v1.0.0 with the sensors off
    with pytest.raises(TypeError, match="use_distance_sensors"):
        make(np.zeros((3, 1)), use_distance_sensors="yes")


def test_dropout_and_outlier_rates_over_ten_thousand_readings() -> None:
    # Seven robots in a row in a box: every sensor sees a wall or a neighbour in every step.
    row = np.vstack((np.linspace(-0.36, 0.36, 7), np.zeros(7), np.linspace(-3.0, 3.0, 7)))
    robotarium = make(row, use_distance_sensors=True, obstacles=BOX_ROWS, sensor_model="v2")
    truth = robotarium._sensors.distance_sensors.true_distances(
        robotarium.backend, robotarium.backend.body_motion(), robotarium.poses
    )
    assert np.all(np.isfinite(truth))
    readings = []
    for _ in range(205):
        run(robotarium, still(7), 1)
        readings.append(robotarium.get_distances())
    readings = np.array(readings)  # (steps, 7, 7)
    n = readings.size
    assert n >= 10_000
    low, high = binomial_interval(p.DISTANCE_SENSOR_DROPOUT_PROB, n)
    assert low <= np.mean(readings == -1.0) <= high
    # Outliers are uniform over the range; those outside the nominal band are counted.
    band = 5 * p.DISTANCE_SENSOR_ERROR * truth
    outside = (readings >= 0) & (np.abs(readings - truth) > band)
    expected = (1 - 0.035) * 0.014 * np.mean(1 - 2 * band / RANGE)
    low, high = binomial_interval(expected, n)
    assert low <= np.mean(outside) <= high


# -- encoders --------------------------------------------------------------------------------


def test_encoders_count_the_wheel_rotation(backend_name: str) -> None:
    robotarium = make(TWO, backend_name)
    assert robotarium.get_encoders().dtype == np.int32
    np.testing.assert_array_equal(robotarium.get_encoders(), np.zeros((2, 2)))
    steps = 90
    run(robotarium, np.array([[0.1, 0.0], [0.5, 2.0]]), steps)
    counts = robotarium.get_encoders()
    angles = robotarium.backend.wheel_angles()
    robotarium.close()
    expected = angles * p.COUNTS_PER_RADIAN
    # Per step the count's error has variance 0.25^2 max(|c|, 1) + 1/12 (rounding): a walk.
    per_step = np.abs(expected) / steps
    sigma = np.sqrt(steps * (0.0625 * np.maximum(per_step, 1.0) + 1.0 / 12.0))
    assert np.all(np.abs(counts - expected) < 4.0 * sigma)
    # The wheels turned as commanded: robot 0 drives an arc, robot 1 turns on the spot.
    commanded_left = (0.1 - 0.5 * robotarium.base_length * 0.5) / robotarium.wheel_radius
    assert angles[0, 0] == pytest.approx(commanded_left * steps * 0.033, rel=0.03)
    assert angles[0, 1] == pytest.approx(-angles[1, 1], rel=0.02)


@pytest.mark.parametrize("robot", ["gritsbot", "gternal"])
def test_dead_reckoning_from_the_encoders_follows_the_true_pose(robot: str) -> None:
    # Measured (3 seeds, both robots, PyBullet and kinematic): largest position error over
    # 10 s 0.010 m, heading error 0.045 rad; the encoders' random walk dominates.
    start = np.array([[-0.5, 0.5, 0.0], [0.0, 0.3, -0.5], [0.0, 1.0, 2.0]])
    robotarium = make(start, "pybullet", robot=robot, seed=0)
    poses, counts = [robotarium.poses.copy()], [robotarium.get_encoders()]
    ids = np.arange(3)
    for k in range(round(10.0 / 0.033)):
        t = k * 0.033
        robotarium.get_poses()
        robotarium.set_velocities(
            ids,
            np.array(
                [
                    [0.1, 0.15, 0.05],
                    [1.5 * math.sin(t), 2.0 * math.cos(0.7 * t), -1.0 + 0.5 * math.sin(2 * t)],
                ]
            ),
        )
        robotarium.step()
        poses.append(robotarium.poses.copy())
        counts.append(robotarium.get_encoders())
    wheel_radius, base_length = robotarium.wheel_radius, robotarium.base_length
    robotarium.close()
    true = np.array(poses)
    estimate = dead_reckoning(np.array(counts), true[0], wheel_radius, base_length)
    position_error = np.hypot(*(estimate[:, :2] - true[:, :2]).transpose(1, 0, 2))
    heading_error = np.abs(np.angle(np.exp(1j * (estimate[:, 2] - true[:, 2]))))
    assert position_error.max() < 0.02
    assert heading_error.max() < 0.09
    # The path is long enough for the check to mean something: 0.5 m or more each.
    path = np.hypot(*np.diff(true[:, :2], axis=0).transpose(1, 0, 2)).sum(axis=0)
    assert np.all(path > 0.45)


# -- IMU -------------------------------------------------------------------------------------


def test_gyro_z_is_the_yaw_rate_and_accelerometer_sees_the_turn(backend_name: str) -> None:
    robotarium = make(np.array([[0.0], [0.0], [0.7]]), backend_name)
    run(robotarium, np.array([[0.0], [2.0]]), 20)  # spin up
    gyros, accelerations, headings = [], [], [robotarium.poses[2, 0]]
    for _ in range(60):
        run(robotarium, np.array([[0.0], [2.0]]), 1)
        gyros.append(robotarium.get_gyros()[:, 0])
        accelerations.append(robotarium.get_accelerations()[:, 0])
        headings.append(robotarium.poses[2, 0])
    robotarium.close()
    gyros, accelerations = np.array(gyros), np.array(accelerations)
    rate = np.diff(np.unwrap(headings)) / 0.033
    noise = p.GYRO_NOISE_STDS / math.sqrt(len(gyros))
    assert np.mean(gyros[:, 2] - rate) == pytest.approx(0.0, abs=4 * noise[2] + 2e-4)
    assert np.std(gyros[:, 2] - rate) < 2 * p.GYRO_NOISE_STDS[2]
    np.testing.assert_allclose(np.mean(gyros[:, :2], axis=0), 0.0, atol=4 * noise[:2].max() + 1e-3)
    # Turning on the spot at w, the IMU's point accelerates towards the axle: -w^2 r_imu.
    w = np.mean(rate)
    expected = [-(w**2) * p.IMU_ORIENTATION[0], -(w**2) * p.IMU_ORIENTATION[1], -9.81]
    spread = p.ACCELEROMETER_NOISE_STDS / math.sqrt(len(accelerations))
    np.testing.assert_allclose(np.mean(accelerations, axis=0), expected, atol=4 * spread.max())


def test_accelerometer_at_rest_reads_gravity(backend_name: str) -> None:
    robotarium = make(np.array([[0.2], [-0.1], [1.0]]), backend_name)
    run(robotarium, still(1), 10)
    readings = []
    for _ in range(100):
        run(robotarium, still(1), 1)
        readings.append(robotarium.get_accelerations()[:, 0])
    robotarium.close()
    readings = np.array(readings)
    spread = p.ACCELEROMETER_NOISE_STDS / math.sqrt(len(readings))
    np.testing.assert_allclose(readings.mean(axis=0), [0.0, 0.0, -9.81], atol=4 * spread.max())
    np.testing.assert_allclose(readings.std(axis=0), p.ACCELEROMETER_NOISE_STDS, rtol=0.3)


def test_imu_readings_are_zero_before_the_first_step() -> None:
    robotarium = make(TWO)
    for getter in (robotarium.get_accelerations, robotarium.get_gyros):
        np.testing.assert_array_equal(getter(), np.zeros((3, 2)))
    np.testing.assert_array_equal(robotarium.get_orientations(), np.zeros(2))


def test_magnetometer_and_orientation_follow_the_heading() -> None:
    heading = np.array([0.0, 1.0, -2.5, 3.0])
    poses = np.vstack((np.linspace(-0.9, 0.9, 4), np.zeros(4), heading))
    v2 = make(poses, sensor_model="v2")
    fields, orientations = [], []
    for _ in range(200):
        run(v2, still(4), 1)
        fields.append(v2.get_magnetic_fields())
        orientations.append(v2.get_orientations())
    expected = np.vstack(
        (6.0712 * np.cos(heading), -6.0712 * np.sin(heading), np.full(4, -39.8594))
    )
    spread = p.MAGNETOMETER_NOISE_STDS[:, None] / math.sqrt(200)
    assert np.all(np.abs(np.mean(fields, axis=0) - expected) < 4 * spread)
    orientations = np.array(orientations)
    assert np.all((orientations >= 0) & (orientations < 360))
    degrees = np.mod(np.degrees(heading), 360)
    error = np.mod(orientations - degrees + 180, 360) - 180
    np.testing.assert_allclose(error.mean(axis=0), 0.0, atol=4 * 0.31083 / math.sqrt(200))
    np.testing.assert_allclose(error.std(axis=0), 0.31083, rtol=0.2)
    # v1.0.0 computes its magnetometer readings and drops them: zeros.
    v1 = make(poses)
    run(v1, still(4), 3)
    np.testing.assert_array_equal(v1.get_magnetic_fields(), np.zeros((3, 4)))


# -- seeds -----------------------------------------------------------------------------------


def readings_of(seed: int | np.random.Generator, backend: str = "kinematic") -> list[np.ndarray]:
    poses = np.array([[0.0, 0.3], [0.0, 0.1], [0.0, 2.0]])
    robotarium = make(
        poses, backend, seed=seed, use_distance_sensors=True, obstacles=BOX_ROWS, sensor_model="v2"
    )
    run(robotarium, np.array([[0.05, 0.02], [0.3, -0.4]]), 15)
    out = [
        robotarium.get_distances(),
        robotarium.get_distance_endpoints(),
        robotarium.get_encoders(),
        robotarium.get_accelerations(),
        robotarium.get_gyros(),
        robotarium.get_magnetic_fields(),
        robotarium.get_orientations(),
    ]
    robotarium.close()
    return out


def test_same_seed_same_readings(backend_name: str) -> None:
    first, again, other = (
        readings_of(4, backend_name),
        readings_of(4, backend_name),
        readings_of(5, backend_name),
    )
    for a, b in zip(first, again, strict=True):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[3], other[3])
    generator = [readings_of(np.random.default_rng(9))[3], readings_of(np.random.default_rng(9))[3]]
    np.testing.assert_array_equal(*generator)


def test_noise_generator_is_independent_of_the_placement_stream() -> None:
    assert noise_generator(3).random() != np.random.default_rng(3).random()
    assert noise_generator(3).random() == noise_generator(3).random()


# -- obstacles -------------------------------------------------------------------------------


def test_obstacles_block_robots_in_pybullet_and_contacts_are_counted() -> None:
    robotarium = make(
        np.array([[0.0, 0.0], [0.0, 0.3], [0.0, 0.0]]),
        "pybullet",
        obstacles=np.array([[[0.4, 0.4], [-0.1, 0.1]]]),  # v1 layout: in front of robot 0 only
        use_distance_sensors=True,
        solid_obstacles=True,
    )
    run(robotarium, np.array([[0.2, 0.2], [0.0, 0.0]]), 90)
    x, heading = robotarium.poses[0], robotarium.poses[2, 0]
    contacts = robotarium.obstacle_contacts
    sensors, motion = robotarium._sensors.distance_sensors, robotarium.backend.body_motion()
    reading = sensors.true_distances(robotarium.backend, motion, robotarium.poses)[FRONT, 0]
    origin = sensors.rays(motion, robotarium.poses)[0][FRONT]
    robotarium.close()
    # Robot 0 stops with its body against the wall's face; robot 1 drives past its end.
    assert x[0] == pytest.approx(0.4 - OBSTACLE_THICKNESS / 2 - 0.055, abs=3e-3)
    assert x[1] > 0.5
    assert contacts[0] >= 30 and contacts[1] == 0
    # And its front sensor, a few mm from the wall's face, reads the segment itself.
    assert reading == pytest.approx((0.4 - origin[0]) / math.cos(heading), abs=1e-9)
    assert reading > OBSTACLE_THICKNESS / 2


@pytest.mark.parametrize("solid", [False, True])
def test_robots_pass_obstacles_by_default_as_in_the_reference(
    backend_name: str, solid: bool
) -> None:
    # The reference's obstacles are for the sensors only; V2's sensor example even starts its
    # robot outside its walls. Kinematic robots pass them always (no contact there).
    robotarium = make(
        np.zeros((3, 1)),
        backend_name,
        obstacles=np.array([[[0.4, 0.4], [-0.1, 0.1]]]),
        use_distance_sensors=True,
        solid_obstacles=solid,
    )
    run(robotarium, np.array([[0.2], [0.0]]), 20)
    seen = robotarium._sensors.distance_sensors.true_distances(
        robotarium.backend, robotarium.backend.body_motion(), robotarium.poses
    )[FRONT, 0]
    assert seen == pytest.approx(0.4 - robotarium.poses[0, 0] - 0.05, abs=2e-3)
    run(robotarium, np.array([[0.2], [0.0]]), 70)
    passes = not solid or backend_name == "kinematic"
    assert (robotarium.poses[0, 0] > 0.55) == passes
    # Counted while its disc overlapped the segment: from x = 0.345 to 0.455, about 17 steps.
    if passes:
        assert 14 <= robotarium.obstacle_contacts[0] <= 19
    robotarium.close()


def test_pybullet_backend_obstacles_seen_by_rays() -> None:
    backend = PyBulletBackend(np.zeros((3, 1)))
    try:
        backend.add_obstacles(np.array([[[0.6, -0.5], [0.6, 0.5]], [[1.0, 1.0], [1.0, 1.0]]]))
        origins = np.array([[0.1, 0.0, 0.035], [0.1, 0.0, 0.035], [0.1, 0.0, 0.035]])
        angle = math.radians(30)
        directions = np.array([[1.0, 0.0, 0.0], [math.cos(angle), math.sin(angle), 0], [-1, 0, 0]])
        hits = backend.cast_rays(origins, directions, 1.2, np.zeros(3, dtype=np.int64))
    finally:
        backend.close()
    # Straight on and at 30 degrees the reading is the segment's, not the face's.
    np.testing.assert_allclose(hits.distance[:2], [0.5, 0.5 / math.cos(angle)], atol=1e-9)
    np.testing.assert_array_equal(hits.obstacle, [0, 0, -1])
    np.testing.assert_array_equal(hits.robot, [-1, -1, -1])
    assert np.isinf(hits.distance[2])  # behind, through its own body: nothing


def test_v1_attributes_and_obstacles_attribute() -> None:
    robotarium = make(np.zeros((3, 1)), obstacles=WALL_COLUMNS)
    assert robotarium.encoder_counts_per_revolution == 28.0
    assert robotarium.motor_gear_ratio == 100.37
    assert robotarium.encoder_noise_std == 0.25
    assert robotarium.distance_sensor_range == 1.2
    assert robotarium.distance_sensors_enabled is False
    assert robotarium.imu_orientation.shape == (3, 1)
    assert robotarium.obstacles is WALL_COLUMNS


def test_figure_draws_obstacles_as_grey_lines() -> None:
    matplotlib.use("Agg")
    robotarium = Robotarium(
        1,
        show_figure=True,
        sim_in_real_time=False,
        initial_conditions=np.zeros((3, 1)),
        backend="kinematic",
        obstacles=np.concatenate((WALL_COLUMNS, BOX_ROWS.transpose(0, 2, 1))),
    )
    lines = [line for line in robotarium.axes.lines if line.get_linewidth() == 4]
    robotarium.close()
    assert len(lines) == 5
    np.testing.assert_allclose(lines[0].get_xydata(), WALL_ROWS[0])
    assert matplotlib.colors.to_hex(lines[0].get_color()) == "#808080"


def test_sensor_model_object_is_accepted() -> None:
    model = SensorModel(
        name="mine",
        obstacle_layout="rows",
        distance_mixture="two_draws",
        distance_unit=1.0,
        initial_distance=-1.0,
        endpoints_from_pose=False,
        magnetometer=True,
    )
    robotarium = make(np.zeros((3, 1)), sensor_model=model, use_distance_sensors=True)
    np.testing.assert_array_equal(robotarium.get_distances(), -np.ones((7, 1)))


# -- the V2 utility functions ------------------------------------------------------------------


def test_simulate_distance_sensors_geometry_and_noise() -> None:
    poses = np.array([[0.0, 0.0], [0.0, 0.6], [0.0, 0.0]])
    o = p.DISTANCE_SENSORS_ORIENTATION
    exact = simulate_distance_sensors(poses, WALL_ROWS, o, 0.11, 0.01, 1.2, 0.0, 0.0, 0.0)
    assert exact.shape == (7, 2)
    # Robot 0: the wall at 0.65 - 0.06 ahead; robot 1 to its left at 0.6 - 0.055 - 0.06.
    assert exact[FRONT, 0] == pytest.approx(0.59)
    assert exact[LEFT, 0] == pytest.approx(0.485)
    assert exact[0, 0] == -1.0
    without = simulate_distance_sensors_without_robots(poses, WALL_ROWS, o, 1.2, 0.0, 0.0, 0.0)
    assert without[FRONT, 0] == pytest.approx(0.6)  # no collider offset here, as V2
    assert without[LEFT, 0] == -1.0
    assert np.all(simulate_distance_sensors_without_robots(poses, None, o, 1.2, 0, 0, 0) == -1)
    noisy = [
        simulate_distance_sensors(poses, WALL_ROWS, o, 0.11, 0.01, 1.2, 0.03, 0.035, 0.014, rng=7)
        for _ in range(2)
    ]
    np.testing.assert_array_equal(noisy[0], noisy[1])
    with pytest.raises(ValueError, match="poses"):
        simulate_distance_sensors(poses[:2], None, o, 0.11, 0.01, 1.2, 0.03, 0.035, 0.014)
    with pytest.raises(ValueError, match="obstacles"):
        simulate_distance_sensors(poses, np.zeros((2, 2)), o, 0.11, 0.01, 1.2, 0.03, 0.035, 0.014)


def test_simulate_distance_sensors_draws_in_the_reference_order() -> None:
    # One robot, its front sensor 0.6 m from a wall: with numpy's global state the function
    # draws rand (dropout), rand (outlier), randn (error) for that reading only.
    poses = np.zeros((3, 1))
    o = p.DISTANCE_SENSORS_ORIENTATION
    for seed in range(20):
        np.random.seed(seed)
        dropout, outlier, z = np.random.rand(), np.random.rand(), np.random.randn()
        if dropout < 0.035:
            expected = -1.0
        elif outlier < 0.014:
            np.random.seed(seed)
            np.random.rand(2)
            expected = np.random.uniform(0.0, 1.2)
        else:
            expected = 0.6 + 0.03 * 0.6 * z
        np.random.seed(seed)
        readings = simulate_distance_sensors_without_robots(
            poses, WALL_ROWS, o, 1.2, 0.03, 0.035, 0.014
        )
        assert readings[FRONT, 0] == pytest.approx(expected, abs=1e-15)
        assert np.all(np.delete(readings[:, 0], FRONT) == -1.0)
    # A RandomState and a Generator are accepted and leave the global state alone.
    np.random.seed(1)
    before = np.random.get_state()[1].copy()
    simulate_distance_sensors(poses, WALL_ROWS, o, 0.11, 0.01, 1.2, 0.03, 0.035, 0.014, rng=3)
    state = np.random.RandomState(2)
    simulate_distance_sensors(poses, WALL_ROWS, o, 0.11, 0.01, 1.2, 0.03, 0.035, 0.014, rng=state)
    np.testing.assert_array_equal(np.random.get_state()[1], before)


def test_v2_utilities_reexport() -> None:
    from robotarium_sim.v2.utilities import sensors as v2_sensors

    assert v2_sensors.simulate_distance_sensors is simulate_distance_sensors
    assert (
        v2_sensors.simulate_distance_sensors_without_robots
        is simulate_distance_sensors_without_robots
    )
