"""The top-down video of a response run: `ResponseFrames` (stations, events, trips, capture
circles, the highlighted event and its caption over `ArenaFrames`), the steps and event times
it shows (`response_steps`, `event_steps`) and `write_response_video`."""

from __future__ import annotations

import math
import os
from collections.abc import Callable
from typing import Any

import numpy as np
from matplotlib.artist import Artist
from matplotlib.collections import EllipseCollection, LineCollection
from matplotlib.colors import to_rgba
from matplotlib.lines import Line2D
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.response import ResponseResult
from robotarium_experiments.video.encoding import mp4_writer
from robotarium_experiments.video.frames import TOPDOWN_SIZE, ArenaFrames, trail_indices
from robotarium_sim.validation import count, real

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
    """The capture radius ``result`` was run with, m."""
    return float(result.capture_radius)


def event_steps(result: ResponseResult) -> dict[str, IntArray]:
    """Per event ``(M,)``, the logged steps (``T + 1`` when it never happens) at which it
    appears (``"release"``), a robot is sent (``"dispatch"``), it is reached (``"capture"``),
    and its responder's trip ends (``"trip_end"``: the capture, or for an abandoned event when
    its responder gave up; never for an event still on the way when the run stopped)."""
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
    trip_end = np.minimum(capture, steps(result.abandon_times, np.round))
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
    every = count("every", every, positive=True)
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
    fps_ = real("fps", fps, positive=True)
    steps = response_steps(result, window, highlight=highlight, every=every)
    dom = Domain.from_any(domain)
    phi = None if density is None else as_density(density)
    frames = ResponseFrames(result, dom, density=phi, highlight=highlight)
    with mp4_writer(path, fps_) as writer:
        for k in steps:
            writer.append_data(frames.frame_rgba(k))
    return len(steps)
