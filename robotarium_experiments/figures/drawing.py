"""Drawing blocks the figures and the top-down videos share: the arena's axes, the density
background, cells (tinted fill from grid labels, exact outlines: the MW cells' circular
bisectors as smooth arcs), robots numbered from 1, and legend handles."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.lines import Line2D
from matplotlib.patches import PathPatch, Rectangle
from matplotlib.path import Path as MplPath
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.densities import Density
from coverage_policies.domain import Domain
from coverage_policies.exact import build_cells
from coverage_policies.kinds import CELL_KINDS, check_weights
from coverage_policies.partitions import GridPartitioner
from robotarium_experiments.figures.style import (
    CELL_ALPHA,
    CLASS_MARKERS,
    DENSITY_CMAP,
    DENSITY_RESOLUTION,
    FIGURE_RESOLUTION,
    KIND_NAMES,
    NUMBER_EFFECTS,
    OUTLINE_EFFECTS,
    OVER_DENSITY,
    robot_colors,
)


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
    return check_weights(kind, weights, n, kinds=CELL_KINDS)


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
    tint: bool = True,
    outline_color: str = "black",
) -> PartitionDrawing:
    """Cells (tinted fill from grid labels, exact outlines), robots marked and numbered from 1,
    and the cells' centroids.

    ``classes`` marks robots with a marker shape per distinct weight (speed for "mw", power
    weight for "power") and labels them for a legend. ``tint`` fills each cell with its
    robot's colour (over a density background the outlines alone read better: ``tint=False``
    with a light ``outline_color``).
    """
    n = positions.shape[0]
    colors = robot_colors(n) if colors is None else colors
    clipped = inside(positions, domain)
    part = GridPartitioner(domain, density, resolution).partition(
        clipped, kind, weights, labels=True
    )
    labels = part.labels
    assert labels is not None
    if tint:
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
        patch = PathPatch(path, facecolor="none", edgecolor=outline_color, linewidth=1.4, zorder=3)
        if outline_color == OVER_DENSITY:
            patch.set_path_effects(OUTLINE_EFFECTS)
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
        handles.append(CENTROID_HANDLE)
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
    if weights is None or np.unique(weights).size > len(CLASS_MARKERS):
        return [(np.arange(n), "o", "robot (number = index from 1)")]
    unit = "m/s" if kind == "mw" else "m"
    symbol = "v" if kind == "mw" else "w"
    return [
        (np.flatnonzero(weights == w), CLASS_MARKERS[k], f"robot, {symbol} = {w:.3g} {unit}")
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
        handles.append(marker_handle(marker, label))
    for i, (x, y) in enumerate(positions):
        ax.annotate(
            str(i + 1),
            (x, y),
            xytext=(7, 7),
            textcoords="offset points",
            fontsize=11,
            fontweight="bold",
            zorder=8,
            path_effects=NUMBER_EFFECTS,
        )
    return handles


def marker_handle(marker: str, label: str) -> Line2D:
    return Line2D(
        [], [], marker=marker, linestyle="none", markersize=11, markerfacecolor="white",
        markeredgecolor="black", markeredgewidth=1.3, label=label,
    )  # fmt: skip


CENTROID_HANDLE = Line2D(
    [], [], marker="x", linestyle="none", markersize=8, mew=2, color="0.2", label="cell centroid"
)


def outline_handle(kind: str, color: str = "black") -> Line2D:
    """The legend entry of ``kind``'s cell outlines drawn in ``color``."""
    shape = " (circular arcs)" if kind == "mw" else ""
    line = Line2D([], [], color=color, linewidth=1.4, label=f"{KIND_NAMES[kind]} cell{shape}")
    if color == OVER_DENSITY:
        line.set_path_effects(OUTLINE_EFFECTS)
    return line


def legend_below(fig: Figure, handles: Sequence[Artist]) -> None:
    fig.legend(handles=list(handles), loc="outside lower center", ncol=min(len(handles), 5))


def sentence(text: str) -> str:
    return text[:1].upper() + text[1:]
