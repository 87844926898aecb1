"""A figure of a fixed pixel size on its own Agg canvas, and its PNG written atomically.

No pyplot state, no display, nothing kept after a figure function returns. Each figure is
exactly its size in pixels (the layout engine fits the content inside; ``bbox_inches="tight"``
would change the size).
"""

from __future__ import annotations

import os
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from robotarium_experiments.figures.style import DPI, FIGURE_SIZE
from robotarium_experiments.outputs import atomic_path


def new_figure(size: tuple[int, int] = FIGURE_SIZE) -> Figure:
    """A `Figure` of exactly ``size`` pixels (width, height) on its own Agg canvas, with the
    constrained layout engine."""
    width, height = size
    fig = Figure(figsize=(width / DPI, height / DPI), dpi=DPI, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def save_figure(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Write ``fig`` as PNG at ``path`` at its own pixel size; return the path.

    Written to a temporary name beside ``path``, fsynced and renamed (`atomic_path`), so a
    crash leaves no half-written PNG. The directory must exist: it belongs to the caller (a
    run directory), so a missing one is a FileNotFoundError, not created.
    """
    target = Path(path)
    if not target.parent.is_dir():
        raise FileNotFoundError(f"path {str(target)!r}: directory {str(target.parent)!r} not found")
    with atomic_path(target) as tmp:
        fig.savefig(tmp, dpi=DPI, format="png")
    return Path(path)
