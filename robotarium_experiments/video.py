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
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Literal

import imageio.v2 as imageio
import numpy as np
import pybullet
from matplotlib import font_manager
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.font_manager import FontProperties
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike, NDArray
from PIL import Image, ImageDraw, ImageFont

from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.partitions import GridPartitioner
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


def trail_polylines(positions: FloatArray, k: int, span: int) -> list[FloatArray]:
    """Each robot's path over steps ``max(0, k - span) .. k`` of ``positions`` ``(T+1, N, 2)``
    as a polyline ``(K, 2)`` of at most about `TRAIL_POINTS` points (always ending at k)."""
    start = max(0, k - span)
    idx = np.arange(start, k + 1, max(1, (k - start) // TRAIL_POINTS))
    if idx[-1] != k:
        idx = np.append(idx, k)
    window = positions[idx]
    return [window[:, i, :] for i in range(positions.shape[1])]


class TopDownFrames:
    """Frames of the top-down view, drawn into RGB arrays by one reused Agg figure.

    The layout is computed once, and what does not move (density, colour bar, axes) is drawn
    once and restored from a copy each frame. The cell tints are blended into that copy with
    numpy (a lookup of the label grid per pixel), the moving vector artists (outlines, trails,
    robots, arrows, the arena's edge, the clock) are drawn by matplotlib, and the robots'
    numbers are put on with Pillow in matplotlib's own font (far cheaper than text artists).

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
        self.positions = positions
        self.headings = headings
        self.domain = domain
        self.kind = kind
        self.weights = weights
        self.trail_steps = trail_steps
        self.dt = dt
        self.exact = exact
        self.grid = GridPartitioner(domain, density, resolution)
        n = positions.shape[1]
        colors = robot_colors(n)
        alpha = round(CELL_ALPHA * 255)
        # Robot colours times the tint's opacity, for the blend (see `_blend_tints`).
        self._tints = (np.round(colors[:, :3] * 255) * alpha).astype(np.uint16)
        self._alpha = alpha
        self._arrow_length = ARROW_LENGTH * speeds / float(speeds.max())
        self._kind_label = f"{KIND_NAMES[kind]} cells · arrows: heading, length ∝ max speed"

        self.figure = fig = new_figure(size)
        ax = fig.add_subplot()
        arena_axes(ax, domain)
        image = draw_density(ax, density, domain)
        fig.colorbar(image, ax=ax, label=DENSITY_LABEL, shrink=0.85)
        first = positions[0]
        self._edges = LineCollection([], colors="black", linewidths=1.2, zorder=3)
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
        for artist in (self._edges, self._trails, self._bodies):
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
        ax.set_title(self._kind_label, loc="right", fontsize=10)
        self._title = ax.set_title(" ", loc="left", fontsize=12)
        edge = next(a for a in ax.patches if isinstance(a, Rectangle))
        moving = [edge, self._edges, self._trails, self._bodies, self._title]
        moving += [self._arrows] if self._arrows is not None else []
        self._moving = sorted(moving, key=lambda a: a.get_zorder())
        for artist in self._moving:
            artist.set_animated(True)
        self.axes = ax
        canvas = fig.canvas
        canvas.draw()  # lays out and draws everything that does not move
        fig.set_layout_engine("none")  # keep that layout: the background copy must match
        self._background = canvas.copy_from_bbox(fig.bbox)
        self._pixel_map(np.asarray(canvas.buffer_rgba()))
        self._font = label_font(max(10, round(size[1] / 55)))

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
        pk = self.positions[k]
        labels = self.labels(k)
        if self.exact:
            clipped = inside(pk, self.domain)
            cells = exact_loops(
                clipped, self.kind, self.weights, self.domain, max_step=OUTLINE_STEP
            )
            self._edges.set_segments([loop for loops in cells for loop in loops])
        else:
            self._edges.set_segments(list(grid_outline_segments(labels, self.domain)))
        span = self.trail_steps
        self._trails.set_segments(trail_polylines(self.positions, k, span) if span else [])
        self._bodies.set_offsets(pk)
        if self._arrows is not None and self.headings is not None:
            self._arrows.set_offsets(pk)
            heading = self.headings[k]
            self._arrows.set_UVC(
                self._arrow_length * np.cos(heading), self._arrow_length * np.sin(heading)
            )
        last = self.positions.shape[0] - 1
        self._title.set_text(f"t = {k * self.dt:.2f} s   (step {k} of {last})")
        canvas = self.figure.canvas
        canvas.restore_region(self._background)
        buffer = np.asarray(canvas.buffer_rgba())
        self._blend_tints(buffer, labels)
        for artist in self._moving:
            self.axes.draw_artist(artist)
        picture = Image.fromarray(buffer)
        height = buffer.shape[0]
        draw = ImageDraw.Draw(picture)
        offset = 0.6 * ROBOT_DIAMETER
        for i, (u, v) in enumerate(self.axes.transData.transform(pk + offset).tolist()):
            draw.text(
                (u, height - v), str(i + 1), fill="black", font=self._font, anchor="lb",
                stroke_width=2, stroke_fill="white",
            )  # fmt: skip
        return np.asarray(picture)

    def frame(self, k: int) -> NDArray[np.uint8]:
        """RGB image ``(height, width, 3)`` of step ``k``."""
        return np.ascontiguousarray(self.frame_rgba(k)[..., :3])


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
    "CameraScene",
    "TopDownFrames",
    "annotate_frame",
    "base_placement",
    "camera_matrices",
    "egl_status",
    "grid_outline_segments",
    "headings_from_motion",
    "mp4_writer",
    "open_camera_scene",
    "project",
    "trail_polylines",
    "write_camera_video",
    "write_topdown_video",
]
