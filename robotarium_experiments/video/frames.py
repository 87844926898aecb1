"""What the top-down videos share: `ArenaFrames`, the arena from above in one reused Agg
figure (density, robots with heading arrows, numbers, trails, clock), and the trail, heading
and font helpers."""

from __future__ import annotations

import functools
from collections.abc import Callable

import numpy as np
from matplotlib import font_manager
from matplotlib.artist import Artist
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.font_manager import FontProperties
from matplotlib.patches import Rectangle
from numpy.typing import NDArray
from PIL import Image, ImageDraw, ImageFont

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.densities import Density
from coverage_policies.domain import Domain
from robotarium_experiments.figures import (
    DENSITY_LABEL,
    arena_axes,
    draw_density,
    new_figure,
    robot_colors,
)
from robotarium_sim.constants import ROBOT_DIAMETER

#: Frame size of the top-down videos (coverage and response), (width, height) pixels.
TOPDOWN_SIZE: tuple[int, int] = (1280, 800)
#: Trails are drawn with at most this many points per robot.
TRAIL_POINTS = 120
#: Heading arrows: this long (m) for the fastest robot, shorter in proportion to speed.
ARROW_LENGTH = 0.16


def headings_from_motion(positions: FloatArray, *, still: float = 1e-9) -> FloatArray:
    """Headings ``(T+1, N)`` from the direction of motion of ``positions`` ``(T+1, N, 2)``:
    step k faces towards step k + 1; a robot that does not move (by ``still`` m or less)
    keeps its last heading (its first one before it moves; 0 if it never does)."""
    d = np.diff(positions, axis=0)  # (T, N, 2)
    steps, n = positions.shape[:2]
    if steps == 1:
        return np.zeros((1, n))
    theta = np.arctan2(d[..., 1], d[..., 0])
    moving = np.hypot(d[..., 0], d[..., 1]) > still
    rows = np.arange(steps - 1)[:, None]
    last = np.maximum.accumulate(np.where(moving, rows, -1), axis=0)  # last moving step <= k
    first = np.where(moving.any(axis=0), moving.argmax(axis=0), 0)  # (N,)
    source = np.where(last >= 0, last, first[None, :])
    cols = np.broadcast_to(np.arange(n), source.shape)
    out = np.where(moving.any(axis=0)[None, :], theta[source, cols], 0.0)
    return np.concatenate([out, out[-1:]], axis=0)


def trail_indices(start: int, k: int) -> IntArray:
    """Steps ``start .. k`` thinned to about `TRAIL_POINTS` (always ending at k), ``(K,)``."""
    idx = np.arange(start, k + 1, max(1, (k - start) // TRAIL_POINTS))
    if idx[-1] != k:
        idx = np.append(idx, k)
    return idx


def trail_polylines(positions: FloatArray, k: int, span: int) -> list[FloatArray]:
    """Each robot's path over steps ``max(0, k - span) .. k`` of ``positions`` ``(T+1, N, 2)``
    as a polyline ``(K, 2)`` of at most about `TRAIL_POINTS` points (always ending at k)."""
    window = positions[trail_indices(max(0, k - span), k)]
    return [window[:, i, :] for i in range(positions.shape[1])]


@functools.lru_cache(maxsize=16)
def label_font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """matplotlib's DejaVu Sans Bold at ``size`` pixels for Pillow (its bitmap font without
    FreeType)."""
    try:
        path = font_manager.findfont(FontProperties(family="DejaVu Sans", weight="bold"))
        return ImageFont.truetype(path, size=size)
    except (OSError, ImportError):
        return ImageFont.load_default()


class ArenaFrames:
    """The arena from above in one reused Agg figure: what the top-down videos share.

    The density (when given) with its colour bar, the axes and whatever a subclass adds before
    `_freeze` are drawn once and restored from a copy each frame; the moving vector artists
    (trails, robots as disks in their colours, heading arrows of length proportional to their
    top speeds, the arena's edge, the clock) are drawn by matplotlib, and the robots' numbers
    are put on with Pillow in matplotlib's own font (far cheaper than text artists).

    Parameters
    ----------
    positions : (T+1, N, 2) robot positions, m.
    headings : (T+1, N) headings, rad, or None (no arrows).
    speeds : (N,) top speeds, m/s (arrow lengths).
    density : background, or None (a plain arena, no colour bar).
    domain : the arena.
    trail_steps : trails this many steps long (0: none).
    dt : seconds per step, for the clock.
    size : (width, height) of the frames, pixels.
    label : text at the top right.
    colorbar : draw the density's colour bar beside the arena.
    """

    def __init__(
        self,
        positions: FloatArray,
        headings: FloatArray | None,
        speeds: FloatArray,
        density: Density | None,
        domain: Domain,
        *,
        trail_steps: int,
        dt: float,
        size: tuple[int, int],
        label: str,
        colorbar: bool = True,
    ) -> None:
        self.positions = positions
        self.headings = headings
        self.domain = domain
        self.trail_steps = trail_steps
        self.dt = dt
        n = positions.shape[1]
        self.colors = colors = robot_colors(n)
        self._arrow_length = ARROW_LENGTH * speeds / float(speeds.max())

        self.figure = fig = new_figure(size)
        ax = fig.add_subplot()
        arena_axes(ax, domain)
        if density is not None:
            image = draw_density(ax, density, domain)
            if colorbar:
                fig.colorbar(image, ax=ax, label=DENSITY_LABEL, shrink=0.85)
        first = positions[0]
        self._trails = LineCollection([], colors=colors, linewidths=1.6, alpha=0.75, zorder=4)
        self._bodies = EllipseCollection(
            ROBOT_DIAMETER,
            ROBOT_DIAMETER,
            0.0,
            units="xy",
            offsets=first,
            offset_transform=ax.transData,
            facecolors=colors,
            edgecolors="black",
            linewidths=1.0,
            zorder=6,
        )
        for artist in (self._trails, self._bodies):
            ax.add_collection(artist)
        self._arrows = None
        if headings is not None:
            self._arrows = ax.quiver(
                first[:, 0],
                first[:, 1],
                np.zeros(n),
                np.zeros(n),
                angles="xy",
                scale_units="xy",
                scale=1.0,
                width=0.0035,
                headwidth=4,
                headlength=4,
                headaxislength=3.5,
                color="black",
                zorder=7,
            )
        ax.set_title(label, loc="right", fontsize=10)
        self._title = ax.set_title(" ", loc="left", fontsize=12)
        edge = next(a for a in ax.patches if isinstance(a, Rectangle))
        self._moving: list[Artist] = [edge, self._trails, self._bodies, self._title]
        self._moving += [self._arrows] if self._arrows is not None else []
        self.axes = ax
        self._font = label_font(max(10, round(size[1] / 55)))

    def _freeze(self, *moving: Artist) -> NDArray[np.uint8]:
        """Lay out and draw everything but the moving artists (these and the robots') once,
        keep that layout and a copy of it; returns the drawn RGBA buffer."""
        self._moving = sorted([*self._moving, *moving], key=lambda a: a.get_zorder())
        for artist in self._moving:
            artist.set_animated(True)
        canvas = self.figure.canvas
        canvas.draw()
        self.figure.set_layout_engine("none")  # keep that layout: the background copy must match
        self._background = canvas.copy_from_bbox(self.figure.bbox)
        return np.asarray(canvas.buffer_rgba())

    def clock(self, k: int) -> str:
        """The title at the top left at step ``k``."""
        last = self.positions.shape[0] - 1
        return f"t = {k * self.dt:.2f} s   (step {k} of {last})"

    def _place_robots(self, k: int) -> None:
        pk = self.positions[k]
        span = self.trail_steps
        self._trails.set_segments(trail_polylines(self.positions, k, span) if span else [])
        self._bodies.set_offsets(pk)
        if self._arrows is not None and self.headings is not None:
            self._arrows.set_offsets(pk)
            heading = self.headings[k]
            self._arrows.set_UVC(
                self._arrow_length * np.cos(heading), self._arrow_length * np.sin(heading)
            )
        self._title.set_text(self.clock(k))

    def _compose(
        self, k: int, underlay: Callable[[NDArray[np.uint8]], None] | None = None
    ) -> NDArray[np.uint8]:
        """RGBA image of step ``k``: the background, ``underlay`` applied to it in place, the
        moving artists as placed, the robots' numbers."""
        canvas = self.figure.canvas
        canvas.restore_region(self._background)
        buffer = np.asarray(canvas.buffer_rgba())
        if underlay is not None:
            underlay(buffer)
        for artist in self._moving:
            self.axes.draw_artist(artist)
        picture = Image.fromarray(buffer)
        height = buffer.shape[0]
        draw = ImageDraw.Draw(picture)
        offset = 0.6 * ROBOT_DIAMETER
        pk = self.positions[k]
        for i, (u, v) in enumerate(self.axes.transData.transform(pk + offset).tolist()):
            draw.text(
                (u, height - v), str(i + 1), fill="black", font=self._font, anchor="lb",
                stroke_width=2, stroke_fill="white",
            )  # fmt: skip
        return np.asarray(picture)

    def frame_rgba(self, k: int) -> NDArray[np.uint8]:
        """RGBA image ``(height, width, 4)`` of step ``k`` (opaque; what the writer takes)."""
        self._place_robots(k)
        return self._compose(k)

    def frame(self, k: int) -> NDArray[np.uint8]:
        """RGB image ``(height, width, 3)`` of step ``k``."""
        return np.ascontiguousarray(self.frame_rgba(k)[..., :3])
