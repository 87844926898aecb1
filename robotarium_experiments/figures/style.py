"""The figures' fixed sizes, colour maps, names and colours of robots and policies."""

from __future__ import annotations

import numpy as np
from matplotlib import colormaps
from matplotlib import patheffects as pe
from matplotlib.colors import to_rgba

from coverage_policies.array_types import FloatArray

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

#: The paper's Fig. 5 colours: blue for low density, yellow for high (viridis).
DENSITY_CMAP = colormaps["viridis"]
#: Cell boundaries and trajectories over the density: light, so they read on dark blue,
#: with a dark edge, so they read on yellow and in a white legend too.
OVER_DENSITY = "white"
OUTLINE_EFFECTS = [pe.Stroke(linewidth=2.8, foreground="0.15"), pe.Normal()]
#: Trajectories: a white edge, so a robot's colour reads over the density.
PATH_EFFECTS = [pe.Stroke(linewidth=3.2, foreground="white"), pe.Normal()]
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
SPARE_COLORS = ("tab:red", "tab:purple", "tab:brown", "tab:pink", "tab:olive", "tab:cyan")
CLASS_MARKERS = ("o", "s", "^", "D", "v", "p", "h")
NUMBER_EFFECTS = [pe.withStroke(linewidth=3, foreground="white")]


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
    return POLICY_COLORS.get(name, SPARE_COLORS[index % len(SPARE_COLORS)])


def policy_name(name: str) -> str:
    """Display name of policy ``name``."""
    return POLICY_NAMES.get(name, name)
