"""The run's figures as PNG files of one fixed pixel size.

Analogues of the paper's Fig. 1 and 2 (standard and MW cells of the same poses), Fig. 3 (two
robots and their Apollonius circle), Fig. 5 (final formations over the density) and Fig. 6
(target sets), plus cost against time and the distribution of times to reach a target.

Every figure is a `matplotlib.figure.Figure` on its own Agg canvas: no pyplot state, no
display, nothing kept after the function returns. Each is exactly `FIGURE_SIZE` pixels (the
layout engine fits the content inside; ``bbox_inches="tight"`` would change the size), and is
written to a temporary name beside ``path`` and renamed, so a crash leaves no half-written PNG.

Cells are filled from grid labels (`GridPartitioner`) and outlined with the exact boundaries
(`coverage_policies.exact`), so the MW cells' circular bisectors are drawn as smooth arcs.
Robots are numbered from 1, in the order of the position arrays.
"""

from __future__ import annotations

import contextlib
import math
import os
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib import colormaps
from matplotlib import patheffects as pe
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.colors import ListedColormap, Normalize, to_rgba
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import Circle, PathPatch, Rectangle
from matplotlib.path import Path as MplPath
from matplotlib.ticker import FuncFormatter, MaxNLocator
from numpy.typing import ArrayLike, NDArray

from coverage_policies.densities import Density, Uniform, as_density
from coverage_policies.domain import Domain
from coverage_policies.exact import build_cells
from coverage_policies.exact.cells import check_weights
from coverage_policies.partitions import GridPartitioner, check_positions
from coverage_policies.response import ResponseResult

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Width x height of every figure, pixels.
FIGURE_SIZE: tuple[int, int] = (1280, 800)
#: Dots per inch of the figures (only the pixel size matters; this sets the text scale).
DPI = 100
#: Label grid of the figures' cell fill, (rows, cols): the paper's resolution.
FIGURE_RESOLUTION: tuple[int, int] = (400, 640)
#: Grid on which the density background is evaluated, (rows, cols).
DENSITY_RESOLUTION: tuple[int, int] = (200, 320)
#: Opacity of the cell tints over the density.
CELL_ALPHA = 0.32
#: Partition kinds that have exact cell outlines.
EXACT_KINDS: tuple[str, ...] = ("voronoi", "power", "mw")

#: Light part of "Greys": the density stays a background that tints and markers read over.
DENSITY_CMAP = ListedColormap(colormaps["Greys"](np.linspace(0.0, 0.62, 256)), name="density")
DENSITY_LABEL = "density φ (m⁻²)"

#: Names of the kinds in titles and legends.
KIND_NAMES: dict[str, str] = {
    "voronoi": "standard Voronoi",
    "power": "power diagram",
    "mw": "MW Voronoi",
}
#: Display names and colours of the policies the runner knows; others get the next colours.
POLICY_NAMES: dict[str, str] = {
    "lloyd": "Lloyd (standard Voronoi)",
    "power": "power diagram",
    "temporal": "temporal (MW Voronoi)",
}
POLICY_COLORS: dict[str, str] = {
    "lloyd": "tab:blue",
    "power": "tab:orange",
    "temporal": "tab:green",
}
_SPARE_COLORS = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
_CLASS_MARKERS = ("o", "s", "^", "D", "v", "p", "h")
_NUMBER_EFFECTS = [pe.withStroke(linewidth=3, foreground="white")]


# -- output ---------------------------------------------------------------------------------


@contextlib.contextmanager
def written_atomically(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); rename it to ``path`` on success,
    remove it on any error, so ``path`` is either absent, the old file or the whole new one.

    The parent directory must exist (it is not created: the caller owns the run directory).
    """
    target = Path(path)
    if not target.parent.is_dir():
        raise FileNotFoundError(f"path {str(target)!r}: directory {str(target.parent)!r} not found")
    tmp = target.with_name(f".{target.stem}.{os.getpid()}.partial{target.suffix}")
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def new_figure(size: tuple[int, int] = FIGURE_SIZE) -> Figure:
    """A `Figure` of exactly ``size`` pixels (width, height) on its own Agg canvas, with the
    constrained layout engine."""
    width, height = size
    fig = Figure(figsize=(width / DPI, height / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` as PNG at ``path`` (atomically) at its own pixel size; return the path."""
    with written_atomically(path) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    return Path(path)


# -- colours and checks ---------------------------------------------------------------------


def robot_colors(n: int) -> FloatArray:
    """``(n, 4)`` RGBA colours of robots 0..n-1: tab10 up to 10 robots, tab20 up to 20, then
    hues spread by the golden ratio (neighbouring indices stay far apart in hue)."""
    if n <= 10:
        return np.array([to_rgba(c) for c in colormaps["tab10"].colors[:n]])
    if n <= 20:
        return np.array([to_rgba(c) for c in colormaps["tab20"].colors[:n]])
    hues = (np.arange(n) * 0.618033988749895) % 1.0
    return colormaps["hsv"](hues * 0.9)


def policy_color(name: str, index: int) -> str:
    """Colour of policy ``name``, the ``index``-th one plotted."""
    return POLICY_COLORS.get(name, _SPARE_COLORS[index % len(_SPARE_COLORS)])


def policy_name(name: str) -> str:
    """Display name of policy ``name``."""
    return POLICY_NAMES.get(name, name)


def check_kind(kind: str) -> str:
    """``kind`` if it is one of `EXACT_KINDS`, else ValueError."""
    if kind not in EXACT_KINDS:
        raise ValueError(f"kind must be one of {EXACT_KINDS}, got {kind!r}")
    return kind


def inside(positions: FloatArray, domain: Domain) -> FloatArray:
    """``positions`` ``(N, 2)`` clipped into ``domain``: a robot a little over the wall (the
    testbed records such a violation) still gets the cell the partition would give it there."""
    out = positions.copy()
    np.clip(out[:, 0], domain.xmin, domain.xmax, out=out[:, 0])
    np.clip(out[:, 1], domain.ymin, domain.ymax, out=out[:, 1])
    return out


def check_figure_weights(kind: str, weights: ArrayLike | None, n: int) -> FloatArray | None:
    """Weights ``(n,)`` for ``kind``: None for "voronoi", speeds (> 0) for "mw", power weights
    for "power"; ValueError naming what is wrong (the exact geometry's checks)."""
    if kind == "voronoi":
        return None
    return check_weights(kind, weights, n, name="weights")


# -- drawing blocks -------------------------------------------------------------------------


def arena_axes(ax: Axes, domain: Domain, *, margin: float = 0.04) -> None:
    """Equal-aspect axes over ``domain`` with a margin, labels in metres, the arena's edge."""
    ax.set_aspect("equal")
    ax.set_xlim(domain.xmin - margin, domain.xmax + margin)
    ax.set_ylim(domain.ymin - margin, domain.ymax + margin)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.add_patch(
        Rectangle(
            (domain.xmin, domain.ymin),
            domain.width,
            domain.height,
            fill=False,
            edgecolor="black",
            linewidth=1.5,
            zorder=5,
        )
    )


def density_image(
    density: Density, domain: Domain, resolution: tuple[int, int] = DENSITY_RESOLUTION
) -> FloatArray:
    """``phi`` at the pixel centres of ``resolution`` over ``domain``, shape ``(rows, cols)``,
    row 0 at ``ymin``."""
    X, Y = domain.grid(resolution).mesh()
    values = np.asarray(density(X, Y), dtype=float)
    if values.shape != X.shape or not np.all(np.isfinite(values)):
        raise ValueError("density must give finite values of the grid's shape")
    return values


def draw_density(
    ax: Axes, density: Density, domain: Domain, norm: Normalize | None = None
) -> AxesImage:
    """The density as the axes' background image (returned for a colour bar)."""
    values = density_image(density, domain)
    if norm is None:
        norm = Normalize(0.0, max(float(values.max()), 1e-12))
    return ax.imshow(
        values,
        origin="lower",
        extent=domain.as_tuple(),
        cmap=DENSITY_CMAP,
        norm=norm,
        interpolation="bilinear",
        zorder=0,
    )


def cell_tints(labels: IntArray, colors: FloatArray, alpha: float = CELL_ALPHA) -> FloatArray:
    """RGBA image ``(rows, cols, 4)`` of each pixel's owner colour at opacity ``alpha``."""
    rgba = colors[labels].copy()
    rgba[..., 3] = alpha
    return rgba


def loops_path(loops: Sequence[FloatArray]) -> MplPath:
    """One compound path of closed polylines ``(k, 2)`` (outer loops counter-clockwise, holes
    clockwise, as `CellBoundary.loops` gives them; the nonzero rule fills them right)."""
    vertices = []
    codes = []
    for loop in loops:
        vertices.append(loop)
        c = np.full(loop.shape[0], MplPath.LINETO, dtype=MplPath.code_type)
        c[0] = MplPath.MOVETO
        c[-1] = MplPath.CLOSEPOLY
        codes.append(c)
    return MplPath(np.concatenate(vertices), np.concatenate(codes))


def exact_loops(
    positions: FloatArray,
    kind: str,
    weights: FloatArray | None,
    domain: Domain,
    *,
    max_step: float | None = None,
) -> list[list[FloatArray]]:
    """Each robot's exact cell boundary as closed polylines ``(k, 2)`` (none for an empty
    cell), from `coverage_policies.exact`.

    ``max_step`` (m) bounds the spacing of points along arcs; by default 1/1000 of the
    domain's diagonal, far below a pixel of the figures.
    """
    step = max_step or math.hypot(domain.width, domain.height) / 1000.0
    cells = build_cells(positions, kind, weights, domain.as_tuple())  # type: ignore[arg-type]
    return [cell.loops(step) for cell in cells]


def exact_outlines(
    positions: FloatArray,
    kind: str,
    weights: FloatArray | None,
    domain: Domain,
    *,
    max_step: float | None = None,
) -> list[MplPath | None]:
    """`exact_loops` as one compound path per robot, None for an empty cell."""
    loops = exact_loops(positions, kind, weights, domain, max_step=max_step)
    return [loops_path(cell) if cell else None for cell in loops]


@dataclass(frozen=True, eq=False)
class PartitionDrawing:
    """What `draw_partition` put on the axes.

    Attributes
    ----------
    labels : (rows, cols) owner of each pixel of the fill (row 0 at ymin).
    outlines : one `PathPatch` per robot whose exact cell is not empty, in robot order.
    outline_robots : (K,) the robots those patches belong to.
    mass : (N,) each cell's mass on the fill grid.
    centroids : (N, 2) each cell's centroid on the fill grid.
    handles : legend handles of the robots' markers and the centroids.
    """

    labels: IntArray
    outlines: list[PathPatch]
    outline_robots: IntArray
    mass: FloatArray
    centroids: FloatArray
    handles: list[Line2D]


def draw_partition(
    ax: Axes,
    positions: FloatArray,
    density: Density,
    domain: Domain,
    *,
    kind: str,
    weights: FloatArray | None,
    colors: FloatArray | None = None,
    resolution: tuple[int, int] = FIGURE_RESOLUTION,
    classes: bool = True,
    centroids: bool = True,
) -> PartitionDrawing:
    """Cells (tinted fill from grid labels, exact outlines), robots marked and numbered from 1,
    and the cells' centroids.

    ``classes`` marks robots with a marker shape per distinct weight (speed for "mw", power
    weight for "power") and labels them for a legend.
    """
    n = positions.shape[0]
    colors = robot_colors(n) if colors is None else colors
    clipped = inside(positions, domain)
    part = GridPartitioner(domain, density, resolution).partition(
        clipped, kind, weights, labels=True
    )
    labels = part.labels
    assert labels is not None
    ax.imshow(
        cell_tints(labels, colors),
        origin="lower",
        extent=domain.as_tuple(),
        interpolation="nearest",
        zorder=1,
    )
    patches = []
    owners = []
    for i, path in enumerate(exact_outlines(clipped, kind, weights, domain)):
        if path is None:
            continue
        patch = PathPatch(path, facecolor="none", edgecolor="black", linewidth=1.4, zorder=3)
        ax.add_patch(patch)
        patches.append(patch)
        owners.append(i)
    if centroids:
        has_mass = part.mass > 0
        ax.scatter(
            part.centroid[has_mass, 0],
            part.centroid[has_mass, 1],
            marker="x",
            s=45,
            linewidths=2.0,
            color=colors[has_mass],
            zorder=6,
        )
    handles = draw_robots(ax, positions, colors, kind=kind, weights=weights if classes else None)
    if centroids:
        handles.append(_CENTROID_HANDLE)
    return PartitionDrawing(
        labels=labels,
        outlines=patches,
        outline_robots=np.array(owners, dtype=np.intp),
        mass=part.mass,
        centroids=part.centroid,
        handles=handles,
    )


def robot_classes(kind: str, weights: FloatArray | None, n: int) -> list[tuple[IntArray, str, str]]:
    """Groups of robots drawn with one marker: ``(indices, marker, legend label)``; one group
    per distinct weight (speed for "mw", power weight for "power") when there are few."""
    if weights is None or np.unique(weights).size > len(_CLASS_MARKERS):
        return [(np.arange(n), "o", "robot (number = index from 1)")]
    unit = "m/s" if kind == "mw" else "m"
    symbol = "v" if kind == "mw" else "w"
    return [
        (np.flatnonzero(weights == w), _CLASS_MARKERS[k], f"robot, {symbol} = {w:.3g} {unit}")
        for k, w in enumerate(np.unique(weights))
    ]


def draw_robots(
    ax: Axes,
    positions: FloatArray,
    colors: FloatArray,
    *,
    kind: str = "voronoi",
    weights: FloatArray | None = None,
) -> list[Line2D]:
    """Robots as coloured markers with black edges, numbered from 1; one marker shape per
    distinct weight when ``weights`` are given. Returns legend handles (neutral colour)."""
    handles = []
    for idx, marker, label in robot_classes(kind, weights, positions.shape[0]):
        ax.scatter(
            positions[idx, 0],
            positions[idx, 1],
            s=140,
            marker=marker,
            c=colors[idx],
            edgecolors="black",
            linewidths=1.3,
            zorder=7,
        )
        handles.append(_marker_handle(marker, label))
    for i, (x, y) in enumerate(positions):
        ax.annotate(
            str(i + 1),
            (x, y),
            xytext=(7, 7),
            textcoords="offset points",
            fontsize=11,
            fontweight="bold",
            zorder=8,
            path_effects=_NUMBER_EFFECTS,
        )
    return handles


def _marker_handle(marker: str, label: str) -> Line2D:
    return Line2D(
        [], [], marker=marker, linestyle="none", markersize=11, markerfacecolor="white",
        markeredgecolor="black", markeredgewidth=1.3, label=label,
    )  # fmt: skip


_CENTROID_HANDLE = Line2D(
    [], [], marker="x", linestyle="none", markersize=8, mew=2, color="0.2", label="cell centroid"
)


def _outline_handle(kind: str) -> Line2D:
    shape = " (circular arcs)" if kind == "mw" else ""
    return Line2D([], [], color="black", linewidth=1.4, label=f"{KIND_NAMES[kind]} cell{shape}")


def _legend_below(fig: Figure, handles: Sequence[Artist]) -> None:
    fig.legend(handles=list(handles), loc="outside lower center", ncol=min(len(handles), 5))


def _sentence(text: str) -> str:
    return text[:1].upper() + text[1:]


# -- figures --------------------------------------------------------------------------------


def figure_partition(
    path: str | os.PathLike[str],
    positions: ArrayLike,
    density: Density | object,
    domain: Domain | Sequence[float] | None,
    *,
    kind: str,
    weights: ArrayLike | None = None,
    title: str | None = None,
) -> Path:
    """Fig. 1 (``kind="voronoi"``) / Fig. 2 (``kind="mw"``, ``weights`` = speeds) / power
    (``weights`` = the power weights w_i): the cells of ``positions`` ``(N, 2)`` over the
    density, with the robots numbered and the cells' centroids.

    Returns ``path`` (a `Path`), where the PNG of `FIGURE_SIZE` pixels is written.
    """
    dom = Domain.from_any(domain)
    p = check_positions(positions)
    phi = as_density(density)
    kind = check_kind(kind)
    w = check_figure_weights(kind, weights, p.shape[0])
    fig = new_figure()
    ax = fig.add_subplot()
    arena_axes(ax, dom)
    image = draw_density(ax, phi, dom)
    drawing = draw_partition(ax, p, phi, dom, kind=kind, weights=w)
    fig.colorbar(image, ax=ax, label=DENSITY_LABEL, shrink=0.85)
    ax.set_title(title or f"{_sentence(KIND_NAMES[kind])} cells of {p.shape[0]} robots")
    _legend_below(fig, [_outline_handle(kind), *drawing.handles])
    return save_figure(fig, path)


def apollonius_circle(
    p_slow: ArrayLike, p_fast: ArrayLike, v_slow: float, v_fast: float
) -> tuple[FloatArray, float]:
    """Lemma 1: centre ``(2,)`` and radius of the MW bisector of a slower robot (``v_slow <
    v_fast``), the circle whose inside the slower robot owns (Lemma 2)."""
    pi = np.asarray(p_slow, dtype=float)
    pj = np.asarray(p_fast, dtype=float)
    if not 0 < v_slow < v_fast:
        raise ValueError(f"speeds must satisfy 0 < v_slow < v_fast, got {v_slow}, {v_fast}")
    d2 = v_fast**2 - v_slow**2
    centre = (v_fast**2 * pi - v_slow**2 * pj) / d2
    radius = v_slow * v_fast * float(np.linalg.norm(pi - pj)) / d2
    return centre, radius


def figure_two_robots(
    path: str | os.PathLike[str],
    positions: ArrayLike,
    speeds: ArrayLike,
    domain: Domain | Sequence[float] | None,
) -> Path:
    """Fig. 3: the MW cells of two robots (``positions`` ``(2, 2)``, ``speeds`` ``(2,)``), the
    Apollonius circle of Lemma 1 drawn whole and its centre, and which robot is slower (it owns
    the disk, Lemma 2). Equal speeds give the straight bisector of standard Voronoi."""
    dom = Domain.from_any(domain)
    p = check_positions(positions)
    if p.shape[0] != 2:
        raise ValueError(f"positions must have shape (2, 2), got shape {p.shape}")
    v = check_figure_weights("mw", speeds, 2)
    assert v is not None
    if np.allclose(p[0], p[1]):
        raise ValueError(f"positions must be two distinct points, got {p.tolist()}")
    fig = new_figure()
    ax = fig.add_subplot()
    arena_axes(ax, dom)
    drawing = draw_partition(ax, p, Uniform(1.0), dom, kind="mw", weights=v, centroids=False)
    ax.plot(p[:, 0], p[:, 1], color="0.35", linewidth=1.0, linestyle=":", zorder=2)
    handles: list[Artist] = [_outline_handle("mw")]
    if v[0] == v[1]:
        ax.set_title(f"MW cells of two robots with equal speeds ({v[0]:.3g} m/s): a straight line")
    else:
        slow, fast = (0, 1) if v[0] < v[1] else (1, 0)
        centre, radius = apollonius_circle(p[slow], p[fast], v[slow], v[fast])
        ax.add_patch(
            Circle(
                centre, radius, fill=False, linestyle="--", linewidth=2.2, color="tab:red", zorder=4
            )
        )
        ax.plot(*centre, marker="+", markersize=16, mew=2.5, color="tab:red", zorder=4)
        ratio = v[fast] / v[slow]
        ax.text(
            0.015,
            0.975,
            f"robot {slow + 1} is slower ({v[slow]:.3g} m/s against {v[fast]:.3g} m/s):\n"
            f"it owns the inside of the Apollonius circle (Lemma 2)",
            transform=ax.transAxes,
            va="top",
            fontsize=12,
            zorder=9,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.9},
        )
        ax.set_title(f"MW cells of two robots, speed ratio {ratio:.3g}:1 (Fig. 3)")
        handles += [
            Line2D(
                [], [], color="tab:red", linestyle="--", linewidth=2.2,
                label=f"Apollonius circle (Lemma 1), radius {radius:.3g} m",
            ),
            Line2D(
                [], [], color="tab:red", marker="+", markersize=12, linestyle="none", mew=2.5,
                label="its centre",
            ),
        ]  # fmt: skip
    _legend_below(fig, [*handles, *drawing.handles])
    return save_figure(fig, path)


def _panel_grid(n: int) -> tuple[int, int]:
    if n <= 2:
        return 1, n
    cols = 2 if n <= 4 else 3
    return math.ceil(n / cols), cols


def figure_formations(
    path: str | os.PathLike[str],
    finals: Mapping[str, ArrayLike],
    cells: Mapping[str, tuple[str, ArrayLike | None]],
    density: Density | object,
    domain: Domain | Sequence[float] | None,
) -> Path:
    """Fig. 5: one panel per policy of ``finals`` (name -> final positions ``(N, 2)``), each
    with its own partition ``cells[name] = (kind, weights)`` over the density."""
    if not finals:
        raise ValueError("finals must hold at least one policy")
    missing = [name for name in finals if name not in cells]
    if missing:
        raise ValueError(f"cells has no (kind, weights) for policies {missing}")
    dom = Domain.from_any(domain)
    phi = as_density(density)
    checked = []
    for name, positions in finals.items():
        p = check_positions(positions, name=f"finals[{name!r}]")
        kind, weights = cells[name]
        kind = check_kind(kind)
        checked.append((name, p, kind, check_figure_weights(kind, weights, p.shape[0])))
    peak = float(density_image(phi, dom).max())
    norm = Normalize(0.0, max(peak, 1e-12))
    rows, cols = _panel_grid(len(checked))
    fig = new_figure()
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    image = None
    for ax, (name, p, kind, w) in zip(axes, checked, strict=False):
        arena_axes(ax, dom)
        image = draw_density(ax, phi, dom, norm)
        draw_partition(ax, p, phi, dom, kind=kind, weights=w, classes=False)
        known = name in POLICY_NAMES
        ax.set_title(policy_name(name) if known else f"{name} ({KIND_NAMES[kind]} cells)")
    spare = axes[len(checked) :]
    for ax in spare:
        ax.set_axis_off()
    handles = [
        Line2D([], [], color="black", linewidth=1.4, label="cell boundary (exact)"),
        _marker_handle("o", "robot (number = index from 1)"),
        _CENTROID_HANDLE,
    ]
    fig.colorbar(image, ax=list(axes[: len(checked)]), label=DENSITY_LABEL, shrink=0.8)
    if spare.size:
        spare[0].legend(handles=handles, loc="center", fontsize=12, frameon=False)
    else:
        fig.legend(handles=handles, loc="outside lower center", ncol=3)
    fig.suptitle("Final formations of the controllers over the density (Fig. 5)")
    return save_figure(fig, path)


def figure_target_sets(
    path: str | os.PathLike[str],
    target_sets: Sequence[ArrayLike],
    density: Density | object,
    domain: Domain | Sequence[float] | None,
) -> Path:
    """Fig. 6: the target sets (each ``(M, 2)``) over the density, one colour and marker per
    set."""
    if len(target_sets) == 0:
        raise ValueError("target_sets must hold at least one set")
    sets = []
    for k, targets in enumerate(target_sets):
        q = np.asarray(targets, dtype=float)
        if q.ndim != 2 or q.shape[1] != 2 or q.shape[0] < 1:
            raise ValueError(f"target_sets[{k}] must have shape (M, 2), M >= 1, got {q.shape}")
        if not np.all(np.isfinite(q)):
            raise ValueError(f"target_sets[{k}] must be finite")
        sets.append(q)
    dom = Domain.from_any(domain)
    phi = as_density(density)
    fig = new_figure()
    ax = fig.add_subplot()
    arena_axes(ax, dom)
    image = draw_density(ax, phi, dom)
    palette = ("tab:red", "tab:blue", "tab:green", "tab:purple", "tab:orange", "tab:brown")
    for k, q in enumerate(sets):
        many = q.shape[0] > 2000
        ax.scatter(
            q[:, 0],
            q[:, 1],
            s=2 if many else 30,
            marker="." if many else _CLASS_MARKERS[k % len(_CLASS_MARKERS)],
            color=palette[k % len(palette)],
            edgecolors="none" if many else "black",
            linewidths=0.5,
            alpha=0.5 if many else 0.9,
            rasterized=many,
            zorder=3,
            label=f"set {k + 1}: {q.shape[0]:,} targets",
        )
    fig.colorbar(image, ax=ax, label=DENSITY_LABEL, shrink=0.85)
    noun = "set" if len(sets) == 1 else "sets"
    ax.set_title(f"{len(sets)} target {noun} drawn from the density (Fig. 6)")
    _legend_below(fig, ax.get_legend_handles_labels()[0])
    return save_figure(fig, path)


def figure_costs(path: str | os.PathLike[str], costs: Mapping[str, ArrayLike], dt: float) -> Path:
    """Each policy's own cost (H, H_p or H_v: different functionals) against time, one line
    per policy, each normalised to its first value so their decay compares; a log scale when
    every value is positive and they span more than a factor 10 (the axis label says which).

    ``costs`` maps a policy name to ``(T+1,)`` values at ``t = k dt`` (``dt`` in seconds).
    """
    if not (isinstance(dt, (int, float)) and math.isfinite(dt) and dt > 0):
        raise ValueError(f"dt must be a positive number of seconds, got {dt!r}")
    if not costs:
        raise ValueError("costs must hold at least one policy")
    series = []
    for name, values in costs.items():
        c = np.asarray(values, dtype=float)
        if c.ndim != 1 or c.size < 1:
            raise ValueError(f"costs[{name!r}] must have shape (T+1,), got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError(f"costs[{name!r}] must be finite")
        if c[0] == 0:
            raise ValueError(f"costs[{name!r}][0] is 0: cannot normalise to the first value")
        series.append((name, c / abs(c[0])))
    positive = all(np.all(c > 0) for _, c in series)
    span = max(c.max() for _, c in series) / min(c.min() for _, c in series) if positive else 0
    log = positive and span > 10
    fig = new_figure()
    ax = fig.add_subplot()
    for k, (name, c) in enumerate(series):
        t = np.arange(c.size) * dt
        color = policy_color(name, k)
        ax.plot(t, c, color=color, linewidth=2.0, label=f"{policy_name(name)} ({t[-1]:.1f} s)")
        ax.plot(t[-1], c[-1], marker="o", color=color)
    if log:
        ax.set_yscale("log")
        if span < 1e3:  # a decade or two: label the minor ticks too
            plain = FuncFormatter(lambda value, _: f"{value:g}")
            ax.yaxis.set_major_formatter(plain)
            ax.yaxis.set_minor_formatter(plain)
    scale = "log scale" if log else "linear scale"
    denominator = "H(0)" if positive else "|H(0)|"
    ax.set_ylabel(f"cost H(t) / {denominator} ({scale})")
    ax.set_xlabel("time t (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Each controller's own cost against time (normalised to its start)")
    ax.legend(title="policy (time to stop)")
    return save_figure(fig, path)


def figure_time_distributions(path: str | os.PathLike[str], times: Mapping[str, ArrayLike]) -> Path:
    """Distribution of the time to reach a target, per policy (``times[name]`` ``(M,)``, s):
    histograms on shared bins (left) and empirical CDFs (right), with each policy's mean
    (dashed) and 95th percentile (dotted, `numpy.percentile` linear, as the metrics) marked."""
    if not times:
        raise ValueError("times must hold at least one policy")
    data = []
    for name, values in times.items():
        t = np.asarray(values, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f"times[{name!r}] must have shape (M,), M >= 1, got {t.shape}")
        if not np.all(np.isfinite(t)) or np.any(t < 0):
            raise ValueError(f"times[{name!r}] must be finite and nonnegative")
        data.append((name, t))
    top = max(float(np.percentile(t, 99.5)) for _, t in data)
    top = top if top > 0 else 1.0
    bins = np.linspace(0.0, top, 61)
    fig = new_figure()
    hist_ax, cdf_ax = fig.subplots(1, 2)
    for k, (name, t) in enumerate(data):
        color = policy_color(name, k)
        mean = float(t.mean())
        p95 = float(np.percentile(t, 95))
        label = f"{policy_name(name)}: mean {mean:.3f} s, p95 {p95:.3f} s"
        hist_ax.hist(
            np.minimum(t, top), bins=bins, density=True, histtype="step", linewidth=2.0,
            color=color, label=label,
        )  # fmt: skip
        ordered = np.sort(t)
        ecdf = np.arange(1, ordered.size + 1) / ordered.size
        cdf_ax.step(ordered, ecdf, where="post", color=color, linewidth=2.0, label=label)
        for ax in (hist_ax, cdf_ax):
            ax.axvline(mean, color=color, linestyle="--", linewidth=1.2)
            ax.axvline(p95, color=color, linestyle=":", linewidth=1.6)
    m = data[0][1].size
    hist_ax.set_xlabel("time to reach a target (s)")
    hist_ax.set_ylabel("probability density (1/s)")
    hist_ax.set_title(f"Histogram ({m:,} targets; the last bin holds the tail)")
    cdf_ax.set_xlabel("time to reach a target (s)")
    cdf_ax.set_ylabel("fraction of targets reached")
    cdf_ax.set_xlim(0.0, top)
    cdf_ax.set_ylim(0.0, 1.01)
    cdf_ax.set_title("Empirical CDF")
    for ax in (hist_ax, cdf_ax):
        ax.grid(True, alpha=0.3)
    handles = cdf_ax.get_legend_handles_labels()[0]
    handles += [
        Line2D([], [], color="0.3", linestyle="--", label="mean"),
        Line2D([], [], color="0.3", linestyle=":", linewidth=1.6, label="95th percentile"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 3))
    fig.suptitle("Time for the responding robot to reach a target")
    return save_figure(fig, path)


# -- response -------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ResponseDrawing:
    """What `draw_response` put on a figure.

    Attributes
    ----------
    medians : policy -> median of its finite measured/predicted ratios, as written on its
        histogram (``np.nanmedian(result.ratios)``; NaN when it has none).
    counts : policy -> ``{"events", "captured", "ratios", "abandoned", "unserved"}``: events,
        events reached, finite ratios among them, events given up (no measured time) and
        events neither reached nor given up (the run stopped first).
    bins : (B+1,) the histograms' common bin edges; ratios outside are counted in the first or
        last bin (``clipped`` says how many).
    clipped : policy -> number of its ratios outside the bins' range.
    histogram_axes : one histogram per policy, in the order of ``responses``.
    scatter_axes : measured against predicted travel time.
    """

    medians: dict[str, float]
    counts: dict[str, dict[str, int]]
    bins: FloatArray
    clipped: dict[str, int]
    histogram_axes: list[Axes]
    scatter_axes: Axes


def check_responses(responses: Mapping[str, ResponseResult]) -> int:
    """The common event count M of ``responses`` (policy -> run); ValueError naming
    ``responses`` when it is empty or the runs' event counts differ, TypeError when a value is
    not a `ResponseResult`."""
    if not isinstance(responses, Mapping) or not responses:
        raise ValueError("responses must map at least one policy name to its ResponseResult")
    first = None
    for name, result in responses.items():
        if not isinstance(result, ResponseResult):
            raise TypeError(
                f"responses[{name!r}] must be a ResponseResult, got {type(result).__name__}"
            )
        m = result.events.shape[0]
        if first is None:
            first = (name, m)
        elif m != first[1]:
            raise ValueError(
                f"responses must all serve the same events: {name!r} has {m} events, "
                f"{first[0]!r} has {first[1]}"
            )
    assert first is not None
    return first[1]


def _ratio_bins(ratios: Sequence[FloatArray]) -> FloatArray:
    """Common bin edges: from below the least ratio (and 0.95) to above the 99th percentile
    (and 1.05), on a 0.05 grid, 10 to 40 bins."""
    finite = np.concatenate([r[np.isfinite(r)] for r in ratios])
    if finite.size == 0:
        return np.linspace(0.5, 1.5, 21)
    lo = min(math.floor(finite.min() * 20) / 20, 0.95)
    top = np.percentile(finite, 99) if finite.size >= 100 else finite.max()
    hi = max(math.ceil(top * 20) / 20, 1.05)
    most = max(int(np.isfinite(r).sum()) for r in ratios)
    return np.linspace(lo, hi, int(np.clip(round(2 * math.sqrt(most)), 10, 40)) + 1)


def draw_response(
    fig: Figure, responses: Mapping[str, ResponseResult], *, title: str = ""
) -> ResponseDrawing:
    """`figure_response` on ``fig``: one ratio histogram per policy down the left (common
    bins, ratio 1 drawn, the median dashed and written), measured against predicted travel
    time on the right (y = x drawn, abandoned events as x on the top edge at their predicted
    time)."""
    m = check_responses(responses)
    names = list(responses)
    ratios = [responses[name].ratios for name in names]
    bins = _ratio_bins(ratios)
    lo, hi = float(bins[0]), float(bins[-1])
    grid = fig.add_gridspec(len(names), 2, width_ratios=(1.15, 1.0))
    hist_axes: list[Axes] = []
    for k in range(len(names)):
        share = hist_axes[0] if hist_axes else None
        hist_axes.append(fig.add_subplot(grid[k, 0], sharex=share))
    scatter = fig.add_subplot(grid[:, 1])
    medians: dict[str, float] = {}
    counts: dict[str, dict[str, int]] = {}
    clipped: dict[str, int] = {}
    top = 0.0
    for k, (name, ax) in enumerate(zip(names, hist_axes, strict=True)):
        result = responses[name]
        color = policy_color(name, k)
        r = ratios[k][np.isfinite(ratios[k])]
        captured = result.captured
        abandoned = result.abandoned & ~captured
        count = {
            "events": m,
            "captured": int(captured.sum()),
            "ratios": int(r.size),
            "abandoned": int(abandoned.sum()),
            "unserved": int((~captured & ~abandoned).sum()),
        }
        counts[name] = count
        clipped[name] = int(np.sum((r < lo) | (r > hi)))
        median = float(np.median(r)) if r.size else math.nan
        medians[name] = median
        ax.hist(
            np.clip(r, lo, hi), bins=bins, color=color, alpha=0.55, edgecolor=color,
            linewidth=1.0,
        )  # fmt: skip
        ax.axvline(1.0, color="black", linewidth=1.4)
        lines = [f"{count['ratios']} ratios of {m} events"]
        if r.size:
            ax.axvline(median, color=color, linestyle="--", linewidth=2.2)
            lines.insert(0, f"median {median:.3f} (dashed)")
        else:
            lines.insert(0, "no event reached")
        lines.append(f"{count['abandoned']} abandoned (no measured time)")
        if count["unserved"]:
            lines.append(f"{count['unserved']} never reached (run stopped)")
        if clipped[name]:
            lines.append(f"{clipped[name]} outside [{lo:.2f}, {hi:.2f}], in the edge bins")
        ax.text(
            0.985, 0.94, "\n".join(lines), transform=ax.transAxes, ha="right", va="top",
            fontsize=9, bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
        )  # fmt: skip
        ax.set_title(policy_name(name), loc="left", fontsize=11, color=color)
        ax.set_ylabel("events")
        ax.yaxis.set_major_locator(MaxNLocator(integer=True))
        ax.grid(True, alpha=0.3)
        ok = captured & np.isfinite(result.measured) & np.isfinite(result.predicted)
        gave_up = abandoned & np.isfinite(result.predicted)
        shown = np.concatenate([result.measured[ok], result.predicted[ok | gave_up], [0.0]])
        top = max(top, float(shown.max()))
    for ax in hist_axes[:-1]:
        ax.tick_params(labelbottom=False)
    hist_axes[-1].set_xlim(lo, hi)
    hist_axes[-1].set_xlabel("measured / predicted travel time (1: as the d/v model says)")
    top = 1.06 * top if top > 0 else 1.0
    scatter.plot([0.0, top], [0.0, top], color="black", linewidth=1.2, zorder=2)
    any_abandoned = False
    for k, name in enumerate(names):
        result = responses[name]
        color = policy_color(name, k)
        count = counts[name]
        ok = result.captured & np.isfinite(result.measured) & np.isfinite(result.predicted)
        scatter.scatter(
            result.predicted[ok], result.measured[ok], s=40,
            marker=_CLASS_MARKERS[k % len(_CLASS_MARKERS)], color=color, edgecolors="black",
            linewidths=0.5, alpha=0.85, zorder=3,
            label=f"{policy_name(name)}: {count['captured']} reached, "
            f"{count['abandoned']} abandoned",
        )  # fmt: skip
        gave_up = result.abandoned & ~result.captured & np.isfinite(result.predicted)
        if gave_up.any():
            any_abandoned = True
            scatter.scatter(
                result.predicted[gave_up], np.full(int(gave_up.sum()), top), s=70, marker="x",
                color=color, linewidths=2.0, clip_on=False, zorder=4,
            )  # fmt: skip
    scatter.set_xlim(0.0, top)
    scatter.set_ylim(0.0, top)
    scatter.set_aspect("equal", adjustable="box")
    scatter.set_xlabel("predicted ||q - p|| / v from the responder at dispatch (s)")
    scatter.set_ylabel("measured time to the capture circle (s)")
    scatter.set_title("Measured against predicted travel time")
    scatter.grid(True, alpha=0.3)
    handles = scatter.get_legend_handles_labels()[0]
    handles.append(Line2D([], [], color="black", linewidth=1.2, label="measured = predicted"))
    if any_abandoned:
        handles.append(
            Line2D(
                [], [], color="0.3", marker="x", linestyle="none", markersize=8, mew=2,
                label="abandoned: x on the top edge",
            )
        )  # fmt: skip
    scatter.legend(handles=handles, loc="lower right", fontsize=9)
    fig.suptitle(title or f"Response to {m} events: measured travel time against d/v")
    return ResponseDrawing(
        medians=medians,
        counts=counts,
        bins=bins,
        clipped=clipped,
        histogram_axes=hist_axes,
        scatter_axes=scatter,
    )


def figure_response(
    path: str | os.PathLike[str],
    responses: Mapping[str, ResponseResult],
    *,
    title: str = "",
) -> Path:
    """Measured/predicted ratio histograms per policy (common bins, a line at 1, the median
    marked and written) and measured vs predicted travel time scatter (y = x line), per policy
    coloured with the module's policy colours; abandoned events shown apart (counted on each
    histogram and in the legend, marked x on the scatter's top edge), never silently dropped.

    ``responses`` maps a policy name to its `ResponseResult`; all serve the same events (the
    same count M, else ValueError naming ``responses``). ``title`` replaces the default
    suptitle. Returns ``path`` (a `Path`), where the PNG of `FIGURE_SIZE` pixels is written;
    `draw_response` draws it on a given figure and returns the medians it writes.
    """
    check_responses(responses)
    fig = new_figure()
    draw_response(fig, responses, title=title)
    return save_figure(fig, path)


__all__ = [
    "FIGURE_SIZE",
    "PartitionDrawing",
    "ResponseDrawing",
    "apollonius_circle",
    "check_figure_weights",
    "check_kind",
    "check_responses",
    "draw_density",
    "draw_partition",
    "draw_response",
    "draw_robots",
    "exact_loops",
    "exact_outlines",
    "figure_costs",
    "figure_formations",
    "figure_partition",
    "figure_response",
    "figure_target_sets",
    "figure_time_distributions",
    "figure_two_robots",
    "new_figure",
    "robot_colors",
    "save_figure",
    "written_atomically",
]
