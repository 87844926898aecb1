"""Reading results.json: `check_results` (the problems of a parsed file, empty when it
conforms), `parse_results` (the `Results` model, or ValueError listing the problems) and
`upgrade_results` (a version-1 document as version 2).

The structure (keys, types, signs) is the models' (`results_schema`); what the models cannot
say alone is checked here, with the same paths in the messages: lengths that follow
``robots.count``, median <= p95 <= worst, the counts that must add up, which entries a
complete run must have, and that a policy has response runs exactly when the run has a
response section.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from typing import Any

from pydantic import ValidationError

from robotarium_experiments.results_schema import (
    CAMERA_RENDERERS,
    RESPONSE_SUMMARIES,
    SCHEMA_VERSION,
    PolicyEntry,
    ResponseEntry,
    Results,
    RuleStats,
    Summary,
)

#: The versions `check_results` reads: version 1 through `upgrade_results`.
READABLE_VERSIONS = (1, SCHEMA_VERSION)

#: What a version-1 file without a ``density`` entry used: density (23) as printed.
PRINTED_DENSITY: dict[str, Any] = {"kind": "paper", "sigma_reading": "covariance"}


def upgrade_results(data: Mapping[str, Any]) -> dict[str, Any]:
    """``data`` as a version-2 document (a copy; a version-2 one is returned as it is).

    Version 1 had the same keys, but three could be absent in files written before they
    existed, each with a meaning that version 2 writes out: ``phase`` (before the run
    directory's marker: null), ``density`` (before the Sigma readings: density (23) as
    printed for both roles) and ``response`` (before response runs: null).
    """
    out = dict(data)
    if out.get("schema_version") != 1:
        return out
    out["schema_version"] = SCHEMA_VERSION
    out.setdefault("phase", None)
    out.setdefault("density", {"policies": dict(PRINTED_DENSITY), "targets": dict(PRINTED_DENSITY)})
    out.setdefault("response", None)
    return out


def _where(loc: tuple[int | str, ...]) -> str:
    """A pydantic location as the messages write it: ``policies.lloyd.target_sets[0]``."""
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else f"{'.' if out else ''}{part}"
    return out or "results"


def _message(error: Any) -> str:
    kind = error["type"]
    if kind == "missing":
        return "missing"
    if kind == "extra_forbidden":
        return f"not a key of schema version {SCHEMA_VERSION}"
    text = str(error["msg"])
    return text.removeprefix("Value error, ")


def _structure(data: Mapping[str, Any]) -> tuple[Results | None, list[str]]:
    try:
        return Results.model_validate(data), []
    except ValidationError as error:
        return None, [f"{_where(e['loc'])}: {_message(e)}" for e in error.errors()]


def check_results(data: Any) -> list[str]:
    """Problems of a parsed results.json (version 1 or 2) against schema version 2, empty
    when it conforms (a version-1 file is read through `upgrade_results`)."""
    if not isinstance(data, Mapping):
        return ["results: must be an object"]
    version = data.get("schema_version")
    if "schema_version" in data and version not in READABLE_VERSIONS:
        return [f"schema_version: must be one of {list(READABLE_VERSIONS)}, got {version!r}"]
    results, problems = _structure(upgrade_results(data))
    if results is None:
        return problems
    return list(_consistency(results))


def parse_results(data: Any) -> Results:
    """The `Results` of a parsed results.json (version 1 or 2); ValueError listing
    `check_results`' problems when it does not conform."""
    problems = check_results(data)
    if problems:
        raise ValueError("results.json does not conform:\n" + "\n".join(problems))
    return Results.model_validate(upgrade_results(data))


# -- what the models cannot say alone ---------------------------------------------------------


def _matrix(value: list[list[float]], rows: int, cols: int) -> bool:
    return len(value) == rows and all(len(row) == cols for row in value)


def _rule_stats(where: str, value: RuleStats) -> Iterator[str]:
    for rule in ("owner", "fastest"):
        s = getattr(value, rule)
        if not s.median <= s.p95 <= s.worst:
            yield f"{where}.{rule}: needs median <= p95 <= worst"


def _summary(where: str, value: Summary) -> Iterator[str]:
    for key in ("mean", "median", "p5", "p95", "min", "max"):
        if getattr(value, key) is None and value.count > 0:
            yield f"{where}.{key}: null only when count is 0"
    if value.median is not None and value.p95 is not None and value.median > value.p95:
        yield f"{where}: needs median <= p95"


def _response_entry(where: str, value: ResponseEntry) -> Iterator[str]:
    if value.captured + value.abandoned + value.unserved != value.events:
        yield f"{where}: needs captured + abandoned + unserved == events"
    for key in RESPONSE_SUMMARIES:
        yield from _summary(f"{where}.{key}", getattr(value, key))
    if "all" not in value.departures:
        yield f"{where}.departures: must have an 'all' group"
    for group, stats in value.departures.items():
        yield from _summary(f"{where}.departures.{group}", stats)


def _policy(where: str, entry: PolicyEntry, results: Results) -> Iterator[str]:
    n = results.robots.count
    complete = results.status == "complete"
    if not _matrix(entry.final_poses, n, 3):
        yield f"{where}.final_poses: must be {n} x 3 numbers"
    if len(entry.speeds) != n:
        yield f"{where}.speeds: must be a list of {n} numbers"
    if entry.cell_weights is not None and len(entry.cell_weights) != n:
        yield f"{where}.cell_weights: must be null or a list of {n} numbers"
    steps_at = entry.cost_history_steps
    if not (
        len(steps_at) == len(entry.cost_history)
        and steps_at == sorted(steps_at)
        and steps_at[-1] == entry.steps
    ):
        yield (
            f"{where}.cost_history_steps: must be increasing step numbers, one per cost, "
            "ending at steps"
        )
    # Policies are scored together after the runs; an interrupted run may have none.
    if entry.targets or complete:
        missing = {str(c) for c in results.targets.counts} - set(entry.targets)
        if missing:
            yield f"{where}.targets: missing counts {sorted(missing)}"
    for count, value in entry.targets.items():
        if not count.isdigit():
            yield f"{where}.targets: key {count!r} must be a count string"
        yield from _rule_stats(f"{where}.targets.{count}", value)
    sets = results.targets.sets_of_100
    if (entry.target_sets or complete) and len(entry.target_sets) != sets:
        yield f"{where}.target_sets: must have {sets} entries"
    for i, value in enumerate(entry.target_sets):
        yield from _rule_stats(f"{where}.target_sets[{i}]", value)
    if results.response is None:
        if entry.response is not None:
            yield f"{where}.response: present but the top-level response is null"
        return
    if entry.response is None:
        yield f"{where}.response: missing (the run has a response section)"
        return
    modes = results.response.modes
    # Response runs follow the targets; an interrupted run may have only some.
    missing_modes = [m for m in modes if m not in entry.response]
    if complete and missing_modes:
        yield f"{where}.response: missing modes {missing_modes}"
    for mode, value in entry.response.items():
        if mode not in modes:
            yield f"{where}.response.{mode}: not in response.modes"
        yield from _response_entry(f"{where}.response.{mode}", value)


def _consistency(results: Results) -> Iterator[str]:
    if results.status == "running" and results.phase is None:
        yield "phase: a running run names its phase"
    if results.interrupted != (results.status == "interrupted"):
        yield "interrupted: must be true exactly when status is 'interrupted'"
    robots = results.robots
    n = robots.count
    for key in ("speeds", "gains", "power_weights"):
        if len(getattr(robots, key)) != n:
            yield f"robots.{key}: must be a list of {n} numbers"
    if not _matrix(robots.initial_poses, n, 3):
        yield f"robots.initial_poses: must be {n} x 3 numbers"
    for role in ("policies", "targets"):
        entry = getattr(results.density, role)
        if (entry.sigma_reading is None) != (entry.kind != "paper"):
            yield f"density.{role}.sigma_reading: not a reading of its kind"
        mixture = (entry.weights, entry.means, entry.covariances)
        if (entry.kind == "gaussian_mixture") != all(v is not None for v in mixture):
            yield f"density.{role}: weights, means and covariances exactly for a mixture"
    if results.response is not None:
        for mode in results.response.paired:
            if mode not in results.response.modes:
                yield f"response.paired.{mode}: not in response.modes"
    if not results.policies and results.status == "complete":
        yield "policies: a complete run has at least one policy"
    for name, entry in results.policies.items():
        yield from _policy(f"policies.{name}", entry, results)
    for i, video in enumerate(results.videos):
        if video.view == "camera" and video.renderer not in CAMERA_RENDERERS:
            yield f"videos[{i}].renderer: a camera video's must be one of {list(CAMERA_RENDERERS)}"
