"""Offline videos of a run, headless and without a GPU: MP4 (H.264, yuv420p) via imageio-ffmpeg,
whose bundled ffmpeg binary means no system ffmpeg is needed.

- `write_topdown_video`: the arena from above, drawn by matplotlib's Agg canvas: density
  background, cells of the current positions (filled from a coarse label grid recomputed every
  frame, outlined exactly for up to 20 robots), robots with heading arrows, numbers and
  trails. One figure is reused and only what moves is drawn again (`TopDownFrames`).
- `write_camera_video`: a 3-D view rendered by PyBullet in a private ``DIRECT`` client: the
  arena's floor and low walls, the GRITSbot URDF reset to each frame's poses (`CameraScene`).
  TinyRenderer (CPU, always there) or the EGL plugin, which without a GPU runs on Mesa's
  software rasteriser (llvmpipe) when Debian's libegl1, libegl-mesa0 and libgl1-mesa-dri are
  installed; on a 2-core machine it is no faster than TinyRenderer at 640 x 400.

The EGL plugin ends the whole process (``exit(1)``, "failed to EGL with glad.") when it finds no
usable EGL, so it is first tried in a child process on the same scene (`egl_status`, once per
process and environment); only if that child renders is the plugin loaded here.

Both writers go to a temporary name beside ``path`` and rename it when the video is complete.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import importlib.util
import math
import os
import subprocess
import sys
import tempfile
import warnings
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any, Literal

import imageio.v2 as imageio
import numpy as np
import pybullet
from matplotlib import font_manager
from matplotlib.artist import Artist
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.colors import to_rgba
from matplotlib.font_manager import FontProperties
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike, NDArray
from PIL import Image, ImageDraw, ImageFont

from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.partitions import GridPartitioner
from coverage_policies.response import DEFAULT_CAPTURE_RADIUS, ResponseResult
from robotarium_experiments.figures import (
    CELL_ALPHA,
    DENSITY_LABEL,
    KIND_NAMES,
    arena_axes,
    check_figure_weights,
    check_kind,
    draw_density,
    exact_loops,
    inside,
    new_figure,
    robot_colors,
    written_atomically,
)
from robotarium_sim.constants import ROBOT_DIAMETER, TIME_STEP, WHEEL_RADIUS
from robotarium_sim.model import gritsbot_urdf

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
Renderer = Literal["auto", "tiny", "egl"]

#: Frame size of the top-down video, (width, height) pixels.
TOPDOWN_SIZE: tuple[int, int] = (1280, 800)
#: Label grid of the top-down video's cells, (rows, cols): coarse, for speed.
TOPDOWN_RESOLUTION: tuple[int, int] = (100, 160)
#: "auto" outlines: exact cell boundaries up to this many robots, the label grid's beyond.
EXACT_OUTLINE_ROBOTS = 20
#: Spacing of the points along the exact outlines' arcs in the video, m.
OUTLINE_STEP = 0.02
#: Trails are drawn with at most this many points per robot.
TRAIL_POINTS = 120
#: Heading arrows: this long (m) for the fastest robot, shorter in proportion to speed.
ARROW_LENGTH = 0.16
#: x264 settings: quality 6 of imageio-ffmpeg's 1-10 scale (crf 20), fast preset.
VIDEO_QUALITY = 6
X264_PARAMS = ("-preset", "veryfast")

#: Camera video frame size, (width, height) pixels.
CAMERA_SIZE: tuple[int, int] = (640, 400)
#: Arena walls of the camera view: height and thickness, m.
WALL_HEIGHT = 0.05
WALL_THICKNESS = 0.03
#: Camera: vertical field of view (degrees); the eye sits this many arena heights behind the
#: arena's centre (towards -y) and this many above the floor, looking at its centre.
CAMERA_FOV = 40.0
CAMERA_BACK = 1.0
CAMERA_UP = 1.55
#: Light of both renderers (direction towards the light; no specular highlight on the floor).
LIGHT: dict[str, Any] = {
    "lightDirection": [0.5, -1.0, 2.0],
    "lightAmbientCoeff": 0.6,
    "lightDiffuseCoeff": 0.45,
    "lightSpecularCoeff": 0.0,
}
#: Seconds the EGL probe may take before it counts as failed.
EGL_PROBE_TIMEOUT = 120.0

_EGL_PLUGIN_MODULE = "eglRenderer"
_EGL_PLUGIN_NAME = "_eglRendererPlugin"
# Environment variables that decide whether EGL works; the probe is repeated if they change.
_EGL_ENV = (
    "__EGL_VENDOR_LIBRARY_FILENAMES",
    "__EGL_VENDOR_LIBRARY_DIRS",
    "EGL_PLATFORM",
    "LD_LIBRARY_PATH",
    "LIBGL_ALWAYS_SOFTWARE",
    "GALLIUM_DRIVER",
)
_PROBE_OK = "EGL_PROBE_OK"
_PROBE_SCRIPT = (
    "from robotarium_experiments.video import _egl_self_test\n"
    "_egl_self_test()\n"
    f"print({_PROBE_OK!r})\n"
)


# -- checks ---------------------------------------------------------------------------------


def _check_trajectory(
    positions: ArrayLike, headings: ArrayLike | None
) -> tuple[FloatArray, FloatArray | None]:
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[2] != 2 or p.shape[0] < 1 or p.shape[1] < 1:
        raise ValueError(f"positions must have shape (T+1, N, 2), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions must be finite")
    if headings is None:
        return p, None
    h = np.asarray(headings, dtype=float)
    if h.shape != p.shape[:2]:
        raise ValueError(f"headings must have shape {p.shape[:2]} (T+1, N), got shape {h.shape}")
    if not np.all(np.isfinite(h)):
        raise ValueError("headings must be finite")
    return p, h


def _check_int(value: object, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_positive(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def _check_size(size: Sequence[int], name: str = "size") -> tuple[int, int]:
    values = tuple(size)
    if len(values) != 2 or not all(
        isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in values
    ):
        raise ValueError(f"{name} must be (width, height) in whole pixels, got {size!r}")
    width, height = (int(v) for v in values)
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise ValueError(
            f"{name} must be even and at least 16 pixels each way (yuv420p), got {values}"
        )
    return width, height


# -- MP4 output -----------------------------------------------------------------------------


@contextlib.contextmanager
def mp4_writer(path: str | os.PathLike[str], fps: float) -> Iterator[Any]:
    """An imageio-ffmpeg writer of H.264/yuv420p MP4 at ``path`` (written atomically), taking
    RGB or RGBA frames ``(height, width, 3 or 4)`` uint8 of one even size via ``append_data``."""
    with written_atomically(path) as tmp:
        writer = imageio.get_writer(
            tmp,
            format="FFMPEG",
            mode="I",
            fps=fps,
            codec="libx264",
            pixelformat="yuv420p",
            quality=VIDEO_QUALITY,
            macro_block_size=2,  # sizes are even; no rescaling to multiples of 16
            ffmpeg_log_level="error",
            output_params=list(X264_PARAMS),
        )
        try:
            yield writer
        finally:
            writer.close()


# -- top-down video -------------------------------------------------------------------------


def grid_outline_segments(labels: IntArray, domain: Domain) -> FloatArray:
    """Pixel edges between differently labelled pixels of ``labels`` ``(rows, cols)`` (row 0
    at ymin) as segments ``(K, 2, 2)``: the cells' staircase outlines on the label grid."""
    rows, cols = labels.shape
    xe = np.linspace(domain.xmin, domain.xmax, cols + 1)
    ye = np.linspace(domain.ymin, domain.ymax, rows + 1)
    r, c = np.nonzero(labels[:, 1:] != labels[:, :-1])  # vertical edges at xe[c + 1]
    vertical = np.stack(
        [np.stack([xe[c + 1], ye[r]], -1), np.stack([xe[c + 1], ye[r + 1]], -1)], axis=1
    )
    r, c = np.nonzero(labels[1:, :] != labels[:-1, :])  # horizontal edges at ye[r + 1]
    horizontal = np.stack(
        [np.stack([xe[c], ye[r + 1]], -1), np.stack([xe[c + 1], ye[r + 1]], -1)], axis=1
    )
    return np.concatenate([vertical, horizontal]).reshape(-1, 2, 2)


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


class TopDownFrames(ArenaFrames):
    """Frames of the top-down view of a coverage run: `ArenaFrames` over the density with the
    cells of the current positions.

    The cell tints are blended into the background copy with numpy (a lookup of the label grid
    per pixel); the outlines are drawn with the moving artists.

    Parameters are those of `write_topdown_video` (checked there).
    """

    def __init__(
        self,
        positions: FloatArray,
        headings: FloatArray | None,
        speeds: FloatArray,
        density: Density,
        domain: Domain,
        *,
        kind: str,
        weights: FloatArray | None,
        trail_steps: int,
        dt: float,
        size: tuple[int, int],
        resolution: Sequence[int],
        exact: bool,
    ) -> None:
        super().__init__(
            positions,
            headings,
            speeds,
            density,
            domain,
            trail_steps=trail_steps,
            dt=dt,
            size=size,
            label=f"{KIND_NAMES[kind]} cells · arrows: heading, length ∝ max speed",
        )
        self.kind = kind
        self.weights = weights
        self.exact = exact
        self.grid = GridPartitioner(domain, density, resolution)
        alpha = round(CELL_ALPHA * 255)
        # Robot colours times the tint's opacity, for the blend (see `_blend_tints`).
        self._tints = (np.round(self.colors[:, :3] * 255) * alpha).astype(np.uint16)
        self._alpha = alpha
        self._edges = LineCollection([], colors="black", linewidths=1.2, zorder=3)
        self.axes.add_collection(self._edges)
        self._pixel_map(self._freeze(self._edges))

    def _pixel_map(self, buffer: NDArray[np.uint8]) -> None:
        """Which label-grid pixel each frame pixel over the arena shows, and the background
        there already scaled by the tint's transparency."""
        d = self.domain
        height, width = buffer.shape[:2]
        (x0, y0), (x1, y1) = self.axes.transData.transform([[d.xmin, d.ymin], [d.xmax, d.ymax]])
        # Frame pixel (row r, column c) has its centre at display (c + 0.5, height - r - 0.5).
        c0, c1 = max(0, math.ceil(x0 - 0.5)), min(width, math.floor(x1 - 0.5) + 1)
        r0, r1 = (
            max(0, math.ceil(height - y1 - 0.5)),
            min(height, math.floor(height - y0 - 0.5) + 1),
        )
        rows, cols = self.grid.resolution
        inverse = self.axes.transData.inverted()
        xs = inverse.transform(np.column_stack([np.arange(c0, c1) + 0.5, np.zeros(c1 - c0)]))[:, 0]
        ys = inverse.transform(
            np.column_stack([np.zeros(r1 - r0), height - np.arange(r0, r1) - 0.5])
        )[:, 1]
        col = np.clip(np.floor((xs - d.xmin) / d.width * cols), 0, cols - 1).astype(np.intp)
        row = np.clip(np.floor((ys - d.ymin) / d.height * rows), 0, rows - 1).astype(np.intp)
        self._region = (slice(r0, r1), slice(c0, c1))
        self._flat = row[:, None] * cols + col[None, :]  # (region rows, region cols)
        base = buffer[r0:r1, c0:c1, :3].astype(np.uint16)
        self._base = base * (255 - self._alpha) + 127  # + 127: round, not floor, in // 255

    def _blend_tints(self, buffer: NDArray[np.uint8], labels: IntArray) -> None:
        mixed = self._tints.take(labels.ravel().take(self._flat), axis=0)  # (rows, cols, 3)
        mixed += self._base
        # x // 255 for 0 <= x < 65535, without a division: (x + (x >> 8) + 1) >> 8.
        mixed += mixed >> 8
        mixed += 1
        mixed >>= 8
        np.copyto(buffer[(*self._region, slice(0, 3))], mixed, casting="unsafe")

    def labels(self, k: int) -> IntArray:
        """Owner of each pixel of the label grid at step ``k``, ``(rows, cols)``."""
        clipped = inside(self.positions[k], self.domain)
        labels = self.grid.partition(clipped, self.kind, self.weights, labels=True).labels
        assert labels is not None
        return labels

    def frame_rgba(self, k: int) -> NDArray[np.uint8]:
        """RGBA image ``(height, width, 4)`` of step ``k`` (opaque; what the writer takes)."""
        labels = self.labels(k)
        if self.exact:
            clipped = inside(self.positions[k], self.domain)
            cells = exact_loops(
                clipped, self.kind, self.weights, self.domain, max_step=OUTLINE_STEP
            )
            self._edges.set_segments([loop for loops in cells for loop in loops])
        else:
            self._edges.set_segments(list(grid_outline_segments(labels, self.domain)))
        self._place_robots(k)
        return self._compose(k, lambda buffer: self._blend_tints(buffer, labels))


def write_topdown_video(
    path: str | os.PathLike[str],
    positions: ArrayLike,
    headings: ArrayLike | None,
    speeds: ArrayLike,
    density: Density | object,
    domain: Domain | Sequence[float] | None,
    *,
    kind: str,
    weights: ArrayLike | None = None,
    fps: float = 30,
    every: int = 1,
    trail: int = 60,
    dt: float = TIME_STEP,
    size: Sequence[int] = TOPDOWN_SIZE,
    resolution: Sequence[int] = TOPDOWN_RESOLUTION,
    outlines: Literal["auto", "exact", "grid"] = "auto",
) -> int:
    """Top-down MP4 of a run; returns the number of frames, ``len(range(0, T+1, every))``.

    Parameters
    ----------
    path : where the MP4 goes (its directory must exist).
    positions : (T+1, N, 2) robot positions at every step, m.
    headings : (T+1, N) headings, rad, or None (no heading arrows, e.g. an ideal run).
    speeds : (N,) maximum speeds, m/s: the arrows' lengths are proportional to them, and they
        are the MW weights when ``kind="mw"`` and ``weights`` is None.
    density, domain : the background and the arena (None: the Robotarium's).
    kind, weights : the partition drawn: "voronoi", "power" (weights = power weights w_i) or
        "mw" (weights = speeds).
    fps : frames per second of the video.
    every : draw every ``every``-th step (frame j shows step ``j * every``).
    trail : trail length in frames, i.e. ``trail * every`` steps back (0: none).
    dt : seconds per step, for the clock in the title.
    size : (width, height) of the frames, even pixels.
    resolution : (rows, cols) of the label grid the cells are filled from.
    outlines : cell outlines from the exact boundaries ("exact": smooth arcs), from the label
        grid ("grid": staircase, cheap), or "auto": exact up to `EXACT_OUTLINE_ROBOTS` robots.
    """
    p, h = _check_trajectory(positions, headings)
    steps, n = p.shape[:2]
    v = np.asarray(speeds, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"speeds must be finite and positive with shape ({n},), got {v!r}")
    kind = check_kind(kind)
    if kind == "mw" and weights is None:
        weights = v
    w = check_figure_weights(kind, weights, n)
    fps = _check_positive(fps, "fps")
    every = _check_int(every, "every", 1)
    trail = _check_int(trail, "trail", 0)
    dt = _check_positive(dt, "dt")
    width, height = _check_size(size)
    if outlines not in ("auto", "exact", "grid"):
        raise ValueError(f"outlines must be 'auto', 'exact' or 'grid', got {outlines!r}")
    frames = TopDownFrames(
        p,
        h,
        v,
        as_density(density),
        Domain.from_any(domain),
        kind=kind,
        weights=w,
        trail_steps=trail * every,
        dt=dt,
        size=(width, height),
        resolution=resolution,
        exact=outlines == "exact" or (outlines == "auto" and n <= EXACT_OUTLINE_ROBOTS),
    )
    indices = range(0, steps, every)
    with mp4_writer(path, fps) as writer:
        for k in indices:
            writer.append_data(frames.frame_rgba(k))
    return len(indices)


# -- response video -------------------------------------------------------------------------

#: With ``window=None`` a response video shows the whole run when that makes at most this many
#: frames (a minute at 30 fps); a longer run shows the highlighted event (from `HIGHLIGHT_LEAD`
#: seconds before it appears to `HIGHLIGHT_TAIL` after it is reached), or without a highlight
#: its first `RESPONSE_MAX_FRAMES` frames.
RESPONSE_MAX_FRAMES = 1800
HIGHLIGHT_LEAD = 2.0
HIGHLIGHT_TAIL = 3.0
#: Colours of the events: on the map (hollow while waiting), the highlighted one, abandoned.
EVENT_COLOR = "#e8002a"
HIGHLIGHT_COLOR = "#ffd400"
ABANDONED_COLOR = "#595959"


def capture_radius_of(result: ResponseResult) -> float:
    """The capture radius ``result`` was run with, m: ``(predicted - predicted_to_capture)``
    times the responder's speed for events dispatched from farther away than it (the result
    does not keep it); `DEFAULT_CAPTURE_RADIUS` when no event tells."""
    r = result.responders
    ok = (r >= 0) & np.isfinite(result.predicted) & (result.predicted_to_capture > 0)
    if not ok.any():
        return DEFAULT_CAPTURE_RADIUS
    gap = (result.predicted[ok] - result.predicted_to_capture[ok]) * result.speeds[r[ok]]
    return float(np.median(gap))


def event_steps(result: ResponseResult) -> dict[str, IntArray]:
    """Per event ``(M,)``, the logged steps (``T + 1`` when it never happens) at which it
    appears (``"release"``), a robot is sent (``"dispatch"``), it is reached (``"capture"``),
    and its responder's trip ends (``"trip_end"``: the capture; for an abandoned event, the
    responder's closest approach to it (within 1 mm) before its next dispatch, since the
    result does not keep when the robot gave up; never for an event still on the way when the
    run stopped)."""
    never = result.poses.shape[0]
    dt = result.dt

    def steps(times: FloatArray, rounding: Callable[[FloatArray], FloatArray]) -> IntArray:
        with np.errstate(invalid="ignore"):
            k = rounding(np.where(np.isfinite(times), times / dt, never))
        return np.minimum(k, never).astype(np.intp)

    # Released at the first step whose time is not before the arrival; logged times are
    # whole steps, so rounding finds them.
    release = steps(result.arrival_times, lambda x: np.ceil(x - 1e-9))
    dispatch = steps(result.dispatch_times, np.round)
    capture = steps(result.capture_times, np.round)
    trip_end = capture.copy()
    for j in np.flatnonzero(result.abandoned & ~result.captured & (result.responders >= 0)):
        robot = result.responders[j]
        later = (result.responders == robot) & (dispatch > dispatch[j])
        stop = int(dispatch[later].min()) if later.any() else never
        path = result.poses[dispatch[j] : stop, :2, robot]
        gap = np.hypot(path[:, 0] - result.events[j, 0], path[:, 1] - result.events[j, 1])
        trip_end[j] = int(dispatch[j]) + int(np.argmax(gap <= gap.min() + 1e-3)) + 1
    return {"release": release, "dispatch": dispatch, "capture": capture, "trip_end": trip_end}


def _check_highlight(highlight: object, m: int) -> int | None:
    if highlight is None:
        return None
    if isinstance(highlight, (int, np.integer)) and not isinstance(highlight, bool):
        if 0 <= int(highlight) < m:
            return int(highlight)
    raise ValueError(f"highlight must be None or an event index in [0, {m}), got {highlight!r}")


def response_steps(
    result: ResponseResult,
    window: tuple[float, float] | None = None,
    *,
    highlight: int | None = None,
    every: int = 2,
) -> range:
    """The logged steps a response video shows, ``range(k0, k1 + 1, every)``.

    ``window = (t0, t1)`` (s) shows the steps with ``t0 <= k dt <= t1`` (``t1`` past the run's
    end is cut there; ``0 <= t0 < t1``, ``t0`` within the run, else ValueError naming
    ``window``). ``window=None``: the whole run if that is at most `RESPONSE_MAX_FRAMES`
    frames, else the highlighted event's window (see `RESPONSE_MAX_FRAMES`), else the run's
    first `RESPONSE_MAX_FRAMES` frames.
    """
    every = _check_int(every, "every", 1)
    h = _check_highlight(highlight, result.events.shape[0])
    last = result.poses.shape[0] - 1
    dt = result.dt
    if window is None:
        whole = range(0, last + 1, every)
        if len(whole) <= RESPONSE_MAX_FRAMES:
            return whole
        if h is not None and np.isfinite(result.arrival_times[h]):
            k = event_steps(result)
            start = max(0, math.ceil((result.arrival_times[h] - HIGHLIGHT_LEAD) / dt - 1e-9))
            end = int(k["trip_end"][h]) if k["dispatch"][h] <= last else int(k["release"][h])
            stop = min(last, end + math.ceil(HIGHLIGHT_TAIL / dt))
            return range(start, stop + 1, every)
        return whole[:RESPONSE_MAX_FRAMES]
    values = tuple(window) if isinstance(window, (tuple, list, np.ndarray)) else ()
    numeric = all(
        isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, bool)
        for v in values
    )
    if len(values) != 2 or not numeric or not all(math.isfinite(v) for v in values):
        raise ValueError(f"window must be (t0, t1), two finite times in seconds, got {window!r}")
    t0, t1 = float(values[0]), float(values[1])
    if t0 < 0 or t1 <= t0:
        raise ValueError(f"window must have 0 <= t0 < t1, got {window!r}")
    if t0 > last * dt:
        raise ValueError(f"window starts at {t0} s, after the run's end at {last * dt:.3f} s")
    k0 = math.ceil(t0 / dt - 1e-9)
    k1 = min(last, math.floor(t1 / dt + 1e-9))
    if k1 < k0:
        raise ValueError(f"window {window!r} holds no logged pose (one every {dt} s)")
    return range(k0, k1 + 1, every)


class ResponseFrames(ArenaFrames):
    """Frames of a response run: `ArenaFrames` (robots, heading arrows, numbers, clock) with
    the stations, the events from their appearance until they are reached (hollow stars while
    waiting for a robot, filled once one is on the way; an abandoned one becomes a grey cross
    at its responder's closest approach, `event_steps`), each trip's path and capture circle,
    and for ``highlight`` a gold star, the straight line of the d/v model and a caption; after
    its capture the star goes, the path, circle, line and caption stay.

    Parameters
    ----------
    result : the run.
    domain : the arena.
    density : background, or None.
    highlight : event index drawn prominently, or None.
    size : (width, height) of the frames.
    """

    def __init__(
        self,
        result: ResponseResult,
        domain: Domain,
        *,
        density: Density | None = None,
        highlight: int | None = None,
        size: tuple[int, int] = TOPDOWN_SIZE,
    ) -> None:
        poses = result.poses
        super().__init__(
            np.ascontiguousarray(poses[:, :2, :].transpose(0, 2, 1)),
            np.ascontiguousarray(poses[:, 2, :]),
            result.speeds,
            density,
            domain,
            trail_steps=0,
            dt=result.dt,
            size=size,
            label="arrows: heading, length ∝ max speed",
        )
        self.result = result
        self.highlight = _check_highlight(highlight, result.events.shape[0])
        self.capture_radius = capture_radius_of(result)
        self.steps = event_steps(result)
        ax = self.axes
        stations = result.stations
        ax.scatter(
            stations[0], stations[1], s=110, marker="s", facecolors="none",
            edgecolors=self.colors, linewidths=2.0, zorder=2,
        )  # fmt: skip
        none = np.empty((0, 2))
        diameter = 2 * self.capture_radius
        self._circles = EllipseCollection(
            diameter, diameter, 0.0, units="xy", offsets=none, offset_transform=ax.transData,
            facecolors="none", edgecolors="black", linewidths=1.4, linestyles="--", zorder=3,
        )  # fmt: skip
        self._paths = LineCollection([], linewidths=2.2, alpha=0.9, zorder=4)
        for artist in (self._circles, self._paths):
            ax.add_collection(artist)
        (self._straight,) = ax.plot([], [], color="black", linestyle=":", linewidth=1.6, zorder=4)
        self._events = ax.scatter(none[:, 0], none[:, 1], s=230, marker="*", linewidths=1.2)
        self._abandoned = ax.scatter(
            none[:, 0], none[:, 1], s=130, marker="X", color=ABANDONED_COLOR, zorder=5
        )
        self._highlight = ax.scatter(
            none[:, 0], none[:, 1], s=520, marker="*", facecolors=HIGHLIGHT_COLOR,
            edgecolors="black", linewidths=1.5, zorder=5.5,
        )  # fmt: skip
        self._events.set_zorder(5)
        self._caption = ax.text(
            0.012, 0.975, "", transform=ax.transAxes, va="top", fontsize=12, zorder=9,
            bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.9},
        )  # fmt: skip
        self.figure.legend(
            handles=self._legend_handles(), loc="outside lower center", ncol=4, fontsize=10
        )
        self._freeze(
            self._circles, self._paths, self._straight, self._events, self._abandoned,
            self._highlight, self._caption,
        )  # fmt: skip

    def _legend_handles(self) -> list[Artist]:
        def marker(symbol: str, label: str, **style: Any) -> Line2D:
            return Line2D([], [], marker=symbol, linestyle="none", label=label, **style)

        handles: list[Artist] = [
            marker("s", "station", markerfacecolor="none", markeredgecolor="0.3", mew=2, ms=10),
            marker("*", "event waiting for a robot", markerfacecolor="white",
                   markeredgecolor=EVENT_COLOR, ms=15),
            marker("*", "event, a robot on the way", markerfacecolor=EVENT_COLOR,
                   markeredgecolor="black", ms=15),
            marker("o", f"capture circle (r = {self.capture_radius:.3g} m)",
                   markerfacecolor="none", markeredgecolor="black", ms=12),
            Line2D([], [], color="0.3", linewidth=2.2, label="responder's path to the event"),
            marker("X", "abandoned (never reached)", color=ABANDONED_COLOR, ms=10),
        ]  # fmt: skip
        if self.highlight is not None:
            handles.insert(3, marker("*", f"event {self.highlight + 1} (highlighted)",
                                     markerfacecolor=HIGHLIGHT_COLOR, markeredgecolor="black",
                                     ms=18))  # fmt: skip
            handles.append(
                Line2D([], [], color="black", linestyle=":", linewidth=1.6,
                       label="straight line of the d/v prediction")
            )  # fmt: skip
        return handles

    def states(self, k: int) -> dict[str, NDArray[np.bool_]]:
        """Each event's state at step ``k``, ``(M,)`` masks: ``"pending"`` (not appeared),
        ``"waiting"`` (no robot sent yet), ``"travelling"`` (a robot on the way),
        ``"reached"``, ``"abandoned"`` (given up: from the end of its trip, `event_steps`)."""
        s = self.steps
        released = s["release"] <= k
        abandoned = self.result.abandoned & (s["capture"] > k) & (s["trip_end"] <= k)
        reached = s["capture"] <= k
        live = released & ~reached & ~abandoned
        sent = s["dispatch"] <= k
        return {
            "pending": ~released,
            "waiting": live & ~sent,
            "travelling": live & sent,
            "reached": reached,
            "abandoned": abandoned,
        }

    def clock(self, k: int) -> str:
        state = self.states(k)
        count = {name: int(mask.sum()) for name, mask in state.items()}
        m = self.result.events.shape[0]
        return (
            f"{super().clock(k)}   events: {count['waiting']} waiting, {count['travelling']} "
            f"on the way, {count['reached']} of {m} reached"
        )

    def caption(self, k: int) -> str:
        """The highlighted event's caption at step ``k`` ("" without a highlight)."""
        j = self.highlight
        if j is None:
            return ""
        r = self.result
        s = self.steps
        robot, predicted = int(r.responders[j]) + 1, float(r.predicted[j])
        if s["release"][j] > k:
            when = r.arrival_times[j]
            return f"event {j + 1} (gold star) appears at t = {when:.2f} s"
        if s["dispatch"][j] > k:
            return f"event {j + 1}: waiting for a free robot"
        if s["capture"][j] <= k:
            measured = float(r.measured[j])
            return (
                f"event {j + 1}, robot {robot}: predicted d/v = {predicted:.2f} s, "
                f"measured {measured:.2f} s (ratio {r.ratios[j]:.2f})"
            )
        if r.abandoned[j] and s["trip_end"][j] <= k:
            return f"event {j + 1}: robot {robot} gave up (predicted d/v = {predicted:.2f} s)"
        return f"event {j + 1}: robot {robot} on the way, predicted d/v = {predicted:.2f} s"

    def _place_events(self, k: int) -> None:
        r, s, j = self.result, self.steps, self.highlight
        state = self.states(k)
        live = state["waiting"] | state["travelling"]
        others = live.copy()
        if j is not None:
            others[j] = False
        sent = state["travelling"][others]
        self._events.set_offsets(r.events[others])
        self._events.set_facecolors(np.where(sent[:, None], to_rgba(EVENT_COLOR), (1, 1, 1, 1)))
        self._events.set_edgecolors(np.where(sent[:, None], to_rgba("black"), to_rgba(EVENT_COLOR)))
        self._abandoned.set_offsets(r.events[state["abandoned"]])
        show = j is not None and bool(live[j])
        self._highlight.set_offsets(r.events[[j]] if show else np.empty((0, 2)))
        # Trips under way (and the highlighted one to its end): path and capture circle.
        trips = (s["dispatch"] <= k) & (k < s["trip_end"])
        if j is not None and s["dispatch"][j] <= k:
            trips[j] = True
        paths, colors = [], []
        for e in np.flatnonzero(trips):
            robot = r.responders[e]
            stop = min(k, int(s["trip_end"][e]) - 1) if e == j else k
            paths.append(self.positions[trail_indices(int(s["dispatch"][e]), stop), robot])
            colors.append(self.colors[robot])
        circles = trips | state["waiting"]
        waiting_color = to_rgba("0.45")
        self._paths.set_segments(paths)
        self._paths.set_colors(colors)
        self._circles.set_offsets(r.events[circles])
        self._circles.set_edgecolors(
            [self.colors[r.responders[e]] if trips[e] else waiting_color
             for e in np.flatnonzero(circles)]
        )  # fmt: skip
        if j is not None and s["dispatch"][j] <= k:
            start = self.positions[s["dispatch"][j], r.responders[j]]
            self._straight.set_data([start[0], r.events[j, 0]], [start[1], r.events[j, 1]])
        else:
            self._straight.set_data([], [])
        text = self.caption(k)
        self._caption.set_text(text)
        self._caption.set_visible(bool(text))

    def frame_rgba(self, k: int) -> NDArray[np.uint8]:
        """RGBA image ``(height, width, 4)`` of step ``k`` (opaque; what the writer takes)."""
        self._place_events(k)
        self._place_robots(k)
        return self._compose(k)


def write_response_video(
    path: str | os.PathLike[str],
    result: ResponseResult,
    domain: tuple[float, float, float, float],
    *,
    window: tuple[float, float] | None = None,
    highlight: int | None = None,
    density: object | None = None,
    fps: int = 30,
    every: int = 2,
) -> int:
    """Top-down MP4 of a response run; returns the number of frames written.

    Robots as in `write_topdown_video` (disks in their colours, numbered, heading arrows of
    length proportional to their top speeds), their stations (squares), the events from their
    appearance (release) until they are reached, or marked abandoned (grey crosses), the
    responder's path to each event and its capture circle, a clock with the events' counts,
    and for ``highlight`` a gold star, the straight line of the d/v model and the caption
    'predicted d/v = 1.84 s, measured 2.31 s' once it is reached (`ResponseFrames`).

    Parameters
    ----------
    path : where the MP4 goes (its directory must exist).
    result : the run (`run_response`); poses ``(T+1, 3, N)`` logged every ``result.dt`` s.
    domain : the arena ``(xmin, xmax, ymin, ymax)`` (a `Domain`, or None: the Robotarium's).
    window : ``(t0, t1)``, the simulated seconds shown; None: the whole run when that is at
        most `RESPONSE_MAX_FRAMES` frames, else the highlighted event's window, else the
        first `RESPONSE_MAX_FRAMES` frames (`response_steps`).
    highlight : event index drawn prominently, or None.
    density : background density, or None (a plain arena).
    fps : frames per second of the video.
    every : frame j shows logged step ``k0 + j * every``.

    Frame size `TOPDOWN_SIZE`. ValueError naming ``window``, ``highlight``, ``fps`` or
    ``every`` when one is bad (before anything is written).
    """
    if not isinstance(result, ResponseResult):
        raise TypeError(f"result must be a ResponseResult, got {type(result).__name__}")
    fps_ = _check_positive(fps, "fps")
    steps = response_steps(result, window, highlight=highlight, every=every)
    dom = Domain.from_any(domain)
    phi = None if density is None else as_density(density)
    frames = ResponseFrames(result, dom, density=phi, highlight=highlight)
    with mp4_writer(path, fps_) as writer:
        for k in steps:
            writer.append_data(frames.frame_rgba(k))
    return len(steps)


# -- camera video ---------------------------------------------------------------------------


def _egl_plugin_path() -> str | None:
    spec = importlib.util.find_spec(_EGL_PLUGIN_MODULE)
    return None if spec is None or spec.origin is None else spec.origin


@functools.lru_cache(maxsize=8)
def _probe_egl(env_key: tuple[tuple[str, str | None], ...]) -> tuple[bool, str]:
    # The child must import this package even from a checkout that is not installed.
    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (root, env.get("PYTHONPATH")) if p)
    try:
        result = subprocess.run(
            [sys.executable, "-c", _PROBE_SCRIPT],
            capture_output=True,
            text=True,
            timeout=EGL_PROBE_TIMEOUT,
            check=False,
            env=env,
        )
    except subprocess.TimeoutExpired:
        return False, f"the EGL test did not finish in {EGL_PROBE_TIMEOUT:.0f} s"
    except OSError as exc:
        return False, f"the EGL test could not start: {exc}"
    if result.returncode == 0 and _PROBE_OK in result.stdout:
        return True, "the EGL plugin renders"
    lines = [line.strip() for line in (result.stdout + "\n" + result.stderr).splitlines()]
    said = [line for line in lines if line and not line.startswith("pybullet build time")]
    detail = said[-1] if said else "no message"
    return (
        False,
        f"the EGL plugin failed in a test process (exit code {result.returncode}: {detail})",
    )


def egl_status() -> tuple[bool, str]:
    """Whether PyBullet's EGL renderer plugin works on this machine, and the reason.

    Tried once per process (and per setting of the EGL-related environment variables) by
    rendering a small scene in a child process, because the plugin ends the whole process when
    EGL is missing, and crashes on some scenes.
    """
    if _egl_plugin_path() is None:
        return False, f"this pybullet has no {_EGL_PLUGIN_MODULE} plugin"
    return _probe_egl(tuple((name, os.environ.get(name)) for name in _EGL_ENV))


def _egl_self_test() -> None:
    """The child process of `egl_status`: a small frame of the real scene through EGL."""
    scene = CameraScene(Domain(), 2, (64, 40), egl=True, quiet=False)  # let it say why
    try:
        rgb = scene.render(np.array([[-0.5, 0.0], [0.5, 0.0]]), np.zeros(2))
    finally:
        scene.close()
    if rgb.shape != (40, 64, 4):
        raise SystemExit(f"EGL frame has shape {rgb.shape}, expected (40, 64, 4)")
    if np.all(rgb == rgb[0, 0]):
        raise SystemExit("EGL frame is blank (one colour)")


@contextlib.contextmanager
def _quiet(*fds: int) -> Iterator[None]:
    """Silence C-level writes to the file descriptors ``fds`` (the EGL plugin prints its GL
    details to stdout and stderr)."""
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError, AttributeError):
            stream.flush()
    saved: list[tuple[int, int]] = []
    try:
        with open(os.devnull, "w") as null:
            for fd in fds:
                try:
                    saved.append((fd, os.dup(fd)))
                except OSError:  # not open: nothing to silence
                    continue
                os.dup2(null.fileno(), fd)
        yield
    finally:
        _flush_c_stdio()  # C's buffered printf output goes to /dev/null, not out later
        for fd, copy in reversed(saved):
            os.dup2(copy, fd)
            os.close(copy)


def _flush_c_stdio() -> None:
    with contextlib.suppress(OSError, AttributeError, TypeError):
        ctypes.CDLL(None).fflush(None)


def base_placement(
    pose: Sequence[float], com_offset: Sequence[float]
) -> tuple[list[float], list[float]]:
    """PyBullet base position and orientation (quaternion) of a GRITSbot at ``pose``
    ``(x, y, theta)``.

    The URDF's base frame sits at the wheel axle, ``WHEEL_RADIUS`` above the pose point (where
    the PyBullet backend loads it), and PyBullet places a base by its centre of mass,
    ``com_offset`` in that frame.
    """
    x, y, theta = (float(c) for c in pose)
    c, s = math.cos(theta), math.sin(theta)
    ox, oy, oz = (float(c_) for c_ in com_offset)
    position = [x + c * ox - s * oy, y + s * ox + c * oy, WHEEL_RADIUS + oz]
    orientation = list(pybullet.getQuaternionFromEuler([0.0, 0.0, theta]))
    return position, orientation


def camera_matrices(
    domain: Domain, size: tuple[int, int]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """PyBullet view and projection matrices of the camera behind the arena's lower edge,
    looking down at its centre."""
    xm = 0.5 * (domain.xmin + domain.xmax)
    ym = 0.5 * (domain.ymin + domain.ymax)
    eye = [xm, ym - CAMERA_BACK * domain.height, CAMERA_UP * domain.height]
    view = pybullet.computeViewMatrix(eye, [xm, ym, 0.0], [0.0, 0.0, 1.0])
    width, height = size
    far = 4.0 * math.hypot(domain.width, domain.height) + eye[2]
    projection = pybullet.computeProjectionMatrixFOV(CAMERA_FOV, width / height, 0.05, far)
    return tuple(view), tuple(projection)


def project(
    points: FloatArray, view: Sequence[float], projection: Sequence[float], size: tuple[int, int]
) -> FloatArray:
    """Pixel coordinates ``(K, 2)`` (x right, y down) of world points ``(K, 3)``."""
    # PyBullet's matrices are column-major 4 x 4.
    v = np.asarray(view, dtype=float).reshape(4, 4).T
    pr = np.asarray(projection, dtype=float).reshape(4, 4).T
    clip = np.column_stack([points, np.ones(points.shape[0])]) @ (pr @ v).T
    ndc = clip[:, :2] / clip[:, 3:4]
    width, height = size
    return np.column_stack([(ndc[:, 0] + 1) * 0.5 * width, (1 - ndc[:, 1]) * 0.5 * height])


@functools.lru_cache(maxsize=16)
def label_font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    """matplotlib's DejaVu Sans Bold at ``size`` pixels for Pillow (its bitmap font without
    FreeType)."""
    try:
        path = font_manager.findfont(FontProperties(family="DejaVu Sans", weight="bold"))
        return ImageFont.truetype(path, size=size)
    except (OSError, ImportError):
        return ImageFont.load_default()


class CameraScene:
    """The arena and ``n`` GRITSbots in a private PyBullet ``DIRECT`` client, rendered by a
    fixed camera.

    Every body has an explicit visual, the first ones boxes, and with EGL the plugin is loaded
    before any body exists and its shadows are off: on this pybullet (3.2.7) the EGL plugin
    crashes the process on a body without a visual shape (a bare plane) or on a mesh visual
    created first, renders nothing for bodies created before it, and its shadow map streaks
    the floor.

    Parameters
    ----------
    domain : the arena.
    n : number of robots.
    size : (width, height) of the frames.
    egl : render with the EGL plugin (the caller checked `egl_status`) instead of
        TinyRenderer. RuntimeError if the plugin does not load.
    quiet : silence what the EGL plugin prints while it loads.
    """

    def __init__(
        self, domain: Domain, n: int, size: tuple[int, int], *, egl: bool, quiet: bool = True
    ) -> None:
        self.size = size
        self.domain = domain
        self.renderer = "egl" if egl else "tiny"
        self._plugin: int | None = None
        cid = pybullet.connect(pybullet.DIRECT)
        if cid < 0:
            raise RuntimeError("could not start a PyBullet server for the camera view")
        self._client: int | None = cid
        try:
            if egl:
                plugin_path = _egl_plugin_path()
                if plugin_path is None:
                    raise RuntimeError(f"this pybullet has no {_EGL_PLUGIN_MODULE} plugin")
                with _quiet(1, 2) if quiet else contextlib.nullcontext():
                    plugin = pybullet.loadPlugin(plugin_path, _EGL_PLUGIN_NAME, physicsClientId=cid)
                if plugin < 0:
                    raise RuntimeError(f"loading the EGL plugin returned {plugin}")
                self._plugin = plugin
                pybullet.configureDebugVisualizer(
                    pybullet.COV_ENABLE_SHADOWS, 0, physicsClientId=cid
                )
            self._flag = pybullet.ER_BULLET_HARDWARE_OPENGL if egl else pybullet.ER_TINY_RENDERER
            self._build_arena(cid)
            self._robots, self._com = self._load_robots(cid, n)
            self.view, self.projection = camera_matrices(domain, size)
        except BaseException:
            self.close()
            raise

    def _box(
        self,
        cid: int,
        half: Sequence[float],
        centre: Sequence[float],
        rgba: Sequence[float],
        collision: int | None = None,
    ) -> int:
        if collision is None:
            collision = pybullet.createCollisionShape(
                pybullet.GEOM_BOX, halfExtents=list(half), physicsClientId=cid
            )
        visual = pybullet.createVisualShape(
            pybullet.GEOM_BOX, halfExtents=list(half), rgbaColor=list(rgba), physicsClientId=cid
        )
        return pybullet.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=collision,
            baseVisualShapeIndex=visual,
            basePosition=list(centre),
            physicsClientId=cid,
        )

    def _build_arena(self, cid: int) -> None:
        """Four low walls, then the arena's surface: one upward-facing quad (a box's top face
        would be shaded by its corners' slanted normals in the EGL renderer) on the ground
        plane's collision shape."""
        d = self.domain
        xm, ym = 0.5 * (d.xmin + d.xmax), 0.5 * (d.ymin + d.ymax)
        hw, hh = 0.5 * d.width, 0.5 * d.height
        t, z = WALL_THICKNESS, 0.5 * WALL_HEIGHT
        wall = (0.25, 0.27, 0.3, 1.0)
        self._box(cid, (hw + t, 0.5 * t, z), (xm, d.ymin - 0.5 * t, z), wall)
        self._box(cid, (hw + t, 0.5 * t, z), (xm, d.ymax + 0.5 * t, z), wall)
        self._box(cid, (0.5 * t, hh, z), (d.xmin - 0.5 * t, ym, z), wall)
        self._box(cid, (0.5 * t, hh, z), (d.xmax + 0.5 * t, ym, z), wall)
        # The EGL plugin reads meshes only from files, so the quad is a small OBJ file.
        with tempfile.TemporaryDirectory(prefix="robotarium-floor-") as folder:
            obj = Path(folder) / "floor.obj"
            obj.write_text(
                f"v {d.xmin!r} {d.ymin!r} 0\nv {d.xmax!r} {d.ymin!r} 0\n"
                f"v {d.xmax!r} {d.ymax!r} 0\nv {d.xmin!r} {d.ymax!r} 0\n"
                "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
                "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
            )
            floor = pybullet.createVisualShape(
                pybullet.GEOM_MESH,
                fileName=str(obj),
                rgbaColor=[0.93, 0.93, 0.9, 1.0],
                physicsClientId=cid,
            )
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=cid)
        pybullet.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=plane,
            baseVisualShapeIndex=floor,
            physicsClientId=cid,
        )

    @staticmethod
    def _load_robots(cid: int, n: int) -> tuple[list[int], tuple[float, float, float]]:
        urdf = gritsbot_urdf()
        colors = robot_colors(n)
        flags = pybullet.URDF_ENABLE_CACHED_GRAPHICS_SHAPES | pybullet.URDF_USE_INERTIA_FROM_FILE
        robots = []
        for i in range(n):
            body = pybullet.loadURDF(urdf, useFixedBase=True, flags=flags, physicsClientId=cid)
            # The body (the base's first visual) in the robot's colour; the marker stays white.
            pybullet.changeVisualShape(
                body, -1, shapeIndex=0, rgbaColor=list(colors[i]), physicsClientId=cid
            )
            robots.append(body)
        com = pybullet.getDynamicsInfo(robots[0], -1, physicsClientId=cid)[3]
        return robots, tuple(com)

    def place(self, positions: FloatArray, headings: FloatArray) -> None:
        """Move the robots to ``positions`` ``(N, 2)`` with ``headings`` ``(N,)``."""
        cid = self._require()
        for body, (x, y), theta in zip(
            self._robots, positions.tolist(), headings.tolist(), strict=True
        ):
            position, orientation = base_placement((x, y, theta), self._com)
            pybullet.resetBasePositionAndOrientation(
                body, position, orientation, physicsClientId=cid
            )

    def render(self, positions: FloatArray, headings: FloatArray) -> NDArray[np.uint8]:
        """RGBA image ``(height, width, 4)`` (opaque) of the robots at ``positions`` ``(N, 2)``
        with ``headings`` ``(N,)``."""
        self.place(positions, headings)
        width, height = self.size
        # The EGL plugin prints GL details on its first renders.
        with _quiet(1) if self._plugin is not None else contextlib.nullcontext():
            image = pybullet.getCameraImage(
                width,
                height,
                viewMatrix=self.view,
                projectionMatrix=self.projection,
                renderer=self._flag,
                flags=pybullet.ER_NO_SEGMENTATION_MASK,
                shadow=0,
                physicsClientId=self._require(),
                **LIGHT,
            )
        return np.asarray(image[2], dtype=np.uint8).reshape(height, width, 4)

    def base_poses(self) -> FloatArray:
        """Where PyBullet holds the robots' bases (centres of mass), ``(N, 3)``; for checks."""
        cid = self._require()
        return np.array(
            [
                pybullet.getBasePositionAndOrientation(b, physicsClientId=cid)[0]
                for b in self._robots
            ]
        )

    def _require(self) -> int:
        if self._client is None:
            raise RuntimeError("this CameraScene is closed")
        return self._client

    def close(self) -> None:
        """Unload the plugin and disconnect the client. Safe to call more than once."""
        cid, self._client = self._client, None
        if cid is None:
            return
        with _quiet(1, 2):
            if self._plugin is not None:
                pybullet.unloadPlugin(self._plugin, physicsClientId=cid)
            if pybullet.isConnected(physicsClientId=cid):
                pybullet.disconnect(physicsClientId=cid)

    def __enter__(self) -> CameraScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def annotate_frame(
    rgb: NDArray[np.uint8],
    positions: FloatArray,
    view: Sequence[float],
    projection: Sequence[float],
    caption: str,
) -> NDArray[np.uint8]:
    """``rgb`` (RGB or RGBA) with each robot's number (from 1) drawn above it and ``caption``
    top left."""
    height, width = rgb.shape[:2]
    font = label_font(max(10, height // 24))
    above = np.column_stack([positions, np.full(positions.shape[0], 0.14)])
    pixels = project(above, view, projection, (width, height))
    picture = Image.fromarray(rgb)
    draw = ImageDraw.Draw(picture)
    for i, (u, v) in enumerate(pixels.tolist()):
        draw.text(
            (u, v), str(i + 1), fill="black", font=font, anchor="mb", stroke_width=2,
            stroke_fill="white",
        )  # fmt: skip
    draw.text((8, 6), caption, fill="white", font=font, stroke_width=2, stroke_fill="black")
    return np.asarray(picture)


def open_camera_scene(
    domain: Domain, n: int, size: tuple[int, int], renderer: Renderer
) -> CameraScene:
    """A `CameraScene` with the renderer asked for: "tiny"; "egl" or "auto" use EGL when it
    works here, else TinyRenderer with a `RuntimeWarning` that says why."""
    if renderer not in ("auto", "tiny", "egl"):
        raise ValueError(f"renderer must be 'auto', 'tiny' or 'egl', got {renderer!r}")
    if renderer != "tiny":
        ok, reason = egl_status()
        if ok:
            try:
                return CameraScene(domain, n, size, egl=True)
            except RuntimeError as exc:
                reason = str(exc)
        warnings.warn(
            f"renderer={renderer!r}: EGL is not available ({reason}); using PyBullet's "
            "TinyRenderer",
            RuntimeWarning,
            stacklevel=3,
        )
    return CameraScene(domain, n, size, egl=False)


def write_camera_video(
    path: str | os.PathLike[str],
    positions: ArrayLike,
    headings: ArrayLike,
    domain: Domain | Sequence[float] | None,
    *,
    fps: float = 30,
    every: int = 1,
    size: Sequence[int] = CAMERA_SIZE,
    renderer: Renderer = "auto",
    dt: float = TIME_STEP,
    numbers: bool = True,
) -> tuple[int, str]:
    """3-D MP4 of a run rendered by PyBullet without a display.

    Returns ``(frames, renderer)``: ``len(range(0, T+1, every))`` and the renderer used,
    "tiny" or "egl".

    Parameters
    ----------
    path : where the MP4 goes (its directory must exist).
    positions : (T+1, N, 2) robot positions, m.
    headings : (T+1, N) headings, rad, or None: the direction of motion (`headings_from_motion`;
        an ideal single-integrator run has no headings).
    domain : the arena (None: the Robotarium's).
    fps, every : as in `write_topdown_video`.
    size : (width, height) of the frames, even pixels.
    renderer : "tiny" (TinyRenderer, CPU), "egl" (the EGL plugin) or "auto" (EGL when it
        works here). "egl" and "auto" fall back to TinyRenderer with a `RuntimeWarning` naming
        the reason when EGL does not work.
    dt : seconds per step, for the clock drawn on the frames.
    numbers : draw each robot's number (from 1) above it, and the clock.
    """
    p, h = _check_trajectory(positions, headings)
    if h is None:
        h = headings_from_motion(p)
    steps, n = p.shape[:2]
    fps = _check_positive(fps, "fps")
    every = _check_int(every, "every", 1)
    dt = _check_positive(dt, "dt")
    width, height = _check_size(size)
    if renderer not in ("auto", "tiny", "egl"):
        raise ValueError(f"renderer must be 'auto', 'tiny' or 'egl', got {renderer!r}")
    indices = range(0, steps, every)
    with open_camera_scene(Domain.from_any(domain), n, (width, height), renderer) as scene:
        with mp4_writer(path, fps) as writer:
            for k in indices:
                rgb = scene.render(p[k], h[k])
                if numbers:
                    caption = f"t = {k * dt:.2f} s"
                    rgb = annotate_frame(rgb, p[k], scene.view, scene.projection, caption)
                writer.append_data(rgb)
        used = scene.renderer
    return len(indices), used


__all__ = [
    "CAMERA_SIZE",
    "TOPDOWN_SIZE",
    "ArenaFrames",
    "CameraScene",
    "ResponseFrames",
    "TopDownFrames",
    "annotate_frame",
    "base_placement",
    "camera_matrices",
    "capture_radius_of",
    "egl_status",
    "event_steps",
    "grid_outline_segments",
    "headings_from_motion",
    "mp4_writer",
    "open_camera_scene",
    "project",
    "response_steps",
    "trail_indices",
    "trail_polylines",
    "write_camera_video",
    "write_response_video",
    "write_topdown_video",
]
