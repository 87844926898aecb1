"""results.json: building it from a run's outcomes, and checking a file against its schema.

The schema is documented in the README section on scenarios (``SCHEMA_VERSION`` 1);
`check_results` is its executable form: required keys, their types and shapes. The response
entries (top-level ``"response"`` and ``policies.<name>.response``) were added to version 1
without a bump: they are additive, and a file without them (written before) still conforms.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray
from coverage_policies.metrics import ResponseTimes
from coverage_policies.response import ResponseResult, summarize
from coverage_policies.runs import RunResult

SCHEMA_VERSION = 1

#: Summary statistics stored for each rule and target set, seconds.
STATISTICS: tuple[str, ...] = ("mean", "median", "p95", "worst")
RULES: tuple[str, ...] = ("owner", "fastest")

#: Per-event quantities summarised in each response entry (`summarize`: count, mean, median,
#: p5, p95, min, max; null statistics when count is 0).
RESPONSE_SUMMARIES: tuple[str, ...] = (
    "measured",
    "predicted",
    "predicted_from_station",
    "predicted_to_capture",
    "ratio",
    "capture_ratio",
    "waiting",
    "total",
)
#: Integer counts of each response entry.
RESPONSE_COUNTS: tuple[str, ...] = (
    "events",
    "captured",
    "abandoned",
    "unserved",
    "served_by_non_owner",
    "detoured",
    "return_detour_steps",
    "steps",
    "barrier_failures",
)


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


def summary(times: ResponseTimes) -> dict[str, float]:
    """``{"mean", "median", "p95", "worst"}`` of a `ResponseTimes`, seconds."""
    return {name: float(getattr(times, name)) for name in STATISTICS}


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


def response_summary(values: FloatArray) -> dict[str, float | None]:
    """`summarize` of the finite ``values`` with NaN statistics as None (JSON null)."""
    return {k: _finite_or_none(v) for k, v in summarize(values).items()}


def response_entry(run: ResponseRun) -> dict[str, Any]:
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
    return {
        "events": m,
        "captured": n_captured,
        "abandoned": n_abandoned,
        "unserved": m - n_captured - n_abandoned,
        "served_by_non_owner": int(r.handed_over.sum()),
        "detoured": int((r.detours > 0).sum()),
        "return_detour_steps": int(r.return_detours),
        "measured": response_summary(r.measured),
        "predicted": response_summary(r.predicted),
        "predicted_from_station": response_summary(r.predicted_from_station),
        "predicted_to_capture": response_summary(
            np.where(np.isfinite(r.predicted), r.predicted_to_capture, np.nan)
        ),
        "ratio": response_summary(r.ratios),
        "capture_ratio": response_summary(r.capture_ratios),
        "waiting": response_summary(r.waiting),
        "total": response_summary(r.waiting + r.measured),
        "departures": {
            group: {k: _finite_or_none(v) for k, v in stats.items()}
            for group, stats in r.departures().items()
        },
        "safety": {**r.safety.to_dict(), "checked_by": "testbed"},
        "barrier_failures": int(r.barrier_failures),
        "completed": bool(r.completed),
        "steps": int(r.steps),
        "simulated_time_s": float(r.steps * r.dt),
        "max_time_s": float(run.max_time),
        "wall_time_s": float(run.wall_time),
    }


def policy_entry(
    outcome: PolicyOutcome, speeds: FloatArray, history_points: int, *, response: bool = False
) -> dict:
    """The results.json entry of one policy; with ``response`` (the scenario has a
    ``response`` section) also its ``"response"`` object, one `response_entry` per mode."""
    run = outcome.run
    idx = subsample_indices(run.costs.size, history_points)
    entry = {
        "kind": outcome.kind,
        "cost": outcome.cost_name,
        "cell_weights": None if outcome.cell_weights is None else outcome.cell_weights.tolist(),
        "final_poses": outcome.final_poses.tolist(),
        "speeds": speeds.tolist(),
        "steps": int(run.steps),
        "converged": bool(run.converged),
        "tolerance": float(run.tolerance),
        "simulated_time_s": float(run.duration),
        "wall_time_s": float(run.wall_time),
        "initial_cost": float(run.costs[0]),
        "final_cost": float(run.costs[-1]),
        "max_distance_to_centroid": float(run.distances[-1].max()),
        "cost_history": run.costs[idx].tolist(),
        "cost_history_steps": idx.tolist(),
        "cost_history_subsampled": bool(idx.size < run.costs.size),
        "safety": outcome.safety,
        "barrier_failures": int(run.barrier_failures),
        "targets": {
            count: {rule: summary(t) for rule, t in rules.items()}
            for count, rules in outcome.targets.items()
        },
        "target_sets": [{rule: summary(t) for rule, t in s.items()} for s in outcome.target_sets],
    }
    if response:
        entry["response"] = {mode: response_entry(r) for mode, r in outcome.responses.items()}
    return entry


# -- the checker ------------------------------------------------------------------------------

_NUMBER = (int, float)


def _is_number(value: Any) -> bool:
    return isinstance(value, _NUMBER) and not isinstance(value, bool)


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _matrix(value: Any, rows: int, cols: int) -> bool:
    return (
        isinstance(value, list)
        and len(value) == rows
        and all(
            isinstance(r, list) and len(r) == cols and all(_is_number(x) for x in r) for r in value
        )
    )


def _vector(value: Any, n: int | None = None) -> bool:
    return (
        isinstance(value, list)
        and (n is None or len(value) == n)
        and all(_is_number(x) for x in value)
    )


def _check_stats(where: str, value: Any, problems: list[str]) -> None:
    if not isinstance(value, Mapping):
        problems.append(f"{where}: must be an object")
        return
    for rule in RULES:
        stats = value.get(rule)
        if not isinstance(stats, Mapping):
            problems.append(f"{where}.{rule}: missing or not an object")
            continue
        for name in STATISTICS:
            if not _is_number(stats.get(name)) or stats[name] < 0:
                problems.append(f"{where}.{rule}.{name}: must be a number >= 0")
        if all(_is_number(stats.get(k)) for k in ("median", "p95", "worst")) and not (
            stats["median"] <= stats["p95"] <= stats["worst"]
        ):
            problems.append(f"{where}.{rule}: needs median <= p95 <= worst")


def _check_safety(where: str, safety: Any, problems: list[str]) -> None:
    """A safety report: an object with integer counts >= 0."""
    if not isinstance(safety, Mapping):
        problems.append(f"{where}: must be an object")
        return
    for key in ("collisions", "boundary_violations", "steps"):
        if not _is_int(safety.get(key)) or safety[key] < 0:
            problems.append(f"{where}.{key}: must be an integer >= 0")


def _check_summary(where: str, value: Any, problems: list[str], *, ratio: bool = False) -> None:
    if not isinstance(value, Mapping):
        problems.append(f"{where}: must be an object")
        return
    count = value.get("count")
    if not _is_number(count) or count < 0:
        problems.append(f"{where}.count: must be a number >= 0")
        count = None
    keys = ("mean", "median", "p5", "p95") if ratio else ("mean", "median", "p95")
    for key in keys:
        if key not in value:
            problems.append(f"{where}.{key}: missing")
        elif value[key] is None:
            if count is not None and count > 0:
                problems.append(f"{where}.{key}: null only when count is 0")
        elif not _is_number(value[key]):
            problems.append(f"{where}.{key}: must be a number or null")
    if all(_is_number(value.get(k)) for k in ("median", "p95")) and value["median"] > value["p95"]:
        problems.append(f"{where}: needs median <= p95")


def _check_response_entry(where: str, value: Any, problems: list[str]) -> None:
    if not isinstance(value, Mapping):
        problems.append(f"{where}: must be an object")
        return
    for key in RESPONSE_COUNTS:
        if not _is_int(value.get(key)) or value[key] < 0:
            problems.append(f"{where}.{key}: must be an integer >= 0")
    if all(_is_int(value.get(k)) for k in ("events", "captured", "abandoned", "unserved")) and (
        value["captured"] + value["abandoned"] + value["unserved"] != value["events"]
    ):
        problems.append(f"{where}: needs captured + abandoned + unserved == events")
    for key in RESPONSE_SUMMARIES:
        _check_summary(f"{where}.{key}", value.get(key), problems, ratio=key == "ratio")
    departures = value.get("departures")
    if not isinstance(departures, Mapping) or "all" not in departures:
        problems.append(f"{where}.departures: must be an object with an 'all' group")
    else:
        for group, stats in departures.items():
            _check_summary(f"{where}.departures.{group}", stats, problems)
    _check_safety(f"{where}.safety", value.get("safety"), problems)
    if not isinstance(value.get("completed"), bool):
        problems.append(f"{where}.completed: must be true or false")
    for key in ("simulated_time_s", "max_time_s", "wall_time_s"):
        if not _is_number(value.get(key)) or value[key] < 0:
            problems.append(f"{where}.{key}: must be a number >= 0")


def _response_modes(response: Any, problems: list[str]) -> list[str]:
    """The modes of the top-level ``response`` object (checking it); [] if it is null."""
    if response is None:
        return []
    if not isinstance(response, Mapping):
        problems.append("response: must be an object or null")
        return []
    modes = response.get("modes")
    if not (isinstance(modes, list) and modes and all(m in ("single", "stream") for m in modes)):
        problems.append("response.modes: must be a non-empty list of 'single' / 'stream'")
        modes = []
    if not (response.get("file") is None or isinstance(response.get("file"), str)):
        problems.append("response.file: must be a relative path string or null")
    for key in ("events", "stream_events"):
        if not _is_int(response.get(key)) or response[key] < 1:
            problems.append(f"response.{key}: must be an integer >= 1")
    for key in ("capture_radius", "dwell", "wall_margin"):
        if not _is_number(response.get(key)) or response[key] < 0:
            problems.append(f"response.{key}: must be a number >= 0")
    if response.get("rule") not in ("owner", "fastest"):
        problems.append("response.rule: must be 'owner' or 'fastest'")
    paired = response.get("paired", {})
    if not isinstance(paired, Mapping):
        problems.append("response.paired: must be an object")
    else:
        for mode, value in paired.items():
            where = f"response.paired.{mode}"
            if not isinstance(value, Mapping) or not _is_int(value.get("events")):
                problems.append(f"{where}: must be an object with an integer 'events'")
                continue
            for key in ("predicted_mean", "measured_mean", "total_mean"):
                means = value.get(key)
                if not isinstance(means, Mapping) or not all(
                    m is None or _is_number(m) for m in means.values()
                ):
                    problems.append(f"{where}.{key}: must map policies to numbers or null")
    return list(modes)


#: The density kinds of results.json's ``density`` entries.
DENSITY_KINDS = ("paper", "gaussian_mixture", "uniform")

#: The renderers a camera video's ``renderer`` may name.
CAMERA_RENDERERS: tuple[str, ...] = ("osmesa", "egl", "tiny")


def check_results(data: Any) -> list[str]:
    """Problems of a parsed results.json against schema version 1 (empty when it conforms)."""
    problems: list[str] = []
    if not isinstance(data, Mapping):
        return ["results: must be an object"]
    top: dict[str, tuple[type, ...]] = {
        "schema_version": (int,),
        "scenario": (str,),
        "status": (str,),
        "interrupted": (bool,),
        "backend": (str,),
        "seed": (int,),
        "dt": _NUMBER,
        "robots": (dict,),
        "targets": (dict,),
        "policies": (dict,),
        "figures": (list,),
        "videos": (list,),
        "files": (dict,),
        "warnings": (list,),
        "notes": (list,),
    }
    for key, types in top.items():
        if key not in data:
            problems.append(f"{key}: missing")
        elif not isinstance(data[key], types) or (
            isinstance(data[key], bool) and bool not in types
        ):
            problems.append(f"{key}: must be of type {'/'.join(t.__name__ for t in types)}")
    if problems:
        return problems
    if data["schema_version"] != SCHEMA_VERSION:
        problems.append(f"schema_version: must be {SCHEMA_VERSION}")
    if data["status"] not in ("running", "complete", "interrupted", "failed"):
        problems.append("status: must be 'running', 'complete', 'interrupted' or 'failed'")
    if data["status"] == "running" and not isinstance(data.get("phase"), str):
        problems.append("phase: a running run names its phase")
    if data["interrupted"] != (data["status"] == "interrupted"):
        problems.append("interrupted: must be true exactly when status is 'interrupted'")
    robots = data["robots"]
    n = robots.get("count")
    if not _is_int(n) or n < 1:
        return [*problems, "robots.count: must be an integer >= 1"]
    for key in ("speeds", "gains"):
        if not _vector(robots.get(key), n):
            problems.append(f"robots.{key}: must be a list of {n} numbers")
    if not _matrix(robots.get("initial_poses"), n, 3):
        problems.append(f"robots.initial_poses: must be {n} x 3 numbers")
    targets = data["targets"]
    counts = targets.get("counts")
    if not (isinstance(counts, list) and all(_is_int(c) and c > 0 for c in counts)):
        problems.append("targets.counts: must be a list of positive integers")
        counts = []
    sets = targets.get("sets_of_100")
    if not _is_int(sets) or sets < 0:
        problems.append("targets.sets_of_100: must be an integer >= 0")
        sets = 0
    # Absent in files written before the Sigma readings existed: (23) as printed.
    density = data.get("density")
    if density is not None:
        for role in ("policies", "targets"):
            entry = density.get(role) if isinstance(density, Mapping) else None
            if not isinstance(entry, Mapping) or entry.get("kind") not in DENSITY_KINDS:
                problems.append(f"density.{role}: must be an object with a kind")
            elif entry.get("sigma_reading") not in (
                (None,) if entry["kind"] != "paper" else ("covariance", "standard_deviation")
            ):
                problems.append(f"density.{role}.sigma_reading: not a reading of its kind")
    if not data["policies"] and data["status"] == "complete":
        problems.append("policies: a complete run has at least one policy")
    # Absent in files written before response runs existed: the same as null.
    response = data.get("response")
    modes = _response_modes(response, problems)
    for name, entry in data["policies"].items():
        where = f"policies.{name}"
        if not isinstance(entry, Mapping):
            problems.append(f"{where}: must be an object")
            continue
        if not _matrix(entry.get("final_poses"), n, 3):
            problems.append(f"{where}.final_poses: must be {n} x 3 numbers")
        if not _vector(entry.get("speeds"), n):
            problems.append(f"{where}.speeds: must be a list of {n} numbers")
        if not _is_int(entry.get("steps")) or entry["steps"] < 0:
            problems.append(f"{where}.steps: must be an integer >= 0")
        if not isinstance(entry.get("converged"), bool):
            problems.append(f"{where}.converged: must be true or false")
        history = entry.get("cost_history")
        steps_at = entry.get("cost_history_steps")
        if not _vector(history) or not history:
            problems.append(f"{where}.cost_history: must be a non-empty list of numbers")
        elif not (
            isinstance(steps_at, list)
            and len(steps_at) == len(history)
            and all(_is_int(s) for s in steps_at)
            and steps_at == sorted(steps_at)
            and _is_int(entry.get("steps"))
            and steps_at[-1] == entry["steps"]
        ):
            problems.append(
                f"{where}.cost_history_steps: must be increasing step numbers, one per cost, "
                "ending at steps"
            )
        _check_safety(f"{where}.safety", entry.get("safety"), problems)
        scored = entry.get("targets")
        if not isinstance(scored, Mapping):
            problems.append(f"{where}.targets: must be an object")
        else:
            # Policies are scored together after the runs; an interrupted run may have none.
            if scored or data["status"] == "complete":
                missing = {str(c) for c in counts} - set(scored)
                if missing:
                    problems.append(f"{where}.targets: missing counts {sorted(missing)}")
            for count, value in scored.items():
                if not (isinstance(count, str) and count.isdigit()):
                    problems.append(f"{where}.targets: key {count!r} must be a count string")
                _check_stats(f"{where}.targets.{count}", value, problems)
        target_sets = entry.get("target_sets")
        if not isinstance(target_sets, list):
            problems.append(f"{where}.target_sets: must be a list")
        else:
            if target_sets or data["status"] == "complete":
                if len(target_sets) != sets:
                    problems.append(f"{where}.target_sets: must have {sets} entries")
            for i, value in enumerate(target_sets):
                _check_stats(f"{where}.target_sets[{i}]", value, problems)
        if response is None:
            if "response" in entry:
                problems.append(f"{where}.response: present but the top-level response is null")
            continue
        runs = entry.get("response")
        if not isinstance(runs, Mapping):
            problems.append(f"{where}.response: must be an object")
            continue
        # Response runs follow the targets; an interrupted run may have only some.
        if data["status"] == "complete":
            missing = [m for m in modes if m not in runs]
            if missing:
                problems.append(f"{where}.response: missing modes {missing}")
        for mode, value in runs.items():
            if mode not in modes:
                problems.append(f"{where}.response.{mode}: not in response.modes")
            _check_response_entry(f"{where}.response.{mode}", value, problems)
    for i, item in enumerate(data["figures"]):
        if not isinstance(item, str):
            problems.append(f"figures[{i}]: must be a relative path string")
    for i, item in enumerate(data["videos"]):
        if not (isinstance(item, Mapping) and isinstance(item.get("file"), str)):
            problems.append(f"videos[{i}]: must be an object with a 'file' path")
        elif not _is_int(item.get("frames")):
            problems.append(f"videos[{i}].frames: must be an integer")
        elif item.get("view") == "camera" and item.get("renderer") not in CAMERA_RENDERERS:
            problems.append(
                f"videos[{i}].renderer: a camera video's must be one of {list(CAMERA_RENDERERS)}"
            )
        elif not isinstance(item.get("renderer", ""), str):
            problems.append(f"videos[{i}].renderer: must be a string")
    return problems
