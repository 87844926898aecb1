"""robotarium_sim.utilities.misc and .graph: initial conditions, goal checks, plot sizes, graphs."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from robotarium_sim.utilities.graph import (
    completeGL,
    cycle_GL,
    cycleGL,
    delta_disk_neighbors,
    lineGL,
    random_connectedGL,
    randomGL,
    topological_neighbors,
)
from robotarium_sim.utilities.misc import (
    at_pose,
    at_position,
    determine_font_size,
    determine_marker_size,
    generate_initial_conditions,
)


def pairwise_distances(points: np.ndarray) -> np.ndarray:
    diff = points[:, :, None] - points[:, None, :]
    d = np.sqrt(np.sum(diff**2, axis=0))
    return d[np.triu_indices(points.shape[1], k=1)]


# ------------------------------------------------------------------ generate_initial_conditions


@pytest.mark.parametrize(
    ("n", "spacing", "width", "height"),
    [(20, 0.3, 3, 1.8), (50, 0.2, 2.5, 1.5), (7, 0.5, 1.0, 1.0), (1, 0.3, 3, 1.8)],
)
def test_initial_conditions_spacing_and_bounds(
    n: int, spacing: float, width: float, height: float
) -> None:
    poses = generate_initial_conditions(n, spacing, width, height, rng=3)
    assert poses.shape == (3, n)
    assert poses.dtype == np.float64
    if n > 1:
        assert pairwise_distances(poses[:2]).min() >= spacing - 1e-12
    assert np.abs(poses[0]).max() <= width / 2 + 1e-9
    assert np.abs(poses[1]).max() <= height / 2 + 1e-9
    assert np.all((poses[2] >= -math.pi) & (poses[2] < math.pi))


def test_initial_conditions_reproducible_by_seed() -> None:
    a = generate_initial_conditions(15, rng=42)
    b = generate_initial_conditions(15, rng=42)
    c = generate_initial_conditions(15, rng=43)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a[:2], c[:2])
    assert not np.array_equal(a[2], c[2])
    gen1, gen2 = np.random.default_rng(5), np.random.default_rng(5)
    np.testing.assert_array_equal(
        generate_initial_conditions(10, rng=gen1), generate_initial_conditions(10, rng=gen2)
    )
    # A generator is consumed, so consecutive calls differ.
    assert not np.array_equal(
        generate_initial_conditions(10, rng=gen1), generate_initial_conditions(10, rng=5)
    )


def test_initial_conditions_exactly_filling_the_grid() -> None:
    # 1.2 / 0.4 is 2.9999999999999996 in floating point, yet 4 x 3 points fit in 1.2 x 0.8.
    poses = generate_initial_conditions(12, 0.4, 1.2, 0.8, rng=0)
    assert pairwise_distances(poses[:2]).min() >= 0.4 - 1e-12
    assert sorted(set(np.round(poses[0], 9))) == [-0.6, -0.2, 0.2, 0.6]
    assert sorted(set(np.round(poses[1], 9))) == [-0.4, 0.0, 0.4]
    with pytest.raises(ValueError, match="N=13"):
        generate_initial_conditions(13, 0.4, 1.2, 0.8, rng=0)

    # The reference's defaults: 11 x 7 points, every one used (the reference allows 53).
    poses = generate_initial_conditions(77, 0.3, 3, 1.8, rng=0)
    xs = np.round(poses[0] / 0.3).astype(int)
    ys = np.round(poses[1] / 0.3).astype(int)
    np.testing.assert_allclose(poses[0], xs * 0.3, atol=1e-12)
    np.testing.assert_allclose(poses[1], ys * 0.3, atol=1e-12)
    assert sorted(set(xs)) == list(range(-5, 6))
    assert sorted(set(ys)) == list(range(-3, 4))
    assert len(set(zip(xs, ys, strict=True))) == 77
    np.testing.assert_allclose(poses[:2].mean(axis=1), [0.0, 0.0], atol=1e-12)  # centred


def test_initial_conditions_too_many_robots() -> None:
    with pytest.raises(ValueError, match=r"N=78.*spacing=0\.3"):
        generate_initial_conditions(78, 0.3, 3, 1.8, rng=0)
    with pytest.raises(ValueError, match=r"N=2"):
        generate_initial_conditions(2, 2.0, 1.0, 1.0)


def test_initial_conditions_argument_checks() -> None:
    assert generate_initial_conditions(0, rng=1).shape == (3, 0)
    with pytest.raises(ValueError, match="N"):
        generate_initial_conditions(-1)
    with pytest.raises(TypeError, match="N"):
        generate_initial_conditions(2.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="spacing"):
        generate_initial_conditions(3, spacing=0)
    with pytest.raises(ValueError, match="height"):
        generate_initial_conditions(3, height=-1)
    with pytest.raises(TypeError, match="rng"):
        generate_initial_conditions(3, rng="seed")  # type: ignore[arg-type]


# ----------------------------------------------------------------------- at_pose / at_position


def test_at_pose_indices() -> None:
    poses = np.array(
        [[0.0, 1.0, -1.0, 0.5, 0.2], [0.0, 0.5, 0.3, -0.5, 0.1], [0.0, 1.0, 2.0, 3.0, 3.1]]
    )
    states = poses.copy()
    states[0, 1] += 0.04  # 0.04 m and 0.19 rad off: inside (0.05, 0.2)
    states[2, 1] += 0.19
    states[1, 2] += 0.06  # 0.06 m off: outside
    states[2, 3] -= 0.21  # 0.21 rad off: outside
    states[2, 4] += 2 * math.pi - 0.1  # 0.1 rad off once wrapped: inside
    done = at_pose(states, poses)
    assert isinstance(done, tuple) and len(done) == 1
    np.testing.assert_array_equal(done[0], [0, 1, 4])
    assert np.size(done) == 3  # how scripts count arrivals
    np.testing.assert_array_equal(at_pose(states, poses, 0.1, 0.3)[0], [0, 1, 2, 3, 4])
    np.testing.assert_array_equal(at_pose(states, poses, 0.01, 0.3)[0], [0, 3, 4])


def test_at_position_indices() -> None:
    points = np.array([[0.0, 1.0, -1.0, 0.5], [0.0, 0.5, 0.3, -0.5]])
    states = np.vstack((points, [0.0, 3.0, -2.0, 1.0]))
    states[0, 1] += 0.019
    states[1, 2] -= 0.021
    states[:2, 3] += 0.014  # 0.0198 m diagonally
    done = at_position(states, points)
    assert isinstance(done, tuple) and len(done) == 1
    np.testing.assert_array_equal(done[0], [0, 1, 3])
    np.testing.assert_array_equal(
        at_position(states[:2], points, position_error=0.05)[0], [0, 1, 2, 3]
    )


def test_goal_checks_reject_bad_shapes() -> None:
    with pytest.raises(ValueError, match="poses"):
        at_pose(np.zeros((3, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="poses"):
        at_pose(np.zeros((3, 2)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="points"):
        at_position(np.zeros((3, 2)), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="states"):
        at_position(np.zeros((4, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match="position_error"):
        at_position(np.zeros((3, 2)), np.zeros((2, 2)), position_error=-1)


# ---------------------------------------------------------------------- marker and font sizes


def fake_robotarium(
    dpi: float = 100, full_axes: bool = True, equal: bool = False
) -> SimpleNamespace:
    figure = Figure(figsize=(6.4, 4.0), dpi=dpi)
    FigureCanvasAgg(figure)
    axes = figure.add_axes((0, 0, 1, 1)) if full_axes else figure.add_subplot()
    axes.set_xlim(-1.6, 1.6)
    axes.set_ylim(-1.0, 1.0)
    if equal:
        axes.set_aspect("equal")
    return SimpleNamespace(figure=figure, axes=axes, boundaries=[-1.6, -1, 3.2, 2])


def test_marker_and_font_size_on_full_axes() -> None:
    # 640 px over 3.2 m = 200 px/m = 144 pt/m at 100 dpi; likewise 400 px over 2 m in y.
    r = fake_robotarium()
    assert determine_marker_size(r, 0.1) == pytest.approx(14.4**2, rel=1e-12)
    assert determine_font_size(r, 0.05) == pytest.approx(7.2, rel=1e-12)
    # Points do not depend on the dpi for a figure of given size in inches.
    r2 = fake_robotarium(dpi=200)
    assert determine_marker_size(r2, 0.1) == pytest.approx(14.4**2, rel=1e-12)
    assert determine_font_size(r2, 0.05) == pytest.approx(7.2, rel=1e-12)


@pytest.mark.parametrize("equal", [False, True])
def test_marker_size_matches_the_data_transform(equal: bool) -> None:
    r = fake_robotarium(dpi=120, full_axes=False, equal=equal)
    size = determine_marker_size(r, 0.25)
    font = determine_font_size(r, 0.1)
    r.figure.canvas.draw()  # the drawn layout is the truth
    origin, x_end, y_end = r.axes.transData.transform([[0, 0], [0.25, 0], [0, 0.1]])
    px_per_pt = r.figure.dpi / 72
    assert math.sqrt(size) * px_per_pt == pytest.approx(x_end[0] - origin[0], rel=1e-9)
    assert font * px_per_pt == pytest.approx(y_end[1] - origin[1], rel=1e-9)


def test_marker_size_needs_axes() -> None:
    with pytest.raises(ValueError, match="robotarium_instance"):
        determine_marker_size(SimpleNamespace(figure=None, axes=None), 0.1)
    with pytest.raises(ValueError, match="marker_size_meters"):
        determine_marker_size(fake_robotarium(), -0.1)


# ------------------------------------------------------------------------------ Laplacians


def assert_laplacian(L: np.ndarray) -> None:
    np.testing.assert_array_equal(L, L.T)
    np.testing.assert_array_equal(L.sum(axis=1), np.zeros(L.shape[0]))
    off = L[~np.eye(L.shape[0], dtype=bool)]
    assert set(np.unique(off)) <= {0.0, -1.0}


def edge_count(L: np.ndarray) -> int:
    return round(float(np.trace(L)) / 2)


def algebraic_connectivity(L: np.ndarray) -> float:
    return float(np.sort(np.linalg.eigvalsh(L))[1])


def test_fixed_laplacians() -> None:
    L = cycle_GL(6)
    assert_laplacian(L)
    np.testing.assert_array_equal(np.diag(L), 2 * np.ones(6))
    np.testing.assert_array_equal(topological_neighbors(L, 0), [1, 5])
    np.testing.assert_array_equal(topological_neighbors(L, 3), [2, 4])
    assert cycleGL is cycle_GL
    # Cycle eigenvalues 2 - 2 cos(2 pi k / N).
    expected = np.sort(2 - 2 * np.cos(2 * np.pi * np.arange(6) / 6))
    np.testing.assert_allclose(np.sort(np.linalg.eigvalsh(L)), expected, atol=1e-12)

    L = lineGL(5)
    assert_laplacian(L)
    np.testing.assert_array_equal(np.diag(L), [1, 2, 2, 2, 1])
    np.testing.assert_array_equal(topological_neighbors(L, 0), [1])
    np.testing.assert_array_equal(topological_neighbors(L, 2), [1, 3])

    L = completeGL(4)
    assert_laplacian(L)
    np.testing.assert_array_equal(L, 4 * np.eye(4) - np.ones((4, 4)))
    np.testing.assert_array_equal(topological_neighbors(L, 2), [0, 1, 3])


def test_small_laplacians_are_simple_graphs() -> None:
    np.testing.assert_array_equal(cycle_GL(1), [[0.0]])
    np.testing.assert_array_equal(cycle_GL(2), [[1.0, -1.0], [-1.0, 1.0]])
    np.testing.assert_array_equal(lineGL(1), [[0.0]])
    with pytest.raises(ValueError, match="N"):
        cycle_GL(0)
    with pytest.raises(TypeError, match="N"):
        completeGL(3.0)  # type: ignore[arg-type]


def test_random_connected_laplacian() -> None:
    for seed in range(40):
        L = random_connectedGL(10, 5, rng=seed)
        assert_laplacian(L)
        assert edge_count(L) == 9 + 5
        assert algebraic_connectivity(L) > 1e-9
    np.testing.assert_array_equal(random_connectedGL(8, 3, rng=1), random_connectedGL(8, 3, rng=1))
    graphs = {random_connectedGL(8, 3, rng=s).tobytes() for s in range(10)}
    assert len(graphs) > 1
    # More extra edges than missing ones: the complete graph.
    np.testing.assert_array_equal(random_connectedGL(4, 100, rng=0), completeGL(4))
    np.testing.assert_array_equal(random_connectedGL(1, 2, rng=0), [[0.0]])
    with pytest.raises(ValueError, match="e"):
        random_connectedGL(4, -1)


def test_random_laplacian() -> None:
    L = randomGL(8, 10, rng=np.random.default_rng(2))
    assert_laplacian(L)
    assert edge_count(L) == 10
    np.testing.assert_array_equal(randomGL(5, 100, rng=0), completeGL(5))
    np.testing.assert_array_equal(randomGL(5, 0, rng=0), np.zeros((5, 5)))
    np.testing.assert_array_equal(randomGL(6, 4, rng=9), randomGL(6, 4, rng=9))


# ------------------------------------------------------------------------------- neighbours


def test_topological_neighbors_leaves_laplacian_alone() -> None:
    L = cycle_GL(5)
    before = L.copy()
    topological_neighbors(L, 2)
    np.testing.assert_array_equal(L, before)
    with pytest.raises(ValueError, match="agent"):
        topological_neighbors(L, 5)
    with pytest.raises(ValueError, match="L"):
        topological_neighbors(np.zeros((2, 3)), 0)


def test_delta_disk_neighbors() -> None:
    poses = np.array(
        [[0.0, 0.5, 0.0, 1.0001, -0.3, 0.0], [0.0, 0.0, -1.0, 0.0, 0.4, 0.0], [0, 1, 2, 3, 4, 5]],
        dtype=float,
    )
    # Distances from robot 0: 0.5, 1.0 (on the rim: included), 1.0001, 0.5, 0 (same spot).
    np.testing.assert_array_equal(delta_disk_neighbors(poses, 0, 1.0), [1, 2, 4, 5])
    np.testing.assert_array_equal(delta_disk_neighbors(poses[:2], 0, 0.49), [5])
    np.testing.assert_array_equal(delta_disk_neighbors(poses, 3, 0.6), [1])
    with pytest.raises(ValueError, match="agent"):
        delta_disk_neighbors(poses, 6, 1.0)
    with pytest.raises(ValueError, match="delta"):
        delta_disk_neighbors(poses, 0, -1.0)
    with pytest.raises(ValueError, match="poses"):
        delta_disk_neighbors(np.zeros((4, 3)), 0, 1.0)
