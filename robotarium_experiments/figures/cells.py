"""Cells of given poses: Fig. 1 and 2 (standard and MW cells), the power diagram, and Fig. 3
(two robots and their Apollonius circle)."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.lines import Line2D
from matplotlib.patches import Circle
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import Density, Uniform, as_density
from coverage_policies.domain import Domain
from coverage_policies.kinds import CELL_KINDS, check_kind, check_positions
from robotarium_experiments.figures.canvas import new_figure, save_figure
from robotarium_experiments.figures.drawing import (
    arena_axes,
    check_figure_weights,
    draw_density,
    draw_partition,
    legend_below,
    outline_handle,
    sentence,
)
from robotarium_experiments.figures.style import (
    DENSITY_LABEL,
    KIND_NAMES,
    OVER_DENSITY,
)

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
    kind = check_kind(kind, CELL_KINDS)
    w = check_figure_weights(kind, weights, p.shape[0])
    fig = new_figure()
    ax = fig.add_subplot()
    arena_axes(ax, dom)
    image = draw_density(ax, phi, dom)
    drawing = draw_partition(
        ax, p, phi, dom, kind=kind, weights=w, tint=False, outline_color=OVER_DENSITY
    )
    fig.colorbar(image, ax=ax, label=DENSITY_LABEL, shrink=0.85)
    ax.set_title(title or f"{sentence(KIND_NAMES[kind])} cells of {p.shape[0]} robots")
    legend_below(fig, [outline_handle(kind, OVER_DENSITY), *drawing.handles])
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
    handles: list[Artist] = [outline_handle("mw")]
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
    legend_below(fig, [*handles, *drawing.handles])
    return save_figure(fig, path)


def paper_pair_layout(domain: Domain | Sequence[float] | None) -> FloatArray:
    """Positions ``(2, 2)`` of Fig. 3's two robots as the paper draws them: the faster (row
    0) on the left and the slower (row 1) on the right, a quarter of the domain's width apart
    on its horizontal centre line."""
    dom = Domain.from_any(domain)
    cx, cy = (dom.xmin + dom.xmax) / 2, (dom.ymin + dom.ymax) / 2
    half = dom.width / 8
    return np.array([[cx - half, cy], [cx + half, cy]])


def figure_lemma2(
    path: str | os.PathLike[str],
    p_slow: ArrayLike,
    p_fast: ArrayLike,
    v_slow: float,
    v_fast: float,
) -> Path:
    """Fig. 4: Lemma 2's argument drawn: the slower robot i at ``p_slow``, the faster robot j
    at ``p_fast`` (``(2,)`` each), the circle's centre c_i and radius r_i of Lemma 1, and the
    distance ||c_i - p_i||, which is at most r_i, so p_i (and the inside) is robot i's."""
    pi = check_positions(np.asarray(p_slow, dtype=float).reshape(1, 2), name="p_slow")[0]
    pj = check_positions(np.asarray(p_fast, dtype=float).reshape(1, 2), name="p_fast")[0]
    centre, radius = apollonius_circle(pi, pj, v_slow, v_fast)
    gap = float(np.linalg.norm(centre - pi))
    fig = new_figure()
    ax = fig.add_subplot()
    # The robots and the circle fill the view (the arena would leave them a corner).
    low = np.minimum(np.minimum(pi, pj), centre - radius) - 0.15
    high = np.maximum(np.maximum(pi, pj), centre + radius) + 0.15
    ax.set_aspect("equal")
    ax.set_xlim(low[0], high[0])
    ax.set_ylim(low[1], high[1] + 0.25 * (high[1] - low[1]))  # room for the formulas
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.add_patch(Circle(centre, radius, fill=True, facecolor="tab:red", alpha=0.08, zorder=1))
    ax.add_patch(Circle(centre, radius, fill=False, color="tab:red", linewidth=2.2, zorder=3))
    ax.plot([pj[0], pi[0]], [pj[1], pi[1]], color="0.4", linestyle=":", linewidth=1.2, zorder=2)
    # r_i drawn upwards from c_i, ||c_i - p_i|| along the line through the robots.
    top = centre + np.array([0.0, radius])
    ax.annotate(
        "", top, centre, arrowprops={"arrowstyle": "<->", "color": "tab:red", "lw": 2}, zorder=4
    )
    ax.text(
        centre[0] + 0.02, centre[1] + radius / 2, "$r_i$", color="tab:red", fontsize=18, zorder=5
    )
    ax.annotate(
        "", pi, centre, arrowprops={"arrowstyle": "<->", "color": "tab:blue", "lw": 2}, zorder=4
    )
    middle = (centre + pi) / 2
    ax.text(middle[0] - 0.02, middle[1] - 0.05, r"$\|c_i - p_i\|$", color="tab:blue", fontsize=16,
            ha="center", va="top", zorder=5)  # fmt: skip
    ax.plot(*centre, marker="+", markersize=16, mew=2.5, color="tab:red", zorder=5)
    ax.text(centre[0] + 0.015, centre[1] - 0.015, "$c_i$", color="tab:red", fontsize=18,
            va="top", zorder=5)  # fmt: skip
    for point, label, speed in ((pi, "i (slower)", v_slow), (pj, "j (faster)", v_fast)):
        ax.plot(*point, marker="o", markersize=12, color="0.2", zorder=6)
        ax.text(point[0], point[1] + 0.03, f"robot {label}, $p_{label[0]}$\n{speed:.3g} m/s",
                ha="center", va="bottom", fontsize=12, zorder=6)  # fmt: skip
    ax.text(
        0.015, 0.975,
        f"$c_i = (v_j^2 p_i - v_i^2 p_j) / (v_j^2 - v_i^2)$, $r_i = v_i v_j \\|p_i - p_j\\| /"
        f" (v_j^2 - v_i^2)$\n$\\|c_i - p_i\\|$ = {gap:.3f} m $\\leq$ $r_i$ = {radius:.3f} m: "
        "the slower robot owns the inside (Lemma 2)",
        transform=ax.transAxes, va="top", fontsize=12, zorder=9,
        bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.9},
    )  # fmt: skip
    ax.set_title("Lemma 2: centre and radius of the slower robot's circle (Fig. 4)")
    return save_figure(fig, path)
