"""The top-down video of a coverage run: `TopDownFrames` (`ArenaFrames` over the density with
the cells of the current positions, filled from a coarse label grid recomputed every frame and
outlined exactly for up to `EXACT_OUTLINE_ROBOTS` robots) and `write_topdown_video`."""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from typing import Literal

import numpy as np
from matplotlib.collections import LineCollection
from numpy.typing import ArrayLike, NDArray

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.kinds import CELL_KINDS, check_kind
from coverage_policies.partitions import GridPartitioner
from robotarium_experiments.figures import (
    CELL_ALPHA,
    KIND_NAMES,
    check_figure_weights,
    exact_loops,
    inside,
)
from robotarium_experiments.video.checks import check_trajectory, frame_size
from robotarium_experiments.video.encoding import mp4_writer
from robotarium_experiments.video.frames import TOPDOWN_SIZE, ArenaFrames
from robotarium_sim.constants import TIME_STEP
from robotarium_sim.validation import count, real

#: Label grid of the top-down video's cells, (rows, cols): coarse, for speed.
TOPDOWN_RESOLUTION: tuple[int, int] = (100, 160)
#: "auto" outlines: exact cell boundaries up to this many robots, the label grid's beyond.
EXACT_OUTLINE_ROBOTS = 20
#: Spacing of the points along the exact outlines' arcs in the video, m.
OUTLINE_STEP = 0.02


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


class TopDownFrames(ArenaFrames):
    """Frames of the top-down view of a coverage run: `ArenaFrames` over the density with the
    cells of the current positions.

    The cell tints are blended into the background copy with numpy (a lookup of the label grid
    per pixel); the outlines are drawn with the moving artists.

    Parameters are those of `write_topdown_video` (checked there), and ``label`` (the text at
    the top right; None: the cells' kind) and ``colorbar`` (the density's colour bar).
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
        label: str | None = None,
        colorbar: bool = True,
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
            label=label or f"{KIND_NAMES[kind]} cells · arrows: heading, length ∝ max speed",
            colorbar=colorbar,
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
    p, h = check_trajectory(positions, headings)
    steps, n = p.shape[:2]
    v = np.asarray(speeds, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"speeds must be finite and positive with shape ({n},), got {v!r}")
    kind = check_kind(kind, CELL_KINDS)
    if kind == "mw" and weights is None:
        weights = v
    w = check_figure_weights(kind, weights, n)
    fps = real("fps", fps, positive=True)
    every = count("every", every, positive=True)
    trail = count("trail", trail)
    dt = real("dt", dt, positive=True)
    width, height = frame_size(size)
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
