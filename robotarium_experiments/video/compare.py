"""The comparison video: every controller's run side by side from the common start on one
clock, from above (density, each controller's own cells, robots, trails), with each one's cost
so far (`CompareFrames`, `write_compare_video`).

Frame ``j`` shows step ``k = j * every`` of every run; a run that stopped earlier (it
converged) holds its last formation and says so. Beneath the panels, one clock and the cost of
each run so far relative to its own start (each controller descends its own cost: H, H_p or
H_v, so the curves share an axis only as fractions of where they began).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from matplotlib.lines import Line2D
from numpy.typing import ArrayLike, NDArray

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.kinds import CELL_KINDS, check_kind
from robotarium_experiments.figures import (
    KIND_NAMES,
    check_figure_weights,
    new_figure,
    policy_color,
    policy_name,
)
from robotarium_experiments.video.checks import at_least, check_trajectory
from robotarium_experiments.video.encoding import mp4_writer
from robotarium_experiments.video.topdown import (
    EXACT_OUTLINE_ROBOTS,
    TOPDOWN_RESOLUTION,
    TopDownFrames,
)
from robotarium_sim.constants import TIME_STEP
from robotarium_sim.validation import count, real

#: Size of each controller's panel, (width, height) pixels, and of the strip beneath.
PANEL_SIZE: tuple[int, int] = (640, 420)
STRIP_HEIGHT = 180


@dataclass(frozen=True, eq=False)
class CompareRun:
    """One controller's run for `write_compare_video`.

    positions : (T+1, N, 2), m; headings : (T+1, N) rad or None; costs : (T+1,) its own cost;
    kind, weights : its partition ("voronoi", "power" with w_i, "mw" with v_i).
    """

    positions: ArrayLike
    headings: ArrayLike | None
    costs: ArrayLike
    kind: str
    weights: ArrayLike | None = None


class _Panel(TopDownFrames):
    """A `TopDownFrames` whose title names the controller and its cost at the step shown."""

    def __init__(self, name: str, steps: int, costs: FloatArray, **kwargs: object) -> None:
        self.name = name
        self.steps = steps  # the run's own last step
        self.costs = costs
        super().__init__(**kwargs)  # type: ignore[arg-type]

    def clock(self, k: int) -> str:
        """The title: the controller, its cost at step ``k`` and whether it has stopped."""
        own = min(k, self.steps)
        done = "   (converged)" if k >= self.steps else ""
        return f"{policy_name(self.name)}   cost {self.costs[own]:.4g}{done}"


class CompareFrames:
    """Frames of the comparison video: one `TopDownFrames` panel per run, side by side, and a
    strip with the clock and the costs so far.

    Parameters are those of `write_compare_video` (checked there), with the runs' arrays
    padded to a common length (``steps + 1`` rows, a stopped run repeating its last).
    """

    def __init__(
        self,
        runs: Mapping[str, CompareRun],
        speeds: FloatArray,
        density: Density,
        domain: Domain,
        *,
        trail_steps: int,
        dt: float,
        panel: tuple[int, int],
        strip: int,
        resolution: Sequence[int],
    ) -> None:
        self.names = list(runs)
        self.dt = dt
        self.lengths: dict[str, int] = {}
        self.costs: dict[str, FloatArray] = {}
        self.panels: list[_Panel] = []
        arrays = {name: check_trajectory(r.positions, r.headings) for name, r in runs.items()}
        self.steps = max(p.shape[0] for p, _ in arrays.values()) - 1
        n = next(iter(arrays.values()))[0].shape[1]
        checked = []
        for name, run in runs.items():  # every run checked before any panel is drawn
            p, h = arrays[name]
            last = p.shape[0] - 1
            costs = np.asarray(run.costs, dtype=float)
            if costs.shape != (last + 1,) or not np.all(np.isfinite(costs)):
                raise ValueError(
                    f"runs[{name!r}].costs must be finite with shape ({last + 1},), got shape "
                    f"{costs.shape}"
                )
            if p.shape[1] != n:
                raise ValueError(
                    f"runs[{name!r}].positions must have {n} robots like the first run"
                )
            kind = check_kind(run.kind, CELL_KINDS)
            weights = run.weights if not (kind == "mw" and run.weights is None) else speeds
            checked.append((name, p, h, kind, check_figure_weights(kind, weights, n)))
            self.lengths[name], self.costs[name] = last, costs
        for name, p, h, kind, w in checked:
            last = self.lengths[name]
            pad = self.steps - last
            p = np.concatenate([p, np.repeat(p[-1:], pad, axis=0)])
            if h is not None:
                h = np.concatenate([h, np.repeat(h[-1:], pad, axis=0)])
            self.panels.append(
                _Panel(
                    name,
                    last,
                    self.costs[name],
                    positions=p,
                    headings=h,
                    speeds=speeds,
                    density=density,
                    domain=domain,
                    kind=kind,
                    weights=w,
                    trail_steps=trail_steps,
                    dt=dt,
                    size=panel,
                    resolution=resolution,
                    exact=n <= EXACT_OUTLINE_ROBOTS,
                    label=f"{KIND_NAMES[kind]} cells",
                    colorbar=False,
                )
            )
        self._strip_init((panel[0] * len(self.panels), strip))

    def _strip_init(self, size: tuple[int, int]) -> None:
        fig = self.figure = new_figure(size)
        fig.set_layout_engine("none")  # the axes are placed by hand
        ax = fig.add_axes((0.06, 0.22, 0.92, 0.58))
        ax.set_xlim(0.0, max(self.steps, 1) * self.dt)
        top = max(float(np.max(c / c[0])) if c[0] > 0 else 1.0 for c in self.costs.values())
        ax.set_ylim(0.0, max(1.05, 1.05 * top))
        ax.set_xlabel("time (s)")
        ax.set_ylabel("cost / start")
        ax.grid(alpha=0.3)
        self._lines: dict[str, Line2D] = {}
        for i, name in enumerate(self.names):
            (line,) = ax.plot([], [], color=policy_color(name, i), lw=2, label=policy_name(name))
            line.set_animated(True)
            self._lines[name] = line
        ax.legend(loc="upper right", fontsize=9, ncol=len(self.names))
        self._clock = fig.text(0.06, 0.86, " ", fontsize=14, weight="bold")
        self._clock.set_animated(True)
        self.axes = ax
        fig.canvas.draw()
        self._background = fig.canvas.copy_from_bbox(fig.bbox)

    def clock(self, k: int) -> str:
        """The one clock of every panel at step ``k``."""
        return f"t = {k * self.dt:.2f} s   (step {k}, every controller from the same start)"

    def strip(self, k: int) -> NDArray[np.uint8]:
        """RGBA ``(strip, width, 4)``: the clock and each run's cost up to step ``k``."""
        canvas = self.figure.canvas
        canvas.restore_region(self._background)
        for name, line in self._lines.items():
            own = min(k, self.lengths[name])
            costs = self.costs[name]
            steps = np.arange(own + 1)
            scale = costs[0] if costs[0] > 0 else 1.0
            line.set_data(steps * self.dt, costs[: own + 1] / scale)
            self.axes.draw_artist(line)
        self._clock.set_text(self.clock(k))
        self.figure.draw_artist(self._clock)
        return np.asarray(canvas.buffer_rgba())

    def frame(self, k: int) -> NDArray[np.uint8]:
        """RGB ``(panel height + strip, panels x panel width, 3)`` of step ``k``."""
        top = np.concatenate([p.frame_rgba(k)[..., :3] for p in self.panels], axis=1)
        return np.concatenate([top, self.strip(k)[..., :3]], axis=0)


def write_compare_video(
    path: str | os.PathLike[str],
    runs: Mapping[str, CompareRun],
    speeds: ArrayLike,
    density: Density | object,
    domain: Domain | Sequence[float] | None,
    *,
    fps: float = 30,
    every: int = 1,
    trail: int = 60,
    dt: float = TIME_STEP,
    panel: Sequence[int] = PANEL_SIZE,
    strip: int = STRIP_HEIGHT,
    resolution: Sequence[int] = TOPDOWN_RESOLUTION,
) -> int:
    """The controllers' runs side by side on one clock as an MP4; returns the number of frames,
    ``len(range(0, steps + 1, every))`` with ``steps`` the longest run's.

    Parameters
    ----------
    path : where the MP4 goes (its directory must exist).
    runs : controller name -> `CompareRun`, in panel order (left to right); the same robots
        (N) in every run, from the same start.
    speeds : (N,) maximum speeds, m/s (arrow lengths; the MW weights of an "mw" run without
        weights).
    density, domain : the background and the arena (None: the Robotarium's).
    fps, every, trail, dt : as in `write_topdown_video`.
    panel : (width, height) of each panel, even pixels; strip : height of the strip beneath
        (clock and costs), even pixels.
    resolution : (rows, cols) of the label grid the cells are filled from.
    """
    if not runs:
        raise ValueError("runs must name at least one run")
    v = np.asarray(speeds, dtype=float)
    if v.ndim != 1 or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"speeds must be finite and positive with shape (N,), got {v!r}")
    fps = real("fps", fps, positive=True)
    every = count("every", every, positive=True)
    trail = count("trail", trail)
    dt = real("dt", dt, positive=True)
    width, height = (int(x) for x in panel)
    strip = at_least("strip", strip, 16)
    if width < 16 or height < 16 or width % 2 or height % 2 or strip % 2:
        raise ValueError(
            f"panel and strip must be even and at least 16 pixels, got {panel}, {strip}"
        )
    frames = CompareFrames(
        runs,
        v,
        as_density(density),
        Domain.from_any(domain),
        trail_steps=trail * every,
        dt=dt,
        panel=(width, height),
        strip=strip,
        resolution=resolution,
    )
    indices = range(0, frames.steps + 1, every)
    with mp4_writer(path, fps) as writer:
        for k in indices:
            writer.append_data(frames.frame(k))
    return len(indices)
