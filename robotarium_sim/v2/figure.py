"""The matplotlib view V2.0.0 draws with ``show_figure=True``: the arena, GTernal robots with
their LED, distance-sensor endpoints and rays, obstacles.

Scripts draw on it through ``r._fig`` and ``r._axes_handle``, so its frame is V2's: a figure
sized to the arena plus 0.05 m on each side at 2.5 inches per metre, equal aspect, axes off,
margins of 1 %. As the classic view does, it renders each step only on an interactive canvas;
off-screen it keeps the artists current, so a script that saves the figure gets the picture.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colormaps
from matplotlib.collections import LineCollection, PolyCollection
from matplotlib.colors import Colormap
from matplotlib.patches import Rectangle

from robotarium_sim.figure import is_interactive_backend

#: Space around the arena, metres, and the figure's inches per metre.
VIEW_PADDING = 0.05
INCHES_PER_METRE = 2.5

# The GTernal's outline in its body frame (x forward, y left, origin at the axle), metres,
# from its published dimensions: 0.11 m over the wheels, 0.095 m from the flat rear to the
# front of the arched nose, wheels of radius 0.016 m and width 0.008 m.
_WHEEL_WIDTH = 0.008
_BODY_WIDTH = 0.110 - _WHEEL_WIDTH
_NOSE_RADIUS = _BODY_WIDTH / 2
_REAR = -0.016
_SHOULDER = _REAR + 0.095 - _NOSE_RADIUS
_arc = np.linspace(-np.pi / 2, np.pi / 2, 24)
BODY_OUTLINE = np.vstack(
    (
        [[_REAR, _BODY_WIDTH / 2], [_REAR, -_BODY_WIDTH / 2]],
        np.column_stack((_SHOULDER + _NOSE_RADIUS * np.cos(_arc), _NOSE_RADIUS * np.sin(_arc))),
    )
)
_wheel = np.array([[-0.016, -0.004], [0.016, -0.004], [0.016, 0.004], [-0.016, 0.004]])
WHEEL_OUTLINES = np.stack(
    [_wheel + np.array([0.0, side * (_BODY_WIDTH + _WHEEL_WIDTH) / 2]) for side in (1, -1)]
)
#: The LED, a 16 mm square at the front right.
LED_OUTLINE = np.array(
    [[-0.008, -0.008], [0.008, -0.008], [0.008, 0.008], [-0.008, 0.008]]
) + np.array([_SHOULDER + 0.5 * _NOSE_RADIUS, -0.28 * _BODY_WIDTH])
BODY_COLOUR = np.array([179, 163, 105]) / 255.0
WHEEL_COLOUR = (0.2, 0.2, 0.2)


def placed(outline: np.ndarray, poses: np.ndarray) -> np.ndarray:
    """Outline ``(V, 2)`` in the body frame -> world polygons ``(N, V, 2)`` at ``poses``
    ``(3, N)``."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    rotation = np.stack((np.stack((c, -s), -1), np.stack((s, c), -1)), 1)  # (N, 2, 2)
    return np.einsum("nij,vj->nvi", rotation, outline) + poses[:2].T[:, None, :]


class GTernalFigure:
    """The V2 arena view.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)
    boundaries : numpy.ndarray, shape (4,)
        ``[xmin, xmax, ymin, ymax]``.
    obstacles : numpy.ndarray, shape (M, 2, 2), optional
        Segments, ``obstacles[m, k]`` the ``(x, y)`` of end ``k`` (V2's layout).
    show_arena_boundaries, show_robot_patches, show_obstacles : bool
    show_distance_endpoints, show_distance_rays : bool
        Draw the sensor readings (with distance sensors on).
    distance_sensors : bool
        Whether the robots carry distance sensors.

    Attributes
    ----------
    figure, axes : matplotlib Figure and Axes
        What V2 calls ``_fig`` and ``_axes_handle``.
    colormap : matplotlib.colors.Colormap
        ``tab20``, the robots' colours (``robot_colormap()``).
    """

    def __init__(
        self,
        poses: np.ndarray,
        boundaries: np.ndarray,
        *,
        obstacles: np.ndarray | None = None,
        show_arena_boundaries: bool = True,
        show_robot_patches: bool = True,
        show_obstacles: bool = True,
        show_distance_endpoints: bool = True,
        show_distance_rays: bool = False,
        distance_sensors: bool = False,
    ) -> None:
        xmin, xmax, ymin, ymax = (float(b) for b in boundaries)
        size = (
            INCHES_PER_METRE * (xmax - xmin + 2 * VIEW_PADDING),
            INCHES_PER_METRE * (ymax - ymin + 2 * VIEW_PADDING),
        )
        self.figure, self.axes = plt.subplots(figsize=size)
        self.colormap: Colormap = colormaps["tab20"]
        axes = self.axes
        axes.set_aspect("equal")
        axes.set_xlim(xmin - VIEW_PADDING, xmax + VIEW_PADDING)
        axes.set_ylim(ymin - VIEW_PADDING, ymax + VIEW_PADDING)
        axes.axis("off")
        if show_arena_boundaries:
            axes.add_patch(
                Rectangle(
                    (xmin, ymin), xmax - xmin, ymax - ymin, linewidth=2, edgecolor="k",
                    facecolor="none",
                )
            )  # fmt: skip
        n = poses.shape[1]
        self._robots: tuple[PolyCollection, PolyCollection, PolyCollection] | None = None
        if show_robot_patches:
            self._robots = (
                PolyCollection([], facecolors=[WHEEL_COLOUR], edgecolors="none", zorder=2),
                PolyCollection([], facecolors=[BODY_COLOUR], edgecolors="none", zorder=2),
                PolyCollection([], facecolors="k", edgecolors="none", zorder=2),
            )
            for artist in self._robots:
                axes.add_collection(artist)
        colours = self.colormap(np.arange(n) % 20)
        self._endpoints = None
        if distance_sensors and show_distance_endpoints:
            self._endpoints = axes.scatter(
                np.full(7 * n, np.nan), np.full(7 * n, np.nan), s=50,
                color=np.repeat(colours, 7, axis=0), zorder=3,
            )  # fmt: skip
        self._rays = None
        if distance_sensors and show_distance_rays:
            self._rays = LineCollection(
                [], linewidths=0.5, colors=np.repeat(colours, 7, axis=0), zorder=2
            )
            axes.add_collection(self._rays)
        if show_obstacles and obstacles is not None and len(obstacles):
            axes.add_collection(LineCollection(np.asarray(obstacles), linewidths=4, colors="0.5"))
        self.interactive = is_interactive_backend()
        self.update(poses, np.zeros((3, n)))
        if self.interactive:
            plt.ion()
            plt.show()
        self.figure.subplots_adjust(left=0.01, right=0.99, bottom=0.01, top=0.99)

    def update(
        self,
        poses: np.ndarray,
        leds: np.ndarray,
        sensor_starts: np.ndarray | None = None,
        sensor_endpoints: np.ndarray | None = None,
    ) -> None:
        """Move the robots to ``poses`` ``(3, N)``, colour the LEDs ``(3, N)`` (0-255), and draw
        sensor endpoints ``(2, 7, N)`` (NaN: no reading) with rays from ``sensor_starts``
        ``(2, 7, N)``; render only on an interactive canvas."""
        if self._robots is not None:
            wheels, bodies, lights = self._robots
            wheels.set_verts(np.concatenate([placed(w, poses) for w in WHEEL_OUTLINES]))
            bodies.set_verts(placed(BODY_OUTLINE, poses))
            lights.set_verts(placed(LED_OUTLINE, poses))
            lights.set_facecolor(np.clip(np.asarray(leds, dtype=float).T / 255.0, 0.0, 1.0))
        if sensor_endpoints is not None:
            ends = sensor_endpoints.transpose(2, 1, 0).reshape(-1, 2)  # robot-major (7N, 2)
            if self._endpoints is not None:
                self._endpoints.set_offsets(ends)
            if self._rays is not None and sensor_starts is not None:
                starts = sensor_starts.transpose(2, 1, 0).reshape(-1, 2)
                self._rays.set_segments(np.stack((starts, ends), axis=1))
        if self.interactive:
            self.figure.canvas.draw_idle()
            self.figure.canvas.flush_events()

    def close(self) -> None:
        plt.close(self.figure)
