"""results.json's entries built from a run's outcomes: `PolicyOutcome` (one policy's run
and scores) into `PolicyEntry`, `ResponseRun` into `ResponseEntry`.

The schema is the models of `robotarium_experiments.results_schema` (version
`SCHEMA_VERSION`); files are checked by `robotarium_experiments.results_check.check_results`
(re-exported here).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray
from coverage_policies.metrics import ResponseTimes
from coverage_policies.response import ResponseResult, summarize
from coverage_policies.runs import RunResult
from robotarium_experiments.results_check import check_results
from robotarium_experiments.results_schema import (
    SCHEMA_VERSION,
    PolicyEntry,
    ResponseEntry,
    RuleStats,
    Safety,
    Summary,
    TimeStats,
)

__all__ = [
    "RULES",
    "SCHEMA_VERSION",
    "STATISTICS",
    "PolicyOutcome",
    "ResponseRun",
    "check_results",
    "policy_entry",
    "response_entry",
    "response_summary",
    "rule_stats",
    "subsample_indices",
    "summary",
]

#: Summary statistics stored for each rule and target set, seconds.
STATISTICS: tuple[str, ...] = ("mean", "median", "p95", "worst")
RULES: tuple[str, ...] = ("owner", "fastest")


@dataclass(frozen=True, eq=False)
class ResponseRun:
    """One finished response run of a policy: the `ResponseResult`, the simulated-time cap it
    ran under (s) and the computer time it took (s)."""

    result: ResponseResult
    max_time: float
    wall_time: float


@dataclass(eq=False)
class PolicyOutcome:
    """One finished policy run and its scores.

    Attributes
    ----------
    run : the `RunResult`.
    final_poses : (N, 3) ``[x, y, theta]`` at the end (the points the policy was evaluated
        at, with the robots' headings).
    headings : (T+1, N) headings (the testbed's; derived from the motion on the ideal backend).
    safety : the safety report as a dict (``SafetyReport.to_dict()`` plus ``checked_by``).
    kind, cell_weights : the policy's partition and its weights (None, power w_i or v_i).
    targets : count (str) -> rule -> `ResponseTimes`.
    target_sets : per set of 100, rule -> `ResponseTimes`.
    responses : response mode (``"single"``, ``"stream"``) -> `ResponseRun`, the modes that
        finished.
    """

    run: RunResult
    final_poses: FloatArray
    headings: FloatArray
    safety: dict[str, Any]
    kind: str
    cell_weights: FloatArray | None
    cost_name: str
    targets: dict[str, dict[str, ResponseTimes]] = field(default_factory=dict)
    target_sets: list[dict[str, ResponseTimes]] = field(default_factory=list)
    responses: dict[str, ResponseRun] = field(default_factory=dict)


def summary(times: ResponseTimes) -> TimeStats:
    """``{"mean", "median", "p95", "worst"}`` of a `ResponseTimes`, seconds."""
    return TimeStats(**{name: float(getattr(times, name)) for name in STATISTICS})


def rule_stats(rules: dict[str, ResponseTimes]) -> RuleStats:
    """The `summary` of each rule's times (``owner``, ``fastest``)."""
    return RuleStats(**{rule: summary(times) for rule, times in rules.items()})


def subsample_indices(length: int, points: int) -> NDArray[np.intp]:
    """At most ``points`` indices of ``range(length)``, evenly strided, always with the last."""
    if length <= points:
        return np.arange(length)
    every = -(-(length - 1) // (points - 1)) if points > 1 else length
    idx = np.arange(0, length, every)
    if idx[-1] != length - 1:
        idx = np.append(idx[: points - 1], length - 1)
    return idx


def _finite_or_none(value: float) -> float | None:
    return float(value) if np.isfinite(value) else None


def response_summary(values: FloatArray) -> Summary:
    """`summarize` of the finite ``values`` with NaN statistics as None (JSON null)."""
    return Summary(**{k: _finite_or_none(v) for k, v in summarize(values).items()})


def response_entry(run: ResponseRun) -> ResponseEntry:
    """The results.json entry of one response run (one policy, one mode).

    Per-event summaries: ``measured`` (capture minus dispatch), ``predicted`` (the d/v from
    the responder's position at dispatch), ``predicted_from_station``, ``predicted_to_capture``
    (the straight drive to the capture circle), ``ratio`` (measured / predicted),
    ``capture_ratio`` (measured / predicted_to_capture), ``waiting`` (dispatch minus arrival)
    and ``total`` (waiting + measured); each over the events where it is defined.
    """
    r = run.result
    captured = r.captured
    m = int(r.events.shape[0])
    n_captured, n_abandoned = int(captured.sum()), int(r.abandoned.sum())
    return ResponseEntry(
        events=m,
        captured=n_captured,
        abandoned=n_abandoned,
        unserved=m - n_captured - n_abandoned,
        served_by_non_owner=int(r.handed_over.sum()),
        detoured=int((r.detours > 0).sum()),
        return_detour_steps=int(r.return_detours),
        measured=response_summary(r.measured),
        predicted=response_summary(r.predicted),
        predicted_from_station=response_summary(r.predicted_from_station),
        predicted_to_capture=response_summary(
            np.where(np.isfinite(r.predicted), r.predicted_to_capture, np.nan)
        ),
        ratio=response_summary(r.ratios),
        capture_ratio=response_summary(r.capture_ratios),
        waiting=response_summary(r.waiting),
        total=response_summary(r.waiting + r.measured),
        departures={
            group: Summary(**{k: _finite_or_none(v) for k, v in stats.items()})
            for group, stats in r.departures().items()
        },
        safety=Safety(**r.safety.to_dict(), checked_by="testbed"),
        barrier_failures=int(r.barrier_failures),
        completed=bool(r.completed),
        steps=int(r.steps),
        simulated_time_s=float(r.steps * r.dt),
        max_time_s=float(run.max_time),
        wall_time_s=float(run.wall_time),
    )


def policy_entry(
    outcome: PolicyOutcome, speeds: FloatArray, history_points: int, *, response: bool = False
) -> PolicyEntry:
    """The results.json entry of one policy; with ``response`` (the scenario has a
    ``response`` section) also its ``"response"`` object, one `response_entry` per mode."""
    run = outcome.run
    idx = subsample_indices(run.costs.size, history_points)
    runs = {mode: response_entry(r) for mode, r in outcome.responses.items()}
    return PolicyEntry(
        kind=outcome.kind,
        cost=outcome.cost_name,
        cell_weights=None if outcome.cell_weights is None else outcome.cell_weights.tolist(),
        final_poses=outcome.final_poses.tolist(),
        speeds=speeds.tolist(),
        steps=int(run.steps),
        converged=bool(run.converged),
        tolerance=float(run.tolerance),
        simulated_time_s=float(run.duration),
        wall_time_s=float(run.wall_time),
        initial_cost=float(run.costs[0]),
        final_cost=float(run.costs[-1]),
        max_distance_to_centroid=float(run.distances[-1].max()),
        cost_history=run.costs[idx].tolist(),
        cost_history_steps=idx.tolist(),
        cost_history_subsampled=bool(idx.size < run.costs.size),
        safety=Safety(**outcome.safety),
        barrier_failures=int(run.barrier_failures),
        targets={count: rule_stats(rules) for count, rules in outcome.targets.items()},
        target_sets=[rule_stats(s) for s in outcome.target_sets],
        # Only with a response section: absent from the document otherwise.
        **({"response": runs} if response else {}),
    )
