"""The log of a response run (`ResponseResult`) and the statistics it is read with.

`coverage_policies.response.run_response` returns it; its module docstring describes the run.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coverage_policies.array_types import FloatArray, IntArray

if TYPE_CHECKING:
    from robotarium_sim.safety import SafetyReport


#: Keys of `summarize`.
SUMMARY_KEYS = ("count", "mean", "median", "p5", "p95", "min", "max")
Summary = dict[str, float]


@dataclass(frozen=True, eq=False)
class ResponseResult:
    """Per-event log of a response run (M events, N robots).

    Attributes
    ----------
    events : (M, 2) event points, m.
    arrival_times : (M,) when each event appeared, s (single-event mode: when it was released).
    dispatch_times : (M,) when a robot was sent, s (NaN if never).
    capture_times : (M,) when the responder's centre came within ``capture_radius``, s (NaN if
        never).
    responders : (M,) robot sent (-1 if none).
    owners : (M,) the robot the rule names first (owner of the cell, or fastest overall).
    handed_over : (M,) True when the responder is not the owner (the owner was busy).
    abandoned : (M,) True when the responder gave up (see ``give_up`` of `run_response`).
    predicted : (M,) ``||q - p_r|| / v_r`` from the responder's position at dispatch, s.
    predicted_from_station : (M,) the same from the responder's station, s.
    predicted_to_capture : (M,) ``max(||q - p_r|| - capture_radius, 0) / v_r`` from the
        position at dispatch: the straight drive at top speed to the capture circle, s.
    measured : (M,) capture minus dispatch time, s.
    waiting : (M,) dispatch minus arrival time, s.
    heading_error : (M,) |heading error| of the responder towards the event at dispatch, rad.
    barrier_steps : (M,) travel steps in which the barrier changed the responder's command.
    min_clearance : (M,) least centre distance from the responder to another robot during
        travel, m (inf for one robot).
    wall_distance : (M,) distance of the event to the nearest wall of ``boundary``, m.
    stations : (3, N) the stations (starting poses).
    speeds : (N,) top speeds used, m/s.
    poses : (steps + 1, 3, N) every pose read.
    steps, dt : control steps taken and their length, s.
    completed : True when every event was served and every robot is idle on its station again.
    safety : the testbed's `SafetyReport` at the end.
    barrier_failures : certificate calls that braked.
    capture_radius : the capture radius used, m.
    abandon_times : (M,) when the responder gave up, s (NaN if it did not).
    detours : (M,) steps the responder spent on a deadlock detour while travelling to the event
        (see the module docstring).
    return_detours : steps spent on detours while returning to a station (all robots).
    """

    events: FloatArray
    arrival_times: FloatArray
    dispatch_times: FloatArray
    capture_times: FloatArray
    responders: IntArray
    owners: IntArray
    handed_over: NDArray[np.bool_]
    abandoned: NDArray[np.bool_]
    predicted: FloatArray
    predicted_from_station: FloatArray
    predicted_to_capture: FloatArray
    measured: FloatArray
    waiting: FloatArray
    heading_error: FloatArray
    barrier_steps: IntArray
    min_clearance: FloatArray
    wall_distance: FloatArray
    stations: FloatArray
    speeds: FloatArray
    poses: FloatArray
    steps: int
    dt: float
    completed: bool
    safety: SafetyReport
    barrier_failures: int
    capture_radius: float
    abandon_times: FloatArray
    detours: IntArray
    return_detours: int

    @property
    def captured(self) -> NDArray[np.bool_]:
        """(M,) events a robot reached."""
        return np.isfinite(self.capture_times)

    @property
    def ratios(self) -> FloatArray:
        """(M,) measured / predicted travel time (NaN where not captured or predicted is 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.predicted > 0, self.measured / self.predicted, np.nan)

    @property
    def capture_ratios(self) -> FloatArray:
        """(M,) measured / `predicted_to_capture` (NaN where not captured or that is 0): the
        excess over a straight drive at top speed, the capture radius taken off."""
        with np.errstate(divide="ignore", invalid="ignore"):
            p = self.predicted_to_capture
            return np.where(p > 0, self.measured / p, np.nan)

    def ratio_summary(self, which: Literal["ratios", "capture_ratios"] = "ratios") -> Summary:
        """`summarize` of the finite `ratios` (or `capture_ratios`)."""
        if which not in ("ratios", "capture_ratios"):
            raise ValueError(f"which must be 'ratios' or 'capture_ratios', got {which!r}")
        return summarize(getattr(self, which))

    def departures(
        self,
        *,
        turn_angle: float = math.pi / 2,
        barrier_steps: int = 10,
        wall_distance: float = 0.2,
    ) -> dict[str, Summary]:
        """Where measured departs from predicted: `summarize` of the ratios by group.

        Groups (an event can be in several): ``"turn"`` heading error at dispatch above
        ``turn_angle`` and ``"ahead"`` below ``turn_angle / 2``; ``"barrier"`` the barrier
        changed the responder's command in more than ``barrier_steps`` steps and
        ``"clear"`` in none; ``"wall"`` the event within ``wall_distance`` of a wall;
        ``"detour"`` the responder took a deadlock detour on its way; ``"all"``.
        """
        r = self.ratios
        groups = {
            "all": np.ones(r.shape, dtype=bool),
            "ahead": self.heading_error < turn_angle / 2,
            "turn": self.heading_error > turn_angle,
            "clear": self.barrier_steps == 0,
            "barrier": self.barrier_steps > barrier_steps,
            "wall": self.wall_distance < wall_distance,
            "detour": self.detours > 0,
        }
        return {name: summarize(r[mask]) for name, mask in groups.items()}


def summarize(values: ArrayLike) -> Summary:
    """Count, mean, median, 5th and 95th percentile, min and max of the finite ``values``
    (NaN statistics, count 0, when there are none)."""
    a = np.asarray(values, dtype=float).reshape(-1)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {k: (0.0 if k == "count" else math.nan) for k in SUMMARY_KEYS}
    return {
        "count": float(a.size),
        "mean": float(a.mean()),
        "median": float(np.median(a)),
        "p5": float(np.percentile(a, 5)),
        "p95": float(np.percentile(a, 95)),
        "min": float(a.min()),
        "max": float(a.max()),
    }
