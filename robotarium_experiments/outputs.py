"""Writing a run's files so that a crash never leaves a half-written one, and the tables.

Every file goes to a temporary name in its own directory, is flushed and fsynced, and then
renamed over the final name with `os.replace` (atomic on POSIX and Windows); the directory is
fsynced after the rename where the platform allows. A reader therefore sees either no file or
a complete one.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import secrets
from collections.abc import Iterator, Mapping, Sequence
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

#: The paper's Table I (100 targets, three sets; mean time to reach a target, s).
PUBLISHED_TABLE1: dict[str, tuple[float, ...]] = {
    "lloyd": (1.8500, 1.6520, 1.7073),
    "temporal": (1.5213, 1.5193, 1.5047),
    "power": (1.7347, 1.4247, 1.5327),
}
#: The paper's Table II (mean time to reach a target, s), by number of targets.
PUBLISHED_TABLE2: dict[int, dict[str, float]] = {
    1000: {"lloyd": 1.7767, "temporal": 1.4973, "power": 1.5353},
    10_000: {"lloyd": 1.7567, "temporal": 1.5227, "power": 1.5593},
    100_000: {"lloyd": 1.7687, "temporal": 1.5333, "power": 1.5747},
}
#: Column order of the tables (the paper's).
TABLE_POLICIES: tuple[str, ...] = ("lloyd", "temporal", "power")
_TITLES = {"lloyd": "Lloyd", "temporal": "Temporal", "power": "Power"}


# -- atomic files -----------------------------------------------------------------------------


def _fsync_directory(directory: Path) -> None:
    if os.name != "posix":
        return  # directories cannot be opened for fsync on Windows
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); on success it replaces ``path``.

    For writers that want a file name (matplotlib, imageio, numpy): they write the temporary
    file, which is then fsynced and renamed over ``path``. On an exception the temporary file
    is removed and ``path`` is untouched.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.stem}.tmp-{os.getpid()}-{secrets.token_hex(4)}{final.suffix}")
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    _fsync_directory(final.parent)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        handle.write(data)
        handle.flush()
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (``\\n`` line ends)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(value: Any) -> Any:
    """numpy scalars and arrays, tuples and Paths as plain JSON values."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (np.floating, float)):
        f = float(value)
        if not math.isfinite(f):
            raise ValueError(f"not a finite number: {f!r} (JSON has no NaN or inf)")
        return f
    if isinstance(value, Path):
        return value.as_posix()
    return value


def atomic_write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON (strict: no NaN or inf) atomically."""
    text = json.dumps(to_jsonable(data), indent=2, allow_nan=False)
    return atomic_write_text(path, text + "\n")


def atomic_write_npz(path: str | Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """Write ``arrays`` as a compressed ``.npz`` atomically."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in arrays.items()})
    return atomic_write_bytes(path, buffer.getvalue())


# -- the run directory ------------------------------------------------------------------------


def check_out_dir(path: str | Path) -> list[str]:
    """Problems with ``--out`` as a run directory (it may exist only if empty)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        return [f"--out {path}: exists and is not a directory"]
    if p.is_dir() and any(p.iterdir()):
        return [f"--out {path}: exists and is not empty"]
    return []


def create_run_dir(
    name: str,
    *,
    out: str | Path | None = None,
    base: str | Path = "runs",
    now: datetime | None = None,
) -> Path:
    """Create the run directory: ``out`` if given, else ``base/<name>-<YYYYmmdd-HHMMSS>``
    (``-2``, ``-3``, ... appended if that exists already)."""
    if out is not None:
        p = Path(out)
        p.mkdir(parents=True, exist_ok=True)
        return p
    stamp = (now or datetime.now()).strftime("%Y%m%d-%H%M%S")
    root = Path(base)
    root.mkdir(parents=True, exist_ok=True)
    for attempt in range(1, 1000):
        suffix = "" if attempt == 1 else f"-{attempt}"
        p = root / f"{name}-{stamp}{suffix}"
        try:
            p.mkdir()
        except FileExistsError:
            continue
        return p
    raise FileExistsError(f"no free run directory name for {name}-{stamp} under {root}")


# -- tables -----------------------------------------------------------------------------------


def _mean(results: Mapping[str, Any], name: str, key: str | int, rule: str) -> float | None:
    entry = results.get("policies", {}).get(name)
    if entry is None:
        return None
    if isinstance(key, int):
        sets = entry.get("target_sets") or []
        return sets[key][rule]["mean"] if key < len(sets) else None
    found = entry.get("targets", {}).get(key)
    return None if found is None else found[rule]["mean"]


def table1_rows(results: Mapping[str, Any], rule: str = "owner") -> list[dict[str, Any]]:
    """Table I analogue: one row per set of 100 targets, ours and the paper's means."""
    sets = int(results.get("targets", {}).get("sets_of_100", 0))
    rows = []
    for i in range(sets):
        row: dict[str, Any] = {"case": i + 1}
        for name in TABLE_POLICIES:
            row[name] = _mean(results, name, i, rule)
        for name in TABLE_POLICIES:
            published = PUBLISHED_TABLE1[name]
            row[f"published_{name}"] = published[i] if i < len(published) else None
        rows.append(row)
    return rows


def table2_rows(results: Mapping[str, Any], rule: str = "owner") -> list[dict[str, Any]]:
    """Table II analogue: one row per target count, ours and the paper's means."""
    rows = []
    for count in results.get("targets", {}).get("counts", []):
        row: dict[str, Any] = {"targets": int(count)}
        for name in TABLE_POLICIES:
            row[name] = _mean(results, name, str(count), rule)
        published = PUBLISHED_TABLE2.get(int(count), {})
        for name in TABLE_POLICIES:
            row[f"published_{name}"] = published.get(name)
        rows.append(row)
    return rows


#: Columns of response.csv (the rows of `response_rows`).
RESPONSE_COLUMNS: tuple[str, ...] = (
    "policy",
    "mode",
    "events",
    "predicted_mean",
    "predicted_from_station_mean",
    "measured_mean",
    "ratio_median",
    "measured_p95",
    "waiting_mean",
    "total_mean",
    "captured",
    "abandoned",
    "served_by_non_owner",
    "collisions",
)


def _stat(entry: Mapping[str, Any], quantity: str, statistic: str) -> float | None:
    value = entry.get(quantity)
    return None if not isinstance(value, Mapping) else value.get(statistic)


def response_rows(results: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The response table: one row per policy (table order, then any other) and mode (the
    order of ``response.modes``), from the ``policies.<name>.response`` entries."""
    settings = results.get("response")
    if not isinstance(settings, Mapping):
        return []
    policies = results.get("policies", {})
    names = [n for n in TABLE_POLICIES if n in policies]
    names += [n for n in policies if n not in TABLE_POLICIES]
    rows = []
    for name in names:
        runs = policies[name].get("response") or {}
        for mode in settings.get("modes", []):
            entry = runs.get(mode)
            if entry is None:
                continue
            row = {
                "policy": name,
                "mode": mode,
                "events": entry["events"],
                "predicted_mean": _stat(entry, "predicted", "mean"),
                "predicted_from_station_mean": _stat(entry, "predicted_from_station", "mean"),
                "measured_mean": _stat(entry, "measured", "mean"),
                "ratio_median": _stat(entry, "ratio", "median"),
                "measured_p95": _stat(entry, "measured", "p95"),
                "waiting_mean": _stat(entry, "waiting", "mean"),
                "total_mean": _stat(entry, "total", "mean"),
                "captured": entry["captured"],
                "abandoned": entry["abandoned"],
                "served_by_non_owner": entry["served_by_non_owner"],
                "collisions": entry["safety"]["collisions"],
            }
            assert tuple(row) == RESPONSE_COLUMNS
            rows.append(row)
    return rows


def _response_markdown(results: Mapping[str, Any]) -> list[str]:
    rows = response_rows(results)
    settings = results.get("response")
    if not rows or not isinstance(settings, Mapping):
        return []
    out = [
        "## Response (measured on the testbed)",
        "",
        f"From each final formation, events drawn from the density (at least "
        f"{settings['wall_margin']:g} m from the walls; the same events for every controller) "
        f"are served on the `{settings['backend']}` testbed by the `{settings['rule']}` rule: "
        "the responder turns, drives at its v_i through the unicycle barrier certificate, "
        f"dwells {settings['dwell']:g} s and returns. *Predicted* is ||q - p|| / v from the "
        "responder's position at dispatch (in single-event mode its station: the paper's "
        f"metric); *measured* is until its centre is within {settings['capture_radius']:g} m; "
        "*waiting* is arrival to dispatch (a stream's events wait when every robot is busy); "
        "*total* = waiting + measured. Seconds.",
        "",
    ]
    out += _markdown(
        [
            "Controller",
            "Mode",
            "Predicted mean",
            "Measured mean",
            "Measured / predicted, median",
            "Measured p95",
            "Waiting mean",
            "Total mean",
            "Captured / abandoned",
            "Served by non-owner",
        ],
        [
            [
                _TITLES.get(r["policy"], r["policy"]),
                r["mode"],
                _cell(r["predicted_mean"]),
                _cell(r["measured_mean"]),
                _cell(r["ratio_median"], 3),
                _cell(r["measured_p95"]),
                _cell(r["waiting_mean"]),
                _cell(r["total_mean"]),
                f"{r['captured']} / {r['abandoned']} of {r['events']}",
                str(r["served_by_non_owner"]),
            ]
            for r in rows
        ],
    )
    paired = settings.get("paired") or {}
    ratio_rows = []
    for mode in settings.get("modes", []):
        pair = paired.get(mode)
        if not isinstance(pair, Mapping) or "temporal" not in pair.get("policies", []):
            continue
        for quantity in ("predicted_mean", "measured_mean", "total_mean"):
            if mode == "single" and quantity == "total_mean":
                continue  # no waiting in single-event mode: total is measured
            means = pair[quantity]
            ratio_rows.append(
                [f"{mode} ({pair['events']} of {pair['of']})", quantity.removesuffix("_mean")]
                + [_cell(_ratio(means.get(n), means["temporal"]), 3) for n in ("lloyd", "power")]
            )
    if ratio_rows:
        out += [
            "",
            "### Ratios to temporal, paired",
            "",
            "Means over the events that every controller captured (an abandoned event is left "
            "out for all), so each ratio compares the same events.",
            "",
        ]
        out += _markdown(
            ["Mode (events)", "Quantity", "Lloyd / temporal", "Power / temporal"], ratio_rows
        )
    out.append("")
    return out


def _cell(value: Any, digits: int = 4) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.{digits}f}"
    return str(value)


def rows_to_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """CSV text (header from the first row's keys; empty cells for missing values)."""
    if not rows:
        return ""
    keys = list(rows[0])
    lines = [",".join(keys)]
    lines += [",".join(_cell(row[k], 6) for k in keys) for row in rows]
    return "\n".join(lines) + "\n"


def _ratio(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or b == 0 else a / b


def _markdown(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def _density_words(entry: Mapping[str, Any]) -> str:
    """How tables.md names a density of results.json."""
    if entry.get("kind") == "paper":
        if entry.get("sigma_reading") == "standard_deviation":
            return "(23) with Sigma = 0.3 I read as a standard deviation of 0.3 m (Sigma = 0.09 I)"
        return "(23) with Sigma = 0.3 I read as a covariance (as printed)"
    if entry.get("kind") == "uniform":
        return "uniform"
    return "a Gaussian mixture"


def render_tables(results: Mapping[str, Any]) -> str:
    """tables.md: Tables I and II analogues (owner rule, beside the paper), the ratios to
    temporal, the response table (when the run has response runs), and the same Tables I and
    II by the fastest-responder rule."""
    name = results.get("scenario", "scenario")
    out = [f"# Tables for run `{name}`", ""]
    warnings = results.get("warnings") or []
    if warnings:
        out += ["**Warnings**", ""] + [f"- {w}" for w in warnings] + [""]
    out += [
        "Mean time to reach a target, seconds. **Owner rule** (the paper's metric): the robot "
        "whose cell of that controller's own partition holds the target goes at its maximum "
        "speed. *Paper* columns are the published Tables I and II.",
        "",
    ]
    if results.get("paper_setting") is False:
        out += [
            "**This scenario is not the paper's setting** (its ten speed ratios, density (23), "
            "the arena): the published columns are for reference only.",
            "",
        ]
    density = results.get("density")
    if density:
        out += [
            f"Density of the controllers: {_density_words(density['policies'])}; targets "
            f"drawn from: {_density_words(density['targets'])}.",
            "",
        ]
    ours = [_TITLES[n] for n in TABLE_POLICIES]
    paper = [f"{_TITLES[n]} (paper)" for n in TABLE_POLICIES]
    t1 = table1_rows(results)
    if t1:
        out += ["## Table I analogue: 100 targets, separate sets", ""]
        out += _markdown(
            ["Case", *ours, *paper],
            [
                [str(r["case"])]
                + [_cell(r[n]) for n in TABLE_POLICIES]
                + [_cell(r[f"published_{n}"]) for n in TABLE_POLICIES]
                for r in t1
            ],
        )
        out.append("")
    t2 = table2_rows(results)
    if t2:
        out += ["## Table II analogue: number of targets", ""]
        out += _markdown(
            ["Targets", *ours, *paper],
            [
                [f"{r['targets']:,}"]
                + [_cell(r[n]) for n in TABLE_POLICIES]
                + [_cell(r[f"published_{n}"]) for n in TABLE_POLICIES]
                for r in t2
            ],
        )
        out += ["", "### Ratios to temporal (Table II)", ""]
        out += _markdown(
            [
                "Targets",
                "Lloyd / temporal",
                "Power / temporal",
                "paper Lloyd / temporal",
                "paper Power / temporal",
            ],
            [
                [
                    f"{r['targets']:,}",
                    _cell(_ratio(r["lloyd"], r["temporal"]), 3),
                    _cell(_ratio(r["power"], r["temporal"]), 3),
                    _cell(_ratio(r["published_lloyd"], r["published_temporal"]), 3),
                    _cell(_ratio(r["published_power"], r["published_temporal"]), 3),
                ]
                for r in t2
            ],
        )
        out.append("")
    out += _response_markdown(results)
    f1 = table1_rows(results, "fastest")
    f2 = table2_rows(results, "fastest")
    if f1 or f2:
        out += [
            "## Fastest-responder rule",
            "",
            "The robot that arrives first responds, whatever the partition (DESIGN.md 4(c)); "
            "the paper reports no such numbers.",
            "",
        ]
        rows = [[f"100 (case {r['case']})"] + [_cell(r[n]) for n in TABLE_POLICIES] for r in f1]
        rows += [[f"{r['targets']:,}"] + [_cell(r[n]) for n in TABLE_POLICIES] for r in f2]
        out += _markdown(["Targets", *ours], rows)
        out.append("")
    if results.get("status") == "interrupted":
        out += ["*The run was interrupted; empty cells are controllers that did not finish.*", ""]
    return "\n".join(out)


def write_tables(directory: str | Path, results: Mapping[str, Any]) -> list[Path]:
    """Write tables.md, table1.csv and table2.csv into ``directory``, and response.csv when
    the results have a ``response`` section; returns their paths."""
    d = Path(directory)
    paths = [
        atomic_write_text(d / "tables.md", render_tables(results)),
        atomic_write_text(d / "table1.csv", rows_to_csv(table1_rows(results))),
        atomic_write_text(d / "table2.csv", rows_to_csv(table2_rows(results))),
    ]
    if results.get("response") is not None:
        rows = response_rows(results)
        text = rows_to_csv(rows) if rows else ",".join(RESPONSE_COLUMNS) + "\n"
        paths.append(atomic_write_text(d / "response.csv", text))
    return paths
