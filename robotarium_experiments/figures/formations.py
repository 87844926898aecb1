"""Where the controllers went: Fig. 5 (final formations over the density) and Fig. 6 (the
target sets)."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np
from matplotlib.colors import Normalize
from matplotlib.lines import Line2D
from numpy.typing import ArrayLike

from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.partitions import check_positions
from robotarium_experiments.figures.canvas import new_figure, save_figure
from robotarium_experiments.figures.drawing import (
    CENTROID_HANDLE,
    arena_axes,
    check_figure_weights,
    check_kind,
    density_image,
    draw_density,
    draw_partition,
    legend_below,
    marker_handle,
)
from robotarium_experiments.figures.style import (
    CLASS_MARKERS,
    DENSITY_LABEL,
    KIND_NAMES,
    POLICY_NAMES,
    policy_name,
)


def panel_grid(n: int) -> tuple[int, int]:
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
    rows, cols = panel_grid(len(checked))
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
        marker_handle("o", "robot (number = index from 1)"),
        CENTROID_HANDLE,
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
            marker="." if many else CLASS_MARKERS[k % len(CLASS_MARKERS)],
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
    legend_below(fig, ax.get_legend_handles_labels()[0])
    return save_figure(fig, path)
