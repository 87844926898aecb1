"""Where the controllers went: Fig. 5 (final formations over the density, with trajectories),
all trajectories from the common start in one view, and Fig. 6 (the target sets)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.kinds import CELL_KINDS, check_kind, check_positions
from robotarium_experiments.figures.canvas import new_figure, save_figure
from robotarium_experiments.figures.drawing import (
    arena_axes,
    check_figure_weights,
    density_image,
    draw_density,
    draw_partition,
    legend_below,
    marker_handle,
)
from robotarium_experiments.figures.style import (
    DENSITY_LABEL,
    KIND_NAMES,
    NUMBER_EFFECTS,
    OUTLINE_EFFECTS,
    OVER_DENSITY,
    PATH_EFFECTS,
    POLICY_NAMES,
    policy_color,
    policy_name,
    robot_colors,
)


def panel_grid(n: int) -> tuple[int, int]:
    if n <= 2:
        return 1, n
    cols = 2 if n <= 4 else 3
    return math.ceil(n / cols), cols


def check_trajectories(
    trajectories: Mapping[str, ArrayLike] | None, names: Sequence[str], n: int
) -> dict[str, FloatArray]:
    """``trajectories[name]`` ``(T+1, N, 2)`` for each of ``names`` (none: an empty dict);
    ValueError naming the policy whose array is missing or misshaped."""
    if trajectories is None:
        return {}
    out = {}
    for name in names:
        if name not in trajectories:
            raise ValueError(f"trajectories has no entry for policy {name!r}")
        t = np.asarray(trajectories[name], dtype=float)
        if t.ndim != 3 or t.shape[1:] != (n, 2) or t.shape[0] < 1:
            raise ValueError(f"trajectories[{name!r}] must have shape (T+1, {n}, 2), got {t.shape}")
        if not np.all(np.isfinite(t)):
            raise ValueError(f"trajectories[{name!r}] must be finite")
        out[name] = t
    return out


def draw_paths(ax: Axes, paths: FloatArray, colors: FloatArray | str, *, width: float) -> None:
    """Each robot's path ``paths[:, i]`` (``(T+1, N, 2)``), in its colour with a white edge."""
    for i in range(paths.shape[1]):
        color = colors if isinstance(colors, str) else colors[i]
        ax.plot(
            paths[:, i, 0],
            paths[:, i, 1],
            color=color,
            linewidth=width,
            solid_capstyle="round",
            zorder=4,
            path_effects=PATH_EFFECTS,
        )


def draw_starts(ax: Axes, start: FloatArray, colors: FloatArray | str) -> None:
    """The initial configuration: hollow circles in the robots' colours."""
    ax.scatter(
        start[:, 0],
        start[:, 1],
        s=90,
        marker="o",
        facecolors="white",
        edgecolors=colors,
        linewidths=2.2,
        zorder=6,
    )


START_HANDLE = Line2D(
    [], [], marker="o", linestyle="none", markersize=9, markerfacecolor="white",
    markeredgecolor="0.2", markeredgewidth=2.2, label="initial configuration (Fig. 1)",
)  # fmt: skip


def figure_formations(
    path: str | os.PathLike[str],
    finals: Mapping[str, ArrayLike],
    cells: Mapping[str, tuple[str, ArrayLike | None]],
    density: Density | object,
    domain: Domain | Sequence[float] | None,
    *,
    trajectories: Mapping[str, ArrayLike] | None = None,
) -> Path:
    """Fig. 5: one panel per policy of ``finals`` (name -> final positions ``(N, 2)``), each
    with its own partition ``cells[name] = (kind, weights)`` over the density (blue low,
    yellow high). With ``trajectories`` (name -> ``(T+1, N, 2)``, the first row the common
    start) each robot's path and the initial configuration are drawn too.

    The cells' centroids are not marked: at convergence they lie under the robots.
    """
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
        kind = check_kind(kind, CELL_KINDS)
        checked.append((name, p, kind, check_figure_weights(kind, weights, p.shape[0])))
    n = checked[0][1].shape[0]
    paths = check_trajectories(trajectories, list(finals), n)
    peak = float(density_image(phi, dom).max())
    norm = Normalize(0.0, max(peak, 1e-12))
    rows, cols = panel_grid(len(checked))
    fig = new_figure()
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    image = None
    colors = robot_colors(n)
    for ax, (name, p, kind, w) in zip(axes, checked, strict=False):
        arena_axes(ax, dom)
        image = draw_density(ax, phi, dom, norm)
        draw_partition(
            ax, p, phi, dom, kind=kind, weights=w, classes=False, centroids=False, tint=False,
            outline_color=OVER_DENSITY,
        )  # fmt: skip
        if name in paths:
            draw_paths(ax, paths[name], colors, width=1.6)
            draw_starts(ax, paths[name][0], colors)
        known = name in POLICY_NAMES
        ax.set_title(policy_name(name) if known else f"{name} ({KIND_NAMES[kind]} cells)")
    spare = axes[len(checked) :]
    for ax in spare:
        ax.set_axis_off()
    boundary = Line2D([], [], color=OVER_DENSITY, linewidth=1.4, label="cell boundary (exact)")
    boundary.set_path_effects(OUTLINE_EFFECTS)
    handles = [boundary, marker_handle("o", "final position (number = robot, from 1)")]
    if paths:
        trail = Line2D([], [], color="0.35", linewidth=1.6, label="trajectory")
        trail.set_path_effects(PATH_EFFECTS)
        handles += [trail, START_HANDLE]
    fig.colorbar(image, ax=list(axes[: len(checked)]), label=DENSITY_LABEL, shrink=0.8)
    if spare.size:
        spare[0].legend(handles=handles, loc="center", fontsize=12, frameon=False)
    else:
        fig.legend(handles=handles, loc="outside lower center", ncol=len(handles))
    fig.suptitle("Final formations of the controllers over the density (Fig. 5)")
    return save_figure(fig, path)


def figure_trajectories(
    path: str | os.PathLike[str],
    trajectories: Mapping[str, ArrayLike],
    density: Density | object,
    domain: Domain | Sequence[float] | None,
) -> Path:
    """Every controller's trajectories from the common start in one view: a colour per
    controller, its final positions filled, the shared start hollow and numbered, over a faint
    density. ``trajectories`` maps a policy to ``(T+1, N, 2)``; all share the first row."""
    if not trajectories:
        raise ValueError("trajectories must hold at least one policy")
    names = list(trajectories)
    first = np.asarray(trajectories[names[0]], dtype=float)
    n = first.shape[1] if first.ndim == 3 else 0
    paths = check_trajectories(trajectories, names, n)
    start = paths[names[0]][0]
    for name in names[1:]:
        if not np.allclose(paths[name][0], start, atol=1e-9):
            raise ValueError(
                f"trajectories[{name!r}] starts elsewhere than {names[0]!r}: not a common start"
            )
    dom = Domain.from_any(domain)
    phi = as_density(density)
    fig = new_figure()
    ax = fig.add_subplot()
    arena_axes(ax, dom)
    image = draw_density(ax, phi, dom)
    image.set_alpha(0.45)
    handles: list[Artist] = []
    for k, name in enumerate(names):
        color = policy_color(name, k)
        draw_paths(ax, paths[name], color, width=2.0)
        end = paths[name][-1]
        ax.scatter(end[:, 0], end[:, 1], s=70, color=color, edgecolors="black", zorder=7)
        steps = paths[name].shape[0] - 1
        handles.append(
            Line2D([], [], color=color, linewidth=2.0, marker="o", markeredgecolor="black",
                   label=f"{policy_name(name)} ({steps} steps)")
        )  # fmt: skip
    draw_starts(ax, start, "0.15")
    for i, (x, y) in enumerate(start):
        ax.annotate(
            str(i + 1), (x, y), xytext=(7, 7), textcoords="offset points", fontsize=11,
            fontweight="bold", zorder=8, path_effects=NUMBER_EFFECTS,
        )  # fmt: skip
    handles.append(START_HANDLE)
    ax.set_title("Trajectories of the controllers from the common start")
    legend_below(fig, handles)
    return save_figure(fig, path)


def figure_target_sets(
    path: str | os.PathLike[str],
    target_sets: Sequence[ArrayLike],
    density: Density | object,
    domain: Domain | Sequence[float] | None,
) -> Path:
    """Fig. 6: one panel per target set (each ``(M, 2)``), its targets as red dots over the
    density."""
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
    peak = float(density_image(phi, dom).max())
    norm = Normalize(0.0, max(peak, 1e-12))
    rows, cols = panel_grid(len(sets))
    fig = new_figure()
    axes = fig.subplots(rows, cols, squeeze=False).ravel()
    image = None
    for k, (ax, q) in enumerate(zip(axes, sets, strict=False)):
        arena_axes(ax, dom)
        image = draw_density(ax, phi, dom, norm)
        many = q.shape[0] > 2000
        ax.scatter(
            q[:, 0],
            q[:, 1],
            s=2 if many else 14,
            color="red",
            edgecolors="none",
            alpha=0.6 if many else 1.0,
            rasterized=many,
            zorder=3,
        )
        ax.set_title(f"Case {k + 1}: {q.shape[0]:,} targets")
    for ax in axes[len(sets) :]:
        ax.set_axis_off()
    fig.colorbar(image, ax=list(axes[: len(sets)]), label=DENSITY_LABEL, shrink=0.8)
    noun = "set" if len(sets) == 1 else "sets"
    fig.suptitle(f"{len(sets)} target {noun} drawn from the density, as red dots (Fig. 6)")
    return save_figure(fig, path)
