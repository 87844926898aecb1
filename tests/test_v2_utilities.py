"""V2.0.0's rps.utilities (misc, controllers, transformations, graph) and v1.0.0's additions.

Numbers are hand-computed from the reference's definitions; tests/test_reference_compat.py
(slow) compares against the reference modules themselves when they are unpacked.
"""

# The reference draws from numpy's legacy global state and so do our rps helpers by default:
# these tests seed and read that state on purpose.
# ruff: noqa: NPY002

from __future__ import annotations

import inspect
import math
import random
import re

import matplotlib
import numpy as np
import pytest

matplotlib.use("Agg")

from matplotlib.figure import Figure

from robotarium_sim.utilities import controllers as classic_controllers
from robotarium_sim.utilities import misc as classic_misc
from robotarium_sim.utilities import transformations as classic_transformations
from robotarium_sim.utilities.uni_ekf import UnicycleEKF
from robotarium_sim.v2.utilities import controllers, graph, misc, transformations

#: The reference V2.0.0 modules' public functions (b23069e).
V2_NAMES = {
    "misc": {
        "determine_font_size",
        "generate_initial_poses",
        "generate_random_poses",
        "generate_random_positions",
        "create_at_pose",
        "create_at_position",
        "rotation_matrix",
        "unique_filename",
    },
    "controllers": {
        "create_si_position_controller",
        "create_uni_position_controller",
        "create_pose_controller_clf",
        "create_pose_controller_hybrid",
        "create_pose_parking_controller_clf",
        "create_pose_parking_controller_hybrid",
    },
    "transformations": {
        "create_si_to_uni_dynamics",
        "create_si_to_uni_dynamics_with_backwards_motion",
        "create_si_to_uni_mapping",
        "create_uni_to_si_mapping",
    },
    "graph": {
        "completeGL",
        "cycleGL",
        "lineGL",
        "random_connectedGL",
        "randomGL",
        "delta_disk_neighbors",
        "topological_neighbors",
    },
}
V2_MODULES = {
    "misc": misc,
    "controllers": controllers,
    "transformations": transformations,
    "graph": graph,
}


def wrap(angle: np.ndarray) -> np.ndarray:
    return np.arctan2(np.sin(angle), np.cos(angle))


# ------------------------------------------------------------------ module surfaces


@pytest.mark.parametrize("name", sorted(V2_NAMES))
def test_v2_modules_expose_exactly_the_reference_functions(name: str) -> None:
    module = V2_MODULES[name]
    functions = {n for n in module.__all__ if inspect.isfunction(getattr(module, n))}
    # Controllers re-export the transformations, as the reference's star import does.
    expected = V2_NAMES[name] | (V2_NAMES["transformations"] if name == "controllers" else set())
    assert functions == expected
    assert "np" in module.__all__


def test_star_imports_give_what_scripts_use() -> None:
    classic: dict[str, object] = {}
    exec("from robotarium_sim.utilities.misc import *", classic)
    assert classic["plt"].__name__ == "matplotlib.pyplot"  # si_go_to_point_gt uses it
    assert classic["np"] is np
    v2: dict[str, object] = {}
    exec("from robotarium_sim.v2.utilities.misc import *", v2)
    assert v2["np"] is np and v2["random"] is random
    assert "plt" not in v2  # the V2.0.0 module does not import pyplot
    both: dict[str, object] = {}
    exec("from robotarium_sim.v2.utilities.controllers import *", both)
    assert both["create_si_to_uni_mapping"] is transformations.create_si_to_uni_mapping
    exec("from robotarium_sim.utilities.controllers import *", classic)
    assert classic["create_si_to_uni_mapping"] is classic_transformations.create_si_to_uni_mapping


# ------------------------------------------------------------------ misc


def test_at_pose_boundaries_and_return_form() -> None:
    check = misc.create_at_pose()  # 0.05 m, 0.2 rad, both inclusive
    goals = np.zeros((3, 5))
    states = np.array(
        [
            [0.0, 0.0499, 0.0501, 0.0, 0.0],
            [0.0, 0.0, 0.0, 0.0, 0.0],
            [2 * np.pi + 0.1, 0.0, 0.0, 0.1999, -0.2001],
        ]
    )
    done, idxs = check(states, goals)
    assert done is False
    assert idxs.dtype == bool and idxs.shape == (5,)
    np.testing.assert_array_equal(idxs, [True, True, False, True, False])
    done, idxs = check(states[:, [0, 1, 3]], goals[:, :3])
    assert done is True and idxs.all()
    # The boundary itself counts (1/16 m: an exactly representable distance).
    at_sixteenth = misc.create_at_pose(position_error=0.0625)
    assert at_sixteenth(np.array([[0.0625], [0], [0]]), goals[:, :1])[0] is True
    assert at_sixteenth(np.array([[0.0625 + 1e-12], [0], [0]]), goals[:, :1])[0] is False
    with pytest.raises(ValueError, match="poses"):
        check(states, np.zeros((2, 5)))


def test_at_position_uses_the_first_two_rows() -> None:
    check = misc.create_at_position()  # 0.05 m
    points = np.array([[1.0, 1.0], [0.0, 0.0]])
    states = np.array([[1.03, 1.0], [0.039, 0.0501], [3.0, 0.0]])
    assert check(states, points) == (False, pytest.approx(np.array([True, False])))
    done, idxs = check(states[:2, :1], points[:, :1])
    assert done is True and idxs.tolist() == [True]
    assert misc.create_at_position(0.06)(states, points)[0] is True


def test_random_poses_spacing_extent_and_headings() -> None:
    poses = misc.generate_random_poses(12, spacing=0.5, width=3.0, height=1.8, rng=3)
    assert poses.shape == (3, 12)
    gaps = np.linalg.norm(poses[:2, :, None] - poses[:2, None, :], axis=0)
    assert gaps[~np.eye(12, dtype=bool)].min() >= 0.5
    assert np.abs(poses[0]).max() <= 1.5 and np.abs(poses[1]).max() <= 0.9
    assert poses[2].min() >= -np.pi and poses[2].max() < np.pi


def test_random_poses_draw_from_numpy_global_state_in_the_reference_order() -> None:
    np.random.seed(42)
    poses = misc.generate_random_poses(4, spacing=0.5, width=3.0, height=1.8)
    np.random.seed(42)
    first = np.random.rand(2)  # the first candidate is always kept: x draw, then y draw
    np.testing.assert_allclose(poses[:2, 0], [(first[0] - 0.5) * 3.0, (first[1] - 0.5) * 1.8])
    # The headings are the last N draws, after every candidate.
    np.random.seed(42)
    stream = np.random.rand(2000)
    headings = stream * 2 * np.pi - np.pi
    tail = np.flatnonzero(np.isclose(headings, poses[2, 0]))
    assert tail.size == 1
    np.testing.assert_allclose(headings[tail[0] : tail[0] + 4], poses[2])
    np.random.seed(42)
    np.testing.assert_array_equal(misc.generate_random_poses(4), poses)


def test_random_poses_rng_keyword_is_seedable_and_leaves_the_global_state() -> None:
    np.random.seed(0)
    before = np.random.get_state()[1].copy()
    a = misc.generate_random_poses(6, rng=7)
    b = misc.generate_random_poses(6, rng=np.random.default_rng(7))
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.random.get_state()[1], before)
    positions = misc.generate_random_positions(6, rng=7)
    np.testing.assert_array_equal(positions, a[:2])


def test_random_poses_errors() -> None:
    with pytest.raises(ValueError, match=r"N=13 .* \(at most about 12\)"):
        misc.generate_random_poses(13, spacing=0.5, width=2.0, height=1.5)
    with pytest.raises(RuntimeError, match="after 20 attempts"):
        misc.generate_random_positions(
            12, spacing=0.5, width=2.0, height=1.5, rng=0, max_attempts=20
        )
    with pytest.raises(ValueError, match="N must be positive"):
        misc.generate_random_poses(0)
    with pytest.raises(TypeError, match="N must be an integer"):
        misc.generate_random_poses(2.0)


def test_initial_poses_are_charger_slots_sampled_with_python_random() -> None:
    random.seed(5)
    poses = misc.generate_initial_poses(6, width=3.0, height=1.0)
    random.seed(5)
    slots = random.sample(range(22), 6)
    xs = np.linspace(-1.5, 1.5, 11)
    np.testing.assert_allclose(poses[0], xs[np.array(slots) // 2])
    np.testing.assert_allclose(poses[1], np.where(np.array(slots) % 2 == 0, -0.5, 0.5))
    np.testing.assert_allclose(poses[2], np.where(poses[1] < 0, np.pi / 2, -np.pi / 2))
    assert misc.generate_initial_poses(22, rng=1).shape == (3, 22)
    with pytest.raises(ValueError, match="at most 22"):
        misc.generate_initial_poses(23)


def test_rotation_matrix_layouts_per_release() -> None:
    angles = np.array([0.3, -2.0])
    v2 = misc.rotation_matrix(angles)
    v1 = classic_misc.rotation_matrix(angles)
    assert v2.shape == (3, 3, 2) and v1.shape == (2, 3, 3)
    np.testing.assert_allclose(v2[:, :, 1] @ [1.0, 0.0, 0.0], [np.cos(-2.0), np.sin(-2.0), 0])
    np.testing.assert_array_equal(np.moveaxis(v2, -1, 0), v1)
    assert misc.rotation_matrix(0.5).shape == (3, 3, 1)
    np.testing.assert_allclose(v1[0] @ v1[0].T, np.eye(3), atol=1e-15)


def test_unique_filename() -> None:
    name = misc.unique_filename("run")
    assert re.fullmatch(r"run_\d{4}_\d{2}_\d{2}_\d{2}_\d{2}_\d{2}\.npy", name)


class _V2Instance:
    BOUNDARIES = (-1.6, 1.6, -1.0, 1.0)

    def __init__(self) -> None:
        self._fig = Figure(figsize=(8, 5), dpi=100)
        self._axes_handle = self._fig.add_subplot()


class _ClassicInstance:
    def __init__(self) -> None:
        self.figure = Figure(figsize=(8, 5), dpi=100)
        self.axes = self.figure.add_subplot()
        self.boundaries = [-1.6, -1, 3.2, 2]


def test_determine_font_size_v2_rule_on_both_attribute_sets() -> None:
    # 5 in * 100 dpi = 500 px of figure height; 0.1 m of a 2 m arena -> 25.
    assert misc.determine_font_size(_V2Instance(), 0.1) == pytest.approx(25.0)
    assert misc.determine_font_size(_ClassicInstance(), 0.1) == pytest.approx(25.0)
    # The classic function reads V2's _axes_handle too.
    assert classic_misc.determine_font_size(_V2Instance(), 0.1) > 0
    with pytest.raises(ValueError, match="figure"):
        misc.determine_font_size(object(), 0.1)


def test_global_distance_points() -> None:
    poses = np.array([[1.0, 0.0], [0.0, 0.0], [np.pi / 2, 0.0]])
    readings = np.full((7, 2), -1.0)
    readings[3, 0] = 0.5  # front sensor at (0.05, 0) heading 0 in the robot frame
    readings[1, 1] = 0.2  # left sensor at (0, 0.06) heading pi/2
    points = classic_misc.calculate_global_distance_points(object(), poses, readings)
    assert points.shape == (2, 7, 2)
    np.testing.assert_allclose(points[:, 3, 0], [1.0, 0.55], atol=1e-15)
    np.testing.assert_allclose(points[:, 1, 1], [0.0, 0.26], atol=1e-15)
    assert np.isnan(points[:, 0, 0]).all()


# ------------------------------------------------------------------ controllers


def test_si_position_controller_defaults_per_release() -> None:
    x = np.zeros((2, 2))
    goal = np.array([[0.1, 3.0], [0.0, 4.0]])
    v2 = controllers.create_si_position_controller()(x, goal)
    classic = classic_controllers.create_si_position_controller()(x, goal)
    np.testing.assert_allclose(v2, [[0.08, 0.09], [0.0, 0.12]])  # gains 0.8, cap 0.15
    np.testing.assert_allclose(classic, [[0.1, 0.09], [0.0, 0.12]])  # gains 1


def test_uni_position_controller_hand_computed() -> None:
    ctrl = controllers.create_uni_position_controller()  # 0.8, 0.8, 0.15, d = 0.03
    states = np.zeros((3, 2))
    goals = np.array([[1.0, 0.0], [0.0, 1.0]])
    dxu = ctrl(states, goals)
    # Robot 1: the point (0.03, 0) wants 0.8 (-0.03, 1), capped to 0.15 m/s.
    dxi = 0.8 * np.array([-0.03, 1.0])
    dxi *= 0.15 / np.linalg.norm(dxi)
    np.testing.assert_allclose(dxu[:, 0], [0.15, 0.0])
    np.testing.assert_allclose(dxu[:, 1], [dxi[0], dxi[1] / 0.03])  # w ~ 5 rad/s: no clip
    assert dxu[1, 1] > np.pi


def test_pose_clf_scales_to_the_wheel_limit_and_handles_alpha_zero() -> None:
    ctrl = controllers.create_pose_controller_clf()  # wheel limit 10 rad/s, r 0.016, L 0.105
    states = np.zeros((3, 2))
    goals = np.array([[0.05, 2.0], [0.0, 0.5], [0.0, 0.3]])
    dxu = ctrl(states, goals)
    assert np.all(np.isfinite(dxu))
    # Robot 0: goal straight ahead with the same heading: alpha = theta = 0, v = e.
    np.testing.assert_allclose(dxu[:, 0], [0.05, 0.0])
    # Robot 1 is far: its faster wheel is scaled to exactly 10 rad/s.
    wheels = np.abs(dxu[0, 1] / 0.016) + np.abs(0.105 * dxu[1, 1] / 0.032)
    assert wheels == pytest.approx(10.0)
    unscaled = controllers.create_pose_controller_clf(wheel_velocity_limit=1e9)(states, goals)
    assert dxu[1, 1] / dxu[0, 1] == pytest.approx(unscaled[1, 1] / unscaled[0, 1])


def test_pose_hybrid_hand_computed() -> None:
    ctrl = controllers.create_pose_controller_hybrid()  # 0.8, pi, 0.15, 0.03, 0.01, 0.05
    states = np.zeros((3, 4))
    goals = np.array([[1.0, 0.1, 0.005, 0.0], [0.0, 0.1, 0.0, 0.0], [0.0, 0.0, 1.0, 0.04]])
    dxu = ctrl(states, goals)
    # 0: capped (0.15, 0), v = 0.8 * 0.15. 1: 45 degrees off: V2 measures the angle without
    # the gain, w = pi * (pi / 4) / (pi / 2). 2: 0.005 m (< 0.03 - 0.01) and 1 rad off: turn
    # at 2 rad/s. 3: on the goal, 0.04 rad off (< 0.05): stop.
    np.testing.assert_allclose(
        dxu, [[0.12, 0.08, 0.0, 0.0], [0.0, np.pi / 2, 2.0, 0.0]], atol=1e-15
    )
    classic = classic_controllers.create_hybrid_unicycle_pose_controller(linear_velocity_gain=0.8)
    assert classic(states[:, 1:2], goals[:, 1:2])[1, 0] == pytest.approx(
        np.pi * np.arctan2(0.1, 0.08) / (np.pi / 2)
    )


def test_pose_hybrid_remembers_the_phase_between_calls() -> None:
    ctrl = controllers.create_pose_controller_hybrid()
    goal = np.array([[0.0], [0.0], [1.0]])
    # 0.01 m off with 1 rad to turn: rotates, and the phase leaves "approach" (0.01 <= 0.03).
    np.testing.assert_allclose(ctrl(np.array([[0.01], [0], [0]]), goal)[:, 0], [0.0, 2.0])
    # Pushed to 0.025 m (> 0.02, but <= 0.03): keeps rotating instead of approaching again.
    np.testing.assert_allclose(ctrl(np.array([[0.025], [0], [0]]), goal)[:, 0], [0.0, 2.0])
    # Another number of robots resets the phases: this call approaches.
    two = ctrl(np.array([[0.025, 1.0], [0, 0], [0, 0]]), np.hstack((goal, goal)))
    assert two[0, 0] < 0
    # A fresh controller approaches from 0.025 m.
    assert (
        controllers.create_pose_controller_hybrid()(np.array([[0.025], [0], [0]]), goal)[0, 0] < 0
    )


def test_pose_hybrid_with_an_explicit_phase() -> None:
    ctrl = controllers.create_pose_controller_hybrid()
    goal = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 1.0]])
    states = np.array([[0.01, 0.04], [0.0, 0.0], [0.0, 0.0]])
    flags = np.array([1.0, 0.0])
    dxu, returned = ctrl(states, goal, flags)
    assert returned is flags
    # Robot 0 (approach, 0.01 m): rotates and its flag drops; robot 1 (rotate, 0.04 > 0.03 m):
    # rotates and its flag is raised again.
    np.testing.assert_allclose(dxu, [[0.0, 0.0], [2.0, 2.0]])
    np.testing.assert_array_equal(flags, [0.0, 1.0])
    as_list = [1, 0]
    assert ctrl(states, goal, as_list)[1] == [0, 1]
    with pytest.raises(ValueError, match="in_approach_state"):
        ctrl(states, goal, np.ones(3))


def test_parking_controllers_stop_strictly_inside_the_tolerances() -> None:
    goals = np.zeros((3, 3))
    states = np.array([[0.045, 0.05, 0.3], [0.0, 0.0, 0.0], [0.1, 0.1, 0.0]])
    for make, inner in (
        (controllers.create_pose_parking_controller_clf, controllers.create_pose_controller_clf),
        (
            controllers.create_pose_parking_controller_hybrid,
            lambda: controllers.create_pose_controller_hybrid(0.8, np.pi, 0.15, 0.05, 0.01, 0.2),
        ),
    ):
        parked = make()(states, goals)
        free = inner()(states, goals)
        np.testing.assert_array_equal(parked[:, 0], [0.0, 0.0])  # 0.045 m, 0.1 rad: parked
        np.testing.assert_allclose(parked[:, 1:], free[:, 1:])  # 0.05 m is not < 0.05
        assert np.any(free[:, 0] != 0)


# ------------------------------------------------------------------ transformations


def _v2_backwards_by_definition(dxi: np.ndarray, poses: np.ndarray, k: float, lim: float):
    """V2.0.0's rule, column by column as its source states it."""
    out = np.zeros_like(dxi)
    for i in range(dxi.shape[1]):
        angle = wrap(np.arctan2(dxi[1, i], dxi[0, i]) - poses[2, i])
        forward = -np.pi / 2 < angle < np.pi / 2
        h = poses[2, i] if forward else wrap(poses[2, i] + np.pi)
        v = k * (np.cos(h) * dxi[0, i] + np.sin(h) * dxi[1, i])
        out[1, i] = (
            lim * np.arctan2(-np.sin(h) * dxi[0, i] + np.cos(h) * dxi[1, i], v) / (np.pi / 2)
        )
        out[0, i] = v if forward else -v
    return out


def test_v2_backwards_mapping_against_the_reference_formula() -> None:
    rng = np.random.default_rng(4)
    poses = np.vstack((rng.uniform(-1, 1, (2, 400)), rng.uniform(-np.pi, np.pi, 400)))
    dxi = rng.uniform(-0.2, 0.2, (2, 400))
    dxu = transformations.create_si_to_uni_dynamics_with_backwards_motion(0.7, 2.5)(dxi, poses)
    np.testing.assert_allclose(dxu, _v2_backwards_by_definition(dxi, poses, 0.7, 2.5), atol=1e-14)
    assert np.sum(dxu[0] < 0) > 100 and np.abs(dxu[1]).max() <= 2.5
    # Exactly 90 degrees off counts as "behind", as in V2.0.0: the back turns, w = -limit.
    edge = transformations.create_si_to_uni_dynamics_with_backwards_motion()(
        np.array([[0.0], [0.1]]), np.zeros((3, 1))
    )
    assert edge[1, 0] == pytest.approx(-np.pi) and abs(edge[0, 0]) < 1e-15


def test_v2_heading_mapping_measures_the_angle_without_the_gain() -> None:
    poses = np.zeros((3, 1))
    dxi = np.array([[0.1], [0.1]])
    v2 = transformations.create_si_to_uni_dynamics(0.5)(dxi, poses)
    classic = classic_transformations.create_si_to_uni_dynamics(0.5)(dxi, poses)
    np.testing.assert_allclose(v2[:, 0], [0.05, np.pi / 2])
    np.testing.assert_allclose(classic[:, 0], [0.05, np.pi * np.arctan2(0.1, 0.05) / (np.pi / 2)])
    unit_gain = transformations.create_si_to_uni_dynamics()(dxi, poses)
    np.testing.assert_array_equal(
        unit_gain, classic_transformations.create_si_to_uni_dynamics()(dxi, poses)
    )


def test_v2_projection_mapping_has_no_angular_limit_but_takes_the_classic_form() -> None:
    poses = np.zeros((3, 1))
    dxi = np.array([[0.0], [0.2]])  # w = 0.2 / 0.05 = 4 rad/s
    si_to_uni, uni_to_si = transformations.create_si_to_uni_mapping()
    np.testing.assert_allclose(si_to_uni(dxi, poses)[:, 0], [0.0, 4.0])
    np.testing.assert_allclose(uni_to_si(poses)[:, 0], [0.05, 0.0])
    clipped, _ = transformations.create_si_to_uni_mapping(0.05, np.pi)
    np.testing.assert_allclose(clipped(dxi, poses)[:, 0], [0.0, np.pi])
    classic, _ = classic_transformations.create_si_to_uni_mapping()
    np.testing.assert_allclose(classic(dxi, poses)[:, 0], [0.0, np.pi])


def test_uni_to_si_mapping_pair() -> None:
    rng = np.random.default_rng(6)
    poses = np.vstack((rng.uniform(-1, 1, (2, 20)), rng.uniform(-np.pi, np.pi, 20)))
    uni_to_si_dyn, si_to_uni_states = transformations.create_uni_to_si_mapping(0.04)
    dxu = rng.uniform(-0.2, 0.2, (2, 20))
    np.testing.assert_allclose(
        uni_to_si_dyn(dxu, poses),
        classic_transformations.create_uni_to_si_dynamics(0.04)(dxu, poses),
    )
    _, uni_to_si_states = transformations.create_si_to_uni_mapping(0.04)
    np.testing.assert_allclose(si_to_uni_states(poses, uni_to_si_states(poses)), poses[:2])
    with pytest.raises(ValueError, match="si_states"):
        si_to_uni_states(poses, np.zeros((3, 20)))


# ------------------------------------------------------------------ graph


def test_v2_fixed_graphs() -> None:
    np.testing.assert_array_equal(graph.completeGL(3), 3 * np.eye(3) - np.ones((3, 3)))
    cycle = graph.cycleGL(4)
    np.testing.assert_array_equal(
        cycle, [[2, -1, 0, -1], [-1, 2, -1, 0], [0, -1, 2, -1], [-1, 0, -1, 2]]
    )
    np.testing.assert_array_equal(graph.lineGL(3), [[1, -1, 0], [-1, 2, -1], [0, -1, 1]])
    np.testing.assert_array_equal(graph.lineGL(2), [[1, -1], [-1, 1]])
    with pytest.raises(ValueError, match="at least 3"):
        graph.cycleGL(2)
    with pytest.raises(ValueError, match="at least 2"):
        graph.lineGL(1)
    with pytest.raises(TypeError, match="n must be an integer"):
        graph.completeGL(3.0)


def test_random_graphs_follow_the_reference_draws() -> None:
    # random_connectedGL: node i joins np.random.randint(0, i), then one permutation of the
    # missing edges (row-major upper triangle) gives the extra ones.
    np.random.seed(9)
    lap = graph.random_connectedGL(6, 2)
    np.random.seed(9)
    parents = [np.random.randint(0, i) for i in range(1, 6)]
    tree = np.zeros((6, 6))
    for child, parent in enumerate(parents, start=1):
        tree[child, parent] = tree[parent, child] = 1
    missing = np.argwhere(np.triu(tree == 0, 1))
    extra = missing[np.random.permutation(len(missing))[:2]]
    adjacency = tree.copy()
    adjacency[extra[:, 0], extra[:, 1]] = adjacency[extra[:, 1], extra[:, 0]] = 1
    np.testing.assert_array_equal(lap, np.diag(adjacency.sum(1)) - adjacency)
    assert np.sort(np.linalg.eigvalsh(lap))[1] > 1e-9  # connected
    assert -lap[np.triu_indices(6, 1)].sum() == 5 + 2


def test_v2_random_graph_draws_nothing_for_no_edges() -> None:
    np.random.seed(1)
    np.testing.assert_array_equal(graph.randomGL(5, 0), np.zeros((5, 5)))
    after_v2 = np.random.rand()
    np.random.seed(1)
    classic_graph_draws = np.random.permutation(10)  # the classic randomGL still permutes
    assert classic_graph_draws.size == 10
    np.random.seed(1)
    assert np.random.rand() == after_v2
    lap = graph.randomGL(5, 4, rng=3)
    assert -lap[np.triu_indices(5, 1)].sum() == 4
    np.testing.assert_array_equal(lap, graph.randomGL(5, 4, rng=3))


def test_neighbours() -> None:
    lap = graph.cycleGL(5)
    np.testing.assert_array_equal(graph.topological_neighbors(lap, 0), [1, 4])
    np.testing.assert_array_equal(lap, graph.cycleGL(5))  # not modified
    poses = np.array([[0.0, 0.3, 0.31, -0.2], [0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 2.0, 3.0]])
    np.testing.assert_array_equal(graph.delta_disk_neighbors(poses, 0, 0.3), [1, 3])


# ------------------------------------------------------------------ v1.0.0 EKF


def test_ekf_predict_and_gps_update_by_hand() -> None:
    r, b, dt = 0.016, 0.105, 0.1
    M = np.diag([0.4, 0.2])
    Q = np.eye(3) * 1e-3
    P0 = np.diag([0.01, 0.02, 0.03])
    ekf = UnicycleEKF(np.array([[1.0], [2.0], [np.pi / 2]]), P0, b, r, M, Q, R_gps=np.eye(2) * 1e-2)
    ekf.predict(0.2, 1.0, dt)
    # Facing +y: the robot moves 0.02 m along y and turns 0.1 rad.
    np.testing.assert_allclose(ekf.state, [1.0, 2.02, np.pi / 2 + 0.1], atol=1e-15)
    F = np.array([[1, 0, -0.02], [0, 1, 0], [0, 0, 1]])
    L = np.array([[0, 0], [r / 2 * dt, r / 2 * dt], [r / b * dt, -r / b * dt]])
    expected = F @ P0 @ F.T + L @ M @ L.T + Q * dt
    np.testing.assert_allclose(ekf.P, expected, atol=1e-15)
    assert ekf.covariance is ekf.P
    # GPS: x seen 0.1 m further.
    H = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    R = np.eye(2) * 1e-2
    K = expected @ H.T @ np.linalg.inv(H @ expected @ H.T + R)
    state = ekf.state.copy()
    ekf.update_gps(np.array([[1.1], [2.02]]))  # a column works as well as (2,)
    np.testing.assert_allclose(ekf.state, state + K @ ([1.1, 2.02] - H @ state), atol=1e-15)
    joseph = (np.eye(3) - K @ H) @ expected @ (np.eye(3) - K @ H).T + K @ R @ K.T
    np.testing.assert_allclose(ekf.P, joseph, atol=1e-15)
    assert ekf.P[0, 0] < expected[0, 0]
    with pytest.raises(NotImplementedError):
        UnicycleEKF(np.zeros(3), P0, b, r, M, Q, R_imu=np.eye(3)).update_imu(np.zeros(3))
    with pytest.raises(ValueError, match="R_gps"):
        UnicycleEKF(np.zeros(3), P0, b, r, M, Q).update_gps(np.zeros(2))


def test_ekf_wraps_theta_like_the_reference() -> None:
    ekf = UnicycleEKF(np.array([0, 0, 3.1]), np.zeros((3, 3)), 0.1, 0.02, np.eye(2), np.eye(3))
    ekf.predict(0.0, 1.0, 0.1)
    assert ekf.state[2] == pytest.approx((3.2 + math.pi) % (2 * math.pi) - math.pi)
    assert ekf.state.dtype == float
