"""Single-integrator <-> unicycle mappings: formulas, round trips, limits, backwards motion."""

from __future__ import annotations

import numpy as np
import pytest

from robotarium_sim.utilities.transformations import (
    create_si_to_uni_dynamics,
    create_si_to_uni_dynamics_with_backwards_motion,
    create_si_to_uni_mapping,
    create_uni_to_si_dynamics,
)


def random_poses(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.vstack((rng.uniform(-1.5, 1.5, (2, n)), rng.uniform(-np.pi, np.pi, n)))


def test_round_trip_on_the_projected_point() -> None:
    rng = np.random.default_rng(0)
    poses = random_poses(rng, 200)
    dxi = rng.uniform(-0.1, 0.1, (2, 200))  # |w| <= 0.14 / 0.05 < pi: the clip never acts
    si_to_uni, _ = create_si_to_uni_mapping(projection_distance=0.05)
    uni_to_si = create_uni_to_si_dynamics(projection_distance=0.05)
    dxu = si_to_uni(dxi, poses)
    assert np.max(np.abs(dxu[1])) < np.pi
    np.testing.assert_allclose(uni_to_si(dxu, poses), dxi, rtol=0, atol=1e-15)
    np.testing.assert_allclose(si_to_uni(uni_to_si(dxu, poses), poses), dxu, rtol=0, atol=1e-13)


def test_projected_point_is_projection_distance_ahead() -> None:
    rng = np.random.default_rng(1)
    poses = random_poses(rng, 50)
    _, uni_to_si_states = create_si_to_uni_mapping(projection_distance=0.07)
    offset = uni_to_si_states(poses) - poses[:2]
    np.testing.assert_allclose(np.hypot(*offset), 0.07, rtol=1e-12)
    np.testing.assert_allclose(np.arctan2(offset[1], offset[0]), poses[2], atol=1e-12)


def test_unicycle_point_velocity_formula() -> None:
    poses = np.array([[0.0], [0.0], [np.pi / 2]])
    dxi = create_uni_to_si_dynamics(projection_distance=0.05)(np.array([[0.1], [2.0]]), poses)
    # Facing +y: v moves the point along +y, w swings it towards -x.
    np.testing.assert_allclose(dxi[:, 0], [-0.1, 0.1], atol=1e-15)


def test_heading_mapping_matches_the_reference_formula() -> None:
    poses = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, np.pi / 2]])
    dxu = create_si_to_uni_dynamics()(np.array([[0.1, 0.0], [0.1, 0.2]]), poses)
    # Robot 0: 45 degrees off -> w = pi * (pi/4) / (pi/2) = pi/2; robot 1: aligned.
    np.testing.assert_allclose(dxu, [[0.1, 0.2], [np.pi / 2, 0.0]], atol=1e-15)
    doubled = create_si_to_uni_dynamics(linear_velocity_gain=2)(
        np.array([[0.1], [0.0]]), poses[:, :1]
    )
    np.testing.assert_allclose(doubled[:, 0], [0.2, 0.0])


@pytest.mark.parametrize(
    "make",
    [
        lambda: create_si_to_uni_dynamics(angular_velocity_limit=1.0, clip_angular_velocity=True),
        lambda: create_si_to_uni_dynamics_with_backwards_motion(
            angular_velocity_limit=1.0, clip_angular_velocity=True
        ),
        lambda: create_si_to_uni_dynamics_with_backwards_motion(
            angular_velocity_limit=1.0, reverse=True
        ),
        lambda: create_si_to_uni_mapping(angular_velocity_limit=1.0)[0],
    ],
    ids=["heading-clipped", "backwards-clipped", "reversing", "projected"],
)
def test_angular_limit_is_respected(make) -> None:
    rng = np.random.default_rng(2)
    poses = random_poses(rng, 500)
    dxu = make()(rng.uniform(-0.3, 0.3, (2, 500)), poses)
    assert np.max(np.abs(dxu[1])) <= 1.0
    assert np.max(np.abs(dxu[1])) >= 0.99  # the limit is reached, so it was really enforced


def test_heading_mapping_is_unclipped_by_default_as_the_reference() -> None:
    poses = np.array([[0.0], [0.0], [0.0]])
    dxi = np.array([[-0.1], [0.001]])  # target behind, a little to the left
    dxu = create_si_to_uni_dynamics()(dxi, poses)
    assert dxu[0, 0] == pytest.approx(-0.1)
    # The reference's limit * atan2(0.001, -0.1) / (pi / 2): almost 2 pi.
    assert dxu[1, 0] == pytest.approx(np.pi * np.arctan2(0.001, -0.1) / (np.pi / 2), rel=1e-15)
    assert dxu[1, 0] > 6.2
    clipped = create_si_to_uni_dynamics(clip_angular_velocity=True)(dxi, poses)
    assert clipped[1, 0] == pytest.approx(np.pi)


def test_classic_backwards_mapping_is_the_forward_mapping() -> None:
    # The classic and v1.0.0 reference compute the forward mapping under this name.
    rng = np.random.default_rng(3)
    poses = random_poses(rng, 300)
    dxi = rng.uniform(-0.2, 0.2, (2, 300))
    backwards = create_si_to_uni_dynamics_with_backwards_motion(0.7, 2.0)(dxi, poses)
    forwards = create_si_to_uni_dynamics(0.7, 2.0)(dxi, poses)
    np.testing.assert_array_equal(backwards, forwards)
    assert np.any(backwards[0] < 0) and np.max(np.abs(backwards[1])) > 2.0


def test_reversing_mapping_reverses_for_a_target_behind() -> None:
    poses = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    dxi = np.array([[-0.1, 0.1], [0.02, 0.02]])  # robot 0: behind and a bit left; 1: ahead
    backwards = create_si_to_uni_dynamics_with_backwards_motion(reverse=True)(dxi, poses)
    forwards = create_si_to_uni_dynamics()(dxi, poses)
    assert backwards[0, 0] == pytest.approx(-0.1)
    # The back (heading pi) must swing clockwise towards the target at pi - 0.197 rad.
    assert backwards[1, 0] == pytest.approx(np.pi * np.arctan2(-0.02, 0.1) / (np.pi / 2))
    assert backwards[1, 0] < 0
    np.testing.assert_allclose(backwards[:, 1], forwards[:, 1])  # ahead: the same as forwards


def test_reversing_mapping_reaches_a_goal_behind_without_turning_around() -> None:
    si_to_uni = create_si_to_uni_dynamics_with_backwards_motion(reverse=True)
    pose = np.array([[0.0], [0.0], [0.0]])
    goal = np.array([[-0.5], [0.1]])
    for _ in range(600):
        dxu = si_to_uni(np.clip(goal - pose[:2], -0.1, 0.1), pose)
        theta = pose[2, 0]
        pose = pose + 0.033 * np.array(
            [[dxu[0, 0] * np.cos(theta)], [dxu[0, 0] * np.sin(theta)], [dxu[1, 0]]]
        )
        assert dxu[0, 0] <= 1e-12  # never drives forwards
    assert np.hypot(*(pose[:2, 0] - goal[:, 0])) < 0.02
    assert abs(pose[2, 0]) < np.pi / 2  # it backed in instead of turning around


def test_inputs_are_validated_and_not_modified() -> None:
    si_to_uni, uni_to_si_states = create_si_to_uni_mapping()
    with pytest.raises(ValueError, match=r"poses must have shape \(3, 2\); got \(2, 2\)"):
        si_to_uni(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"^dxi contains NaN/inf"):
        si_to_uni(np.array([[np.nan], [0.0]]), np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"^poses contains NaN/inf"):
        uni_to_si_states(np.array([[0.0], [np.inf], [0.0]]))
    with pytest.raises(ValueError, match=r"^dxu must have shape \(2, N\)"):
        create_uni_to_si_dynamics()(np.zeros(2), np.zeros((3, 1)))
    with pytest.raises(ValueError, match="projection_distance must be finite and positive"):
        create_si_to_uni_mapping(projection_distance=0)
    with pytest.raises(ValueError, match="linear_velocity_gain must be finite and positive"):
        create_si_to_uni_dynamics(linear_velocity_gain=-1)
    dxi = np.array([[0.3], [0.4]])
    poses = np.array([[0], [0], [1]])  # integer poses work too
    si_to_uni(dxi, poses)
    np.testing.assert_array_equal(dxi, [[0.3], [0.4]])
