"""The matplotlib view of the arena that ``show_figure=True`` draws.

On a machine without a display matplotlib falls back to a non-interactive canvas; the view
then keeps the artists up to date without rendering each step, so a script that saves the
figure gets the current picture and a headless run pays almost nothing.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.backends import BackendFilter, backend_registry
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle

from robotarium_sim.constants import ARENA, BODY_LENGTH, ROBOT_DIAMETER, WHEEL_RADIUS

_BODY_OUTLINE = 0.5 * np.array(
    [[-BODY_LENGTH, -ROBOT_DIAMETER], [BODY_LENGTH, -ROBOT_DIAMETER],
     [BODY_LENGTH, ROBOT_DIAMETER], [-BODY_LENGTH, ROBOT_DIAMETER]]
)  # fmt: skip
_WHEEL_OUTLINE = np.array(
    [[-WHEEL_RADIUS, -0.006], [WHEEL_RADIUS, -0.006], [WHEEL_RADIUS, 0.006], [-WHEEL_RADIUS, 0.006]]
)
_WHEEL_OFFSETS = np.array(
    [[0.0, 0.5 * ROBOT_DIAMETER + 0.006], [0.0, -0.5 * ROBOT_DIAMETER - 0.006]]
)


def _placed(outline: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Outline ``(V, 2)`` in the body frame -> world polygons ``(N, V, 2)``."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    rotation = np.stack((np.stack((c, -s), -1), np.stack((s, c), -1)), 1)  # (N, 2, 2)
    return np.einsum("nij,vj->nvi", rotation, outline) + poses[:2].T[:, None, :]


def is_interactive_backend() -> bool:
    """Whether matplotlib's backend draws on screen (not Agg, pdf, svg, ...)."""
    backend = plt.get_backend()
    return backend.lower() not in {
        name.lower() for name in backend_registry.list_builtin(BackendFilter.NON_INTERACTIVE)
    }


class ArenaFigure:
    """Arena and robots drawn top-down.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)
    arena : tuple of float
        ``(xmin, xmax, ymin, ymax)``.
    """

    def __init__(self, poses: np.ndarray, arena: tuple[float, float, float, float] = ARENA):
        self.figure, self.axes = plt.subplots()
        xmin, xmax, ymin, ymax = arena
        self.axes.set_axis_off()
        self.axes.set_aspect("equal")
        self.axes.add_patch(Rectangle((xmin, ymin), xmax - xmin, ymax - ymin, fill=False))
        self.axes.set_xlim(xmin - 0.1, xmax + 0.1)
        self.axes.set_ylim(ymin - 0.1, ymax + 0.1)
        self._bodies = PolyCollection([], facecolors="#FFD700", edgecolors="k", zorder=2)
        self._wheels = PolyCollection([], facecolors="k", zorder=2)
        self._headings = LineCollection([], colors="k", linewidths=1.0, zorder=3)
        for artist in (self._wheels, self._bodies, self._headings):
            self.axes.add_collection(artist)
        self.interactive = is_interactive_backend()
        self.update(poses)
        if self.interactive:
            plt.ion()
            plt.show()

    def draw_obstacles(self, segments: np.ndarray) -> None:
        """Draw line-segment obstacles ``(M, 2, 2)`` (``[segment, end, (x, y)]``) as the
        reference draws them: grey lines of width 4."""
        for (x1, y1), (x2, y2) in np.asarray(segments, dtype=float).reshape(-1, 2, 2):
            self.axes.add_line(Line2D([x1, x2], [y1, y2], linewidth=4, color="0.5"))

    def update(self, poses: np.ndarray) -> None:
        """Move the robots to ``poses`` ``(3, N)``; render only on an interactive canvas."""
        self._bodies.set_verts(_placed(_BODY_OUTLINE, poses))
        wheels = np.concatenate([_placed(_WHEEL_OUTLINE + off, poses) for off in _WHEEL_OFFSETS])
        self._wheels.set_verts(wheels)
        tip = poses[:2] + 0.5 * BODY_LENGTH * np.vstack((np.cos(poses[2]), np.sin(poses[2])))
        self._headings.set_segments(np.stack((poses[:2].T, tip.T), axis=1))
        if self.interactive:
            self.figure.canvas.draw_idle()
            self.figure.canvas.flush_events()

    def close(self) -> None:
        plt.close(self.figure)
