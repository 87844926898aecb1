"""The 3-D video of a run: the arena's floor and low walls and the GRITSbot URDF reset to each
frame's poses in a private PyBullet ``DIRECT`` client (`CameraScene`), a heading arrow on each
robot, numbers and clock drawn on with Pillow, `write_camera_video`.

Three renderers draw the same PyBullet scene through the same camera:

- ``"osmesa"``: every body's visual shapes drawn with OpenGL in Mesa's off-screen context
  (`gl_scene`, `osmesa`): per-pixel lighting, 4x multisampling, the floor textured with the
  density (blue low to yellow high) and the current cells' boundaries drawn on it.
- ``"egl"``: PyBullet's EGL plugin (`egl`; on Mesa's llvmpipe without a GPU).
- ``"tiny"``: PyBullet's TinyRenderer (CPU, always there).

EGL and TinyRenderer show the density on the floor too, but not the cells. ``"auto"`` takes the
first that works of OSMesa, EGL, TinyRenderer and says in one warning why it passed over the
others.

The scene is :mod:`~robotarium_experiments.video.camera_scene`, the camera and the scene's sizes
:mod:`~robotarium_experiments.video.camera_view`; their names are re-exported here, but a setting
is read where it is defined, so change or patch it there. The renderer is picked here
(`open_camera_scene`, which asks this module's ``osmesa_status`` and ``egl_status``).
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image, ImageDraw

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.kinds import CELL_KINDS, check_kind
from coverage_policies.partitions import GridPartitioner
from robotarium_experiments.figures import check_figure_weights, exact_loops, inside
from robotarium_experiments.video.camera_scene import (
    CELL_LINE_COLOR,
    CELL_LINE_WIDTH,
    CELL_LINE_Z,
    FLOOR_COLOR,
    FLOOR_COLORMAP,
    FLOOR_RANGE,
    FLOOR_WHITE,
    LIGHT,
    RENDERERS,
    CameraScene,
    floor_image,
)
from robotarium_experiments.video.camera_view import (
    ARROW_COLOR,
    ARROW_OUTLINE,
    ARROW_THICKNESS,
    ARROW_Z,
    CAMERA_ELEVATION,
    CAMERA_FOV,
    CAMERA_MARGIN,
    CAMERA_SIZE,
    TINY_PIXEL_OFFSET,
    WALL_HEIGHT,
    WALL_THICKNESS,
    base_placement,
    camera_matrices,
    project,
)
from robotarium_experiments.video.checks import check_trajectory, frame_size
from robotarium_experiments.video.egl import egl_status
from robotarium_experiments.video.encoding import mp4_writer
from robotarium_experiments.video.frames import headings_from_motion, label_font
from robotarium_experiments.video.osmesa import OSMesaUnavailable, osmesa_status
from robotarium_experiments.video.topdown import (
    EXACT_OUTLINE_ROBOTS,
    OUTLINE_STEP,
    grid_outline_segments,
)
from robotarium_sim.constants import TIME_STEP
from robotarium_sim.validation import count, real

__all__ = [
    "ARROW_COLOR",
    "ARROW_OUTLINE",
    "ARROW_THICKNESS",
    "ARROW_Z",
    "CAMERA_ELEVATION",
    "CAMERA_FOV",
    "CAMERA_MARGIN",
    "CAMERA_SIZE",
    "CELL_LINE_COLOR",
    "CELL_LINE_WIDTH",
    "CELL_LINE_Z",
    "FLOOR_COLOR",
    "FLOOR_COLORMAP",
    "FLOOR_RANGE",
    "FLOOR_WHITE",
    "LIGHT",
    "RENDERERS",
    "RENDERER_CHOICES",
    "TINY_PIXEL_OFFSET",
    "WALL_HEIGHT",
    "WALL_THICKNESS",
    "CameraScene",
    "CameraVideo",
    "Renderer",
    "annotate_frame",
    "base_placement",
    "camera_matrices",
    "cell_lines",
    "floor_image",
    "open_camera_scene",
    "project",
    "write_camera_video",
]

Renderer = Literal["auto", "osmesa", "egl", "tiny"]
#: What may be asked for: a renderer, or the first that works of them.
RENDERER_CHOICES: tuple[str, ...] = ("auto", *RENDERERS)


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
    font = label_font(max(10, height // 26))
    # Above and beside the robot (up and to the right in the frame), clear of its arrow.
    beside = np.column_stack([positions + 0.045, np.full(positions.shape[0], ARROW_Z)])
    pixels = project(beside, view, projection, (width, height))
    picture = Image.fromarray(rgb)
    draw = ImageDraw.Draw(picture)
    for i, (u, v) in enumerate(pixels.tolist()):
        draw.text(
            (u, v), str(i + 1), fill="black", font=font, anchor="lb", stroke_width=2,
            stroke_fill="white",
        )  # fmt: skip
    draw.text((8, 6), caption, fill="white", font=font, stroke_width=2, stroke_fill="black")
    return np.asarray(picture)


def _passed_over(renderer: str, reasons: list[tuple[str, str]], used: str) -> None:
    names = {"osmesa": "OSMesa", "egl": "EGL", "tiny": "TinyRenderer"}
    why = "; ".join(f"{names[r]} is not available ({reason})" for r, reason in reasons)
    final = "PyBullet's TinyRenderer" if used == "tiny" else names[used]
    warnings.warn(f"renderer={renderer!r}: {why}; using {final}", RuntimeWarning, stacklevel=3)


def open_camera_scene(
    domain: Domain,
    n: int,
    size: tuple[int, int],
    renderer: Renderer,
    *,
    density: Density | None = None,
) -> CameraScene:
    """A `CameraScene` with the renderer asked for, or the next that works here.

    "tiny" is TinyRenderer; "osmesa" and "auto" try OSMesa, then EGL, then TinyRenderer; "egl"
    tries EGL, then TinyRenderer. Passing over one issues a `RuntimeWarning` (one line) that
    says why.
    """
    if renderer not in RENDERER_CHOICES:
        raise ValueError(f"renderer must be one of {RENDERER_CHOICES}, got {renderer!r}")
    order = {"auto": RENDERERS, "osmesa": RENDERERS, "egl": ("egl", "tiny"), "tiny": ("tiny",)}
    reasons: list[tuple[str, str]] = []
    for candidate in order[renderer]:
        if candidate != "tiny":
            ok, reason = osmesa_status() if candidate == "osmesa" else egl_status()
            if not ok:
                reasons.append((candidate, reason))
                continue
        try:
            scene = CameraScene(domain, n, size, renderer=candidate, density=density)
        except (OSMesaUnavailable, RuntimeError) as exc:
            if candidate == "tiny":
                raise
            reasons.append((candidate, str(exc)))
            continue
        if reasons:
            _passed_over(renderer, reasons, candidate)
        return scene
    raise AssertionError("unreachable: TinyRenderer is always tried last")


@dataclass(frozen=True)
class CameraVideo:
    """What `write_camera_video` wrote: ``frames``, the ``renderer`` used ("osmesa", "egl",
    "tiny") and, for OpenGL renderers, its ``gl`` vendor, renderer and version strings."""

    frames: int
    renderer: str
    gl: dict[str, str] | None = None


def cell_lines(
    positions: FloatArray,
    kind: str,
    weights: FloatArray | None,
    domain: Domain,
    grid: GridPartitioner | None,
) -> FloatArray:
    """The cells' boundaries at ``positions`` ``(N, 2)`` as floor segments ``(K, 2, 2)``: exact
    outlines when ``grid`` is None, else the label grid's staircase edges."""
    clipped = inside(positions, domain)
    if grid is None:
        loops = exact_loops(clipped, kind, weights, domain, max_step=OUTLINE_STEP)
        segments = [
            np.stack([loop, np.roll(loop, -1, axis=0)], axis=1) for cell in loops for loop in cell
        ]
        return np.concatenate(segments) if segments else np.zeros((0, 2, 2))
    labels = grid.partition(clipped, kind, weights, labels=True).labels
    if labels is None:  # the partitioner always returns labels when asked
        raise RuntimeError("the grid partitioner returned no labels")
    return grid_outline_segments(labels, domain)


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
    density: Density | object | None = None,
    kind: str | None = None,
    weights: ArrayLike | None = None,
    outlines: Literal["auto", "exact", "grid"] = "auto",
) -> CameraVideo:
    """3-D MP4 of a run rendered without a display; returns a `CameraVideo` (frames:
    ``len(range(0, T+1, every))``, the renderer used and its GL strings).

    Parameters
    ----------
    path : where the MP4 goes (its directory must exist).
    positions : (T+1, N, 2) robot positions, m.
    headings : (T+1, N) headings, rad, or None: the direction of motion (`headings_from_motion`;
        an ideal single-integrator run has no headings).
    domain : the arena (None: the Robotarium's).
    fps, every : as in `write_topdown_video`.
    size : (width, height) of the frames, even pixels.
    renderer : "osmesa" (Mesa's off-screen OpenGL), "egl" (PyBullet's EGL plugin), "tiny"
        (TinyRenderer) or "auto" (the first that works of OSMesa, EGL, TinyRenderer). One that
        does not work here falls back to the next with a `RuntimeWarning` naming the reason.
    dt : seconds per step, for the clock drawn on the frames.
    numbers : draw each robot's number (from 1) beside it, and the clock.
    density : shown on the floor (None: a plain floor).
    kind, weights : the cells whose boundaries the OSMesa renderer draws on the floor
        ("voronoi", "power" with the power weights, "mw" with the speeds; None: no cells).
    outlines : the cells' boundaries from the exact geometry ("exact"), the label grid
        ("grid") or "auto" (exact up to `EXACT_OUTLINE_ROBOTS` robots).
    """
    p, h = check_trajectory(positions, headings)
    if h is None:
        h = headings_from_motion(p)
    steps, n = p.shape[:2]
    fps = real("fps", fps, positive=True)
    every = count("every", every, positive=True)
    dt = real("dt", dt, positive=True)
    width, height = frame_size(size)
    if renderer not in RENDERER_CHOICES:
        raise ValueError(f"renderer must be one of {RENDERER_CHOICES}, got {renderer!r}")
    if outlines not in ("auto", "exact", "grid"):
        raise ValueError(f"outlines must be 'auto', 'exact' or 'grid', got {outlines!r}")
    d = Domain.from_any(domain)
    phi = None if density is None else as_density(density)
    w = None
    if kind is not None:
        kind = check_kind(kind, CELL_KINDS)
        w = check_figure_weights(kind, weights, n)
    indices = range(0, steps, every)
    with open_camera_scene(d, n, (width, height), renderer, density=phi) as scene:
        grid = None
        draw_cells = kind is not None and scene.renderer == "osmesa"
        if draw_cells and (outlines == "grid" or (outlines == "auto" and n > EXACT_OUTLINE_ROBOTS)):
            grid = GridPartitioner(d, phi if phi is not None else 1.0, (200, 320))
        with mp4_writer(path, fps) as writer:
            for k in indices:
                lines = cell_lines(p[k], kind, w, d, grid) if draw_cells and kind else None
                rgb = scene.render(p[k], h[k], lines=lines)
                if numbers:
                    caption = f"t = {k * dt:.2f} s"
                    rgb = annotate_frame(rgb, p[k], scene.view, scene.projection, caption)
                writer.append_data(rgb)
        return CameraVideo(len(indices), scene.renderer, scene.gl)
