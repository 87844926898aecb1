"""The run's figures: valid PNGs of the fixed size, the cells and circles they draw."""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.patches import Circle, PathPatch
from matplotlib.path import Path as MplPath

from coverage_policies.densities import paper_density
from coverage_policies.domain import Domain
from coverage_policies.exact import mw_cells
from coverage_policies.policies import paper_setting
from coverage_policies.runs import initial_poses
from coverage_policies.targets import sample_targets
from robotarium_experiments import figures
from robotarium_experiments.figures import (
    FIGURE_SIZE,
    apollonius_circle,
    figure_costs,
    figure_formations,
    figure_partition,
    figure_target_sets,
    figure_time_distributions,
    figure_two_robots,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from the PNG's IHDR chunk, after checking the signature."""
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def encloses(path: MplPath, point: np.ndarray) -> bool:
    """Even-odd rule over the closed loops of a compound path (holes count)."""
    loops = [MplPath(poly) for poly in path.to_polygons()]
    return sum(loop.contains_point(tuple(point)) for loop in loops) % 2 == 1


@pytest.fixture(scope="module")
def paper() -> dict:
    settings = paper_setting()
    poses = initial_poses(10, np.random.default_rng(1))
    return {"positions": poses[:2].T.copy(), "speeds": settings.speeds, "density": paper_density()}


@pytest.fixture
def captured(monkeypatch: pytest.MonkeyPatch) -> list[Figure]:
    """The figures the figure functions save (they are saved as usual too)."""
    figs: list[Figure] = []
    original = Figure.savefig

    def keep(fig: Figure, *args, **kwargs):
        figs.append(fig)
        return original(fig, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", keep)
    return figs


def test_figure_size_constant() -> None:
    assert FIGURE_SIZE == (1280, 800)


@pytest.mark.parametrize("kind", ["voronoi", "mw", "power"])
def test_partition_figure_is_png_of_fixed_size(tmp_path: Path, paper: dict, kind: str) -> None:
    weights = None if kind == "voronoi" else paper["speeds"]
    out = figure_partition(
        tmp_path / f"{kind}.png", paper["positions"], paper["density"], None, kind=kind,
        weights=weights,
    )  # fmt: skip
    assert out == tmp_path / f"{kind}.png"
    assert png_size(out) == FIGURE_SIZE
    assert list(tmp_path.iterdir()) == [out]  # no temporary file left beside it


def test_mw_partition_draws_one_region_per_nonempty_cell(
    tmp_path: Path, paper: dict, captured: list[Figure]
) -> None:
    p, v = paper["positions"], paper["speeds"]
    figure_partition(tmp_path / "fig2.png", p, paper["density"], None, kind="mw", weights=v)
    (fig,) = captured
    ax = fig.axes[0]
    outlines = [a for a in ax.patches if isinstance(a, PathPatch)]
    nonempty = [c for c in mw_cells(p, v) if not c.is_empty]
    assert len(nonempty) == 10
    assert len(outlines) == len(nonempty)
    # Each outline encloses its own robot (a robot always lies in its own MW cell) and no other
    # (robot 4's disk is a hole in robot 7's cell).
    for i, patch in enumerate(outlines):
        assert [encloses(patch.get_path(), q) for q in p] == [j == i for j in range(10)]
    # Over the density the cells are outlined, not filled: one image, the density, in the
    # paper's colours (blue low, yellow high), outlines white with a dark edge.
    (background,) = ax.images
    assert background.get_cmap().name == "viridis"
    assert all(patch.get_edgecolor()[:3] == (1.0, 1.0, 1.0) for patch in outlines)


def test_draw_partition_fills_cells_when_asked(paper: dict) -> None:
    fig = figures.new_figure()
    ax = fig.add_subplot()
    figures.draw_partition(ax, paper["positions"], paper["density"], Domain(), kind="voronoi",
                           weights=None)  # fmt: skip
    (fill,) = ax.images  # the tints on the paper's 400 x 640 label grid
    assert fill.get_array().shape == (400, 640, 4)


def test_draw_partition_labels_and_outlines_agree(paper: dict) -> None:
    fig = figures.new_figure()
    ax = fig.add_subplot()
    dom = Domain()
    p, v = paper["positions"], paper["speeds"]
    drawing = figures.draw_partition(ax, p, paper["density"], dom, kind="mw", weights=v)
    assert np.unique(drawing.labels).tolist() == list(range(10))
    assert drawing.outline_robots.tolist() == list(range(10))
    assert len(drawing.outlines) == 10
    # A robot's own pixel is labelled with its index.
    rows, cols = drawing.labels.shape
    c = np.floor((p[:, 0] - dom.xmin) / dom.width * cols).astype(int)
    r = np.floor((p[:, 1] - dom.ymin) / dom.height * rows).astype(int)
    assert drawing.labels[r, c].tolist() == list(range(10))
    # Grid centroids within a few millimetres of the exact ones are not asked here; they
    # must at least lie inside the arena and carry the whole mass between them.
    assert np.all(drawing.mass > 0)
    assert np.all(np.abs(drawing.centroids[:, 0]) <= 1.6)
    assert np.all(np.abs(drawing.centroids[:, 1]) <= 1.0)


def test_mw_outlines_lie_on_the_exact_bisectors(paper: dict) -> None:
    """Every vertex of a cell's outline is on the MW boundary: the robot's time there is the
    least, and equals another robot's (or the vertex is on the arena's edge). A staircase on
    the label grid would miss by up to a pixel (5 mm); arcs are sampled finely."""
    p, v = paper["positions"], paper["speeds"]
    paths = figures.exact_outlines(p, "mw", v, Domain())
    for i, path in enumerate(paths):
        assert path is not None
        q = path.vertices
        t = np.linalg.norm(q[:, None, :] - p[None, :, :], axis=2) / v  # (K, N)
        own = t[:, i]
        others = np.delete(t, i, axis=1).min(axis=1)
        assert np.all(own <= others + 1e-9)
        on_edge = (np.abs(np.abs(q[:, 0]) - 1.6) < 1e-9) | (np.abs(np.abs(q[:, 1]) - 1.0) < 1e-9)
        assert np.all(on_edge | (np.abs(own - others) < 1e-9))
    # Robot 4's cell is a whole disk (Lemma 2): drawn with over 100 points.
    assert len(paths[3].vertices) > 100


def test_apollonius_circle_is_the_mw_bisector() -> None:
    p_slow, p_fast = np.array([-0.5, -0.2]), np.array([0.6, 0.3])
    v_slow, v_fast = 0.05, 0.15
    centre, radius = apollonius_circle(p_slow, p_fast, v_slow, v_fast)
    theta = np.linspace(0, 2 * np.pi, 50)
    q = centre + radius * np.column_stack([np.cos(theta), np.sin(theta)])
    t_slow = np.linalg.norm(q - p_slow, axis=1) / v_slow
    t_fast = np.linalg.norm(q - p_fast, axis=1) / v_fast
    np.testing.assert_allclose(t_slow, t_fast, rtol=1e-12)
    # Lemma 2: the slower robot is inside.
    assert np.linalg.norm(p_slow - centre) < radius
    with pytest.raises(ValueError, match="v_slow < v_fast"):
        apollonius_circle(p_slow, p_fast, 0.15, 0.05)


def test_two_robot_figure_draws_the_circle(tmp_path: Path, captured: list[Figure]) -> None:
    positions = [[-0.5, -0.2], [0.6, 0.3]]
    out = figure_two_robots(tmp_path / "fig3.png", positions, [0.15, 0.05], None)
    assert png_size(out) == FIGURE_SIZE
    ax = captured[0].axes[0]
    (circle,) = [a for a in ax.patches if isinstance(a, Circle)]
    centre, radius = apollonius_circle(positions[1], positions[0], 0.05, 0.15)
    np.testing.assert_allclose(circle.center, centre)
    assert circle.radius == pytest.approx(radius)
    assert "3:1" in ax.get_title()
    assert any("robot 2 is slower" in t.get_text() for t in ax.texts)


def test_two_robot_figure_with_equal_speeds(tmp_path: Path, captured: list[Figure]) -> None:
    out = figure_two_robots(tmp_path / "eq.png", [[-0.5, 0.0], [0.5, 0.0]], [0.1, 0.1], None)
    assert png_size(out) == FIGURE_SIZE
    ax = captured[0].axes[0]
    assert not [a for a in ax.patches if isinstance(a, Circle)]
    assert "equal speeds" in ax.get_title()


def paths_to(finals: dict, start: np.ndarray, steps: int = 20) -> dict:
    """Straight paths ``(steps + 1, N, 2)`` from ``start`` to each final formation."""
    s = np.linspace(0.0, 1.0, steps + 1)[:, None, None]
    return {name: (1 - s) * start + s * np.asarray(p) for name, p in finals.items()}


def test_formations_one_panel_per_policy(
    tmp_path: Path, paper: dict, captured: list[Figure]
) -> None:
    p, v = paper["positions"], paper["speeds"]
    finals = {"lloyd": p, "power": p * 0.9, "temporal": p * 0.8}
    cells = {"lloyd": ("voronoi", None), "power": ("power", 3 * v), "temporal": ("mw", v)}
    paths = paths_to(finals, 0.5 * p)
    out = figure_formations(
        tmp_path / "fig5.png", finals, cells, paper["density"], None, trajectories=paths
    )
    assert png_size(out) == FIGURE_SIZE
    fig = captured[0]
    titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert titles == [figures.POLICY_NAMES[name] for name in finals]
    for ax, name in zip(fig.axes[:3], finals, strict=True):
        assert len([a for a in ax.patches if isinstance(a, PathPatch)]) == 10
        # One line per robot from the common start to its final position; the start hollow.
        lines = [line for line in ax.lines if len(line.get_xdata()) == 21]
        assert len(lines) == 10
        np.testing.assert_allclose(lines[3].get_xydata()[[0, -1]], paths[name][[0, -1], 3])
        starts = [c for c in ax.collections if np.allclose(c.get_offsets(), 0.5 * p)]
        assert len(starts) == 1 and tuple(starts[0].get_facecolor()[0]) == (1, 1, 1, 1)
        # The final robots and the hollow starts; no centroid crosses (at convergence they
        # hide under the robots).
        assert len(ax.collections) == 2
    labels = [t.get_text() for t in fig.axes[3].get_legend().get_texts()]
    assert labels == [
        "cell boundary (exact)",
        "final position (number = robot, from 1)",
        "trajectory",
        "initial configuration (Fig. 1)",
    ]


def test_formations_check_the_trajectories(tmp_path: Path, paper: dict) -> None:
    p = paper["positions"]
    with pytest.raises(
        ValueError, match=r"trajectories\['lloyd'\] must have shape \(T\+1, 10, 2\)"
    ):
        figure_formations(tmp_path / "x.png", {"lloyd": p}, {"lloyd": ("voronoi", None)},
                          paper["density"], None, trajectories={"lloyd": p})  # fmt: skip


def test_trajectories_view_of_every_controller(
    tmp_path: Path, paper: dict, captured: list[Figure]
) -> None:
    p = paper["positions"]
    finals = {"lloyd": p, "temporal": p * 0.8, "power": p * 0.9}
    paths = paths_to(finals, 0.5 * p, steps=30)
    out = figures.figure_trajectories(tmp_path / "traj.png", paths, paper["density"], None)
    assert png_size(out) == FIGURE_SIZE
    ax = captured[0].axes[0]
    lines = [line for line in ax.lines if len(line.get_xdata()) == 31]
    assert len(lines) == 30  # 10 robots x 3 controllers, each in its controller's colour
    assert {line.get_color() for line in lines} == {"tab:blue", "tab:green", "tab:orange"}
    labels = [t.get_text() for t in captured[0].legends[0].get_texts()]
    assert labels[0] == "Lloyd (standard Voronoi) (30 steps)"
    paths["power"] = paths["power"] + 0.01
    with pytest.raises(ValueError, match=r"'power'\] starts elsewhere than 'lloyd'"):
        figures.figure_trajectories(tmp_path / "bad.png", paths, paper["density"], None)


def test_lemma2_figure_marks_centre_radius_and_distance(
    tmp_path: Path, captured: list[Figure]
) -> None:
    layout = figures.paper_pair_layout(None)
    np.testing.assert_allclose(layout, [[-0.4, 0.0], [0.4, 0.0]])  # faster left, slower right
    out = figures.figure_lemma2(tmp_path / "fig4.png", layout[1], layout[0], 0.05, 0.15)
    assert png_size(out) == FIGURE_SIZE
    ax = captured[0].axes[0]
    circle = next(a for a in ax.patches if isinstance(a, Circle))
    np.testing.assert_allclose(circle.center, [0.5, 0.0])  # (9 * 0.4 + 0.4) / 8
    assert circle.radius == pytest.approx(0.3)  # 3 * 0.8 / 8
    (summary,) = [t.get_text() for t in ax.texts if "Lemma 2" in t.get_text()]
    assert "0.100 m" in summary and "0.300 m" in summary


def test_table2_chart_beside_the_published(tmp_path: Path, captured: list[Figure]) -> None:
    ours = {1000: {"lloyd": 2.9, "temporal": 2.4, "power": 2.5}, 5: {"lloyd": 3.0}}
    published = {1000: {"lloyd": 1.7767, "temporal": 1.4973, "power": 1.5353}}
    out = figures.figure_table2(tmp_path / "t2.png", ours, published)
    assert png_size(out) == FIGURE_SIZE
    ax = captured[0].axes[0]
    heights = sorted(round(b.get_height(), 4) for b in ax.patches if np.isfinite(b.get_height()))
    assert heights == sorted([2.9, 2.4, 2.5, 3.0, 1.7767, 1.4973, 1.5353])
    ratios = sorted(t.get_text() for t in ax.texts)
    assert ratios == sorted(["1.208x", "1.042x", "1.187x", "1.025x"])


def test_formations_needs_cells_for_every_policy(tmp_path: Path, paper: dict) -> None:
    with pytest.raises(
        ValueError, match=r"cells has no \(kind, weights\) for policies \['power'\]"
    ):
        figure_formations(
            tmp_path / "x.png", {"power": paper["positions"]}, {}, paper["density"], None
        )
    assert not list(tmp_path.iterdir())


def test_target_sets_figure(tmp_path: Path, paper: dict, captured: list[Figure]) -> None:
    sets = [sample_targets(paper["density"], 100, None, np.random.default_rng(k)) for k in range(3)]
    out = figure_target_sets(tmp_path / "fig6.png", sets, paper["density"], None)
    assert png_size(out) == FIGURE_SIZE
    axes = captured[0].axes
    assert [ax.get_title() for ax in axes[:3]] == [f"Case {k}: 100 targets" for k in (1, 2, 3)]
    for ax, q in zip(axes, sets, strict=False):
        (dots,) = ax.collections  # one panel per set, its targets as red dots
        np.testing.assert_allclose(dots.get_offsets(), q)
        assert tuple(dots.get_facecolor()[0]) == (1.0, 0.0, 0.0, 1.0)


def test_cost_figure_log_scale_and_normalisation(tmp_path: Path, captured: list[Figure]) -> None:
    t = np.arange(301)
    costs = {"lloyd": 0.1 * np.exp(-t / 40) + 1e-3, "temporal": 2.0 * np.exp(-t / 60) + 0.05}
    out = figure_costs(tmp_path / "cost.png", costs, 0.033)
    assert png_size(out) == FIGURE_SIZE
    ax = captured[0].axes[0]
    assert ax.get_yscale() == "log"
    assert "log scale" in ax.get_ylabel()
    lines = [line for line in ax.get_lines() if line.get_xdata().size > 1]
    assert [line.get_ydata()[0] for line in lines] == [1.0, 1.0]
    assert lines[0].get_xdata()[-1] == pytest.approx(300 * 0.033)


def test_cost_figure_linear_for_signed_costs(tmp_path: Path, captured: list[Figure]) -> None:
    costs = {"power": np.linspace(0.5, -0.2, 50)}  # H_p can go negative
    figure_costs(tmp_path / "cost.png", costs, 0.033)
    ax = captured[0].axes[0]
    assert ax.get_yscale() == "linear"
    assert "|H(0)|" in ax.get_ylabel()


def test_cost_figure_rejects_bad_input(tmp_path: Path) -> None:
    with pytest.raises(ValueError, match=r"^dt must be finite and positive; got 0\.0$"):
        figure_costs(tmp_path / "c.png", {"lloyd": [1.0, 0.5]}, 0.0)
    with pytest.raises(ValueError, match=r"costs\['lloyd'\]\[0\] is 0"):
        figure_costs(tmp_path / "c.png", {"lloyd": [0.0, 0.5]}, 0.033)
    with pytest.raises(ValueError, match=r"costs\['lloyd'\] must be finite"):
        figure_costs(tmp_path / "c.png", {"lloyd": [1.0, np.nan]}, 0.033)


def test_time_distribution_figure_marks_mean_and_p95(
    tmp_path: Path, captured: list[Figure]
) -> None:
    rng = np.random.default_rng(0)
    times = {"lloyd": rng.gamma(2.0, 0.9, 5000), "temporal": rng.gamma(2.0, 0.75, 5000)}
    out = figure_time_distributions(tmp_path / "times.png", times)
    assert png_size(out) == FIGURE_SIZE
    fig = captured[0]
    texts = [t.get_text() for t in fig.legends[0].get_texts()]
    for name, t in times.items():
        mean, p95 = t.mean(), np.percentile(t, 95)
        label = f"{figures.POLICY_NAMES[name]}: mean {mean:.3f} s, p95 {p95:.3f} s"
        assert label in texts
        # The mean and p95 lines sit at those times on both panels.
        for ax in fig.axes[:2]:
            xs = {round(float(line.get_xdata()[0]), 9) for line in ax.get_lines()}
            assert round(float(mean), 9) in xs
            assert round(float(p95), 9) in xs


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"kind": "general"}, "kind must be one of"),
        ({"kind": "mw"}, r"weights are required for kind 'mw' \(the speeds, shape \(10,\)\)"),
        ({"kind": "mw", "weights": np.ones(3)}, r"weights must have shape \(10,\)"),
        ({"kind": "mw", "weights": -np.ones(10)}, r"weights must be positive .*\(the speeds\)"),
    ],
)
def test_partition_figure_errors(tmp_path: Path, paper: dict, kwargs: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        figure_partition(tmp_path / "x.png", paper["positions"], paper["density"], None, **kwargs)
    assert not list(tmp_path.iterdir())


def test_missing_directory_is_an_error_not_created(tmp_path: Path, paper: dict) -> None:
    target = tmp_path / "absent" / "fig1.png"
    with pytest.raises(FileNotFoundError, match="absent"):
        figure_partition(target, paper["positions"], paper["density"], None, kind="voronoi")
    assert not (tmp_path / "absent").exists()


def test_failed_write_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    def broken(self, fname, **kwargs):
        Path(fname).write_bytes(b"\x89PNG half")
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(RuntimeError, match="disk full"):
        figure_costs(tmp_path / "cost.png", {"lloyd": [1.0, 0.5]}, 0.033)
    assert not list(tmp_path.iterdir())


def test_positions_outside_the_arena_are_drawn_not_rejected(tmp_path: Path, paper: dict) -> None:
    p = paper["positions"].copy()
    p[0] = [1.61, 0.0]  # just over the wall, as a boundary violation leaves it
    out = figure_partition(tmp_path / "x.png", p, paper["density"], None, kind="voronoi")
    assert png_size(out) == FIGURE_SIZE


def test_robot_colours_distinct() -> None:
    for n in (2, 10, 20, 50):
        colors = figures.robot_colors(n)
        assert colors.shape == (n, 4)
        assert len({tuple(np.round(c, 6)) for c in colors}) == n


def test_coincident_robots_leave_an_empty_cell_undrawn(paper: dict) -> None:
    p = paper["positions"].copy()
    p[1] = p[0]  # robot 2 on top of robot 1: the lower index takes the shared cell
    fig = figures.new_figure()
    drawing = figures.draw_partition(
        fig.add_subplot(), p, paper["density"], Domain(), kind="voronoi", weights=None
    )
    assert drawing.outline_robots.tolist() == [0, *range(2, 10)]
    assert np.unique(drawing.labels).tolist() == [0, *range(2, 10)]
    assert drawing.mass[1] == 0
    np.testing.assert_array_equal(drawing.centroids[1], p[1])
