"""Statistics of a sweep: per policy the mean time to reach a target with a 95% confidence
interval, the paired difference against the reference controller (the temporal one by
default) over variants, and win rates; written as summary.md, summary.csv and summary.png.

Pairing: every policy of one run starts from the same initial poses and is scored on the same
targets, so the differences are taken within each variant. The time of a policy in a run is
its owner-rule mean at the largest target count (or ``target_count`` of the sweep); with no
target counts, the mean over its sets of 100.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from scipy.special import stdtr, stdtrit  # the t distribution without importing scipy.stats

from robotarium_experiments.outputs import atomic_path, atomic_write_text
from robotarium_experiments.sweep.expand import Variant
from robotarium_experiments.sweep.schema import SweepSpec

CONFIDENCE = 0.95
#: Means closer than this (relative) count as a tie; every tied policy wins.
TIE_RTOL = 1e-12


def policy_times(results: Mapping[str, Any], target_count: int | None = None) -> dict[str, float]:
    """Per policy of one run's results.json: its owner-rule mean time to a target, seconds.

    Raises ValueError if ``target_count`` was not scored in the run.
    """
    counts = [int(c) for c in results.get("targets", {}).get("counts", [])]
    out: dict[str, float] = {}
    for name, entry in results.get("policies", {}).items():
        if counts:
            count = max(counts) if target_count is None else target_count
            found = entry.get("targets", {}).get(str(count))
            if found is None:
                raise ValueError(f"target_count: {count} targets were not scored (got {counts})")
            out[name] = float(found["owner"]["mean"])
        elif entry.get("target_sets"):
            out[name] = float(np.mean([s["owner"]["mean"] for s in entry["target_sets"]]))
    return out


def collect(
    directory: str | Path, variants: Sequence[Variant], target_count: int | None = None
) -> list[dict[str, Any]]:
    """One row per done variant, in sweep order: ``{"id", "overrides", "times"}``."""
    rows = []
    for v in variants:
        path = Path(directory) / "runs" / v.id / "results.json"
        if not path.is_file():
            continue
        results = json.loads(path.read_text(encoding="utf-8"))
        rows.append(
            {"id": v.id, "overrides": v.overrides, "times": policy_times(results, target_count)}
        )
    return rows


def mean_ci(values: Sequence[float]) -> tuple[float, float | None, float | None]:
    """Mean and the t-distribution 95% interval ``(mean, low, high)``; no interval below 2."""
    x = np.asarray(values, dtype=float)
    mean = float(x.mean())
    if x.size < 2:
        return mean, None, None
    half = float(stdtrit(x.size - 1, 0.5 + CONFIDENCE / 2) * x.std(ddof=1) / math.sqrt(x.size))
    return mean, mean - half, mean + half


def paired_p_value(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided p-value of the paired t-test of ``a`` against ``b`` (equal lengths >= 2, the
    differences not all equal)."""
    d = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    t = d.mean() / (d.std(ddof=1) / math.sqrt(d.size))
    return float(2.0 * stdtr(d.size - 1, -abs(t)))


def winners(times: Mapping[str, float]) -> set[str]:
    """The policies with the lowest time (all of them on a tie)."""
    best = min(times.values())
    return {n for n, t in times.items() if t <= best + TIE_RTOL * abs(best)}


def summarize(
    rows: Sequence[Mapping[str, Any]], reference: str = "temporal"
) -> list[dict[str, Any]]:
    """Per policy: ``n``, ``mean``, ``ci_low``, ``ci_high`` of its times; ``diff`` (policy -
    reference, paired within variants) with ``diff_ci_low``, ``diff_ci_high`` and the paired
    t-test ``p_value``; ``ratio`` (mean of policy / reference); ``wins`` and ``win_rate``
    (fraction of its variants where it is fastest)."""
    names: list[str] = []
    for row in rows:
        names += [n for n in row["times"] if n not in names]
    if reference in names:
        names = [reference] + [n for n in names if n != reference]
    out = []
    for name in names:
        have = [r["times"] for r in rows if name in r["times"]]
        times = [t[name] for t in have]
        mean, low, high = mean_ci(times)
        paired = [t for t in have if reference in t]
        diffs = [t[name] - t[reference] for t in paired]
        entry: dict[str, Any] = {
            "policy": name,
            "n": len(times),
            "mean": mean,
            "ci_low": low,
            "ci_high": high,
            "diff": None,
            "diff_ci_low": None,
            "diff_ci_high": None,
            "p_value": None,
            "ratio": None,
        }
        if diffs and name != reference:
            entry["diff"], entry["diff_ci_low"], entry["diff_ci_high"] = mean_ci(diffs)
            if len(diffs) >= 2 and np.ptp(diffs) > 0:
                entry["p_value"] = paired_p_value(
                    [t[name] for t in paired], [t[reference] for t in paired]
                )
            entry["ratio"] = float(np.mean([t[name] / t[reference] for t in paired]))
        wins = sum(name in winners(t) for t in have)
        entry["wins"] = wins
        entry["win_rate"] = wins / len(have)
        out.append(entry)
    return out


def _cell(value: Any, digits: int = 4) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.{digits}g}" if abs(value) < 1e-3 and value != 0 else f"{value:.{digits}f}"
    return str(value)


def _table(header: Sequence[str], rows: Sequence[Sequence[str]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    return lines + ["| " + " | ".join(r) + " |" for r in rows]


def _describe(overrides: Mapping[str, Any]) -> str:
    return ", ".join(f"`{k}={json.dumps(v)}`" for k, v in overrides.items()) or "(base)"


def render_markdown(
    spec: SweepSpec,
    rows: Sequence[Mapping[str, Any]],
    summary: Sequence[Mapping[str, Any]],
    total: int,
    failed: Sequence[str],
) -> str:
    """summary.md: the table, the variants where the reference does not win, a breakdown by
    varied field, and the failures."""
    ref = spec.reference
    what = f"the {spec.target_count:,}-target" if spec.target_count else "the largest-target-count"
    out = [
        f"# Sweep `{spec.name}`",
        "",
        f"{len(rows)} of {total} variants done"
        + (f", {len(failed)} failed" if failed else "")
        + f". Time = {what} owner-rule mean time to reach a target (s), per run. Intervals are "
        f"95% (t-distribution); differences are paired within each variant (same initial poses "
        f"and targets) against `{ref}`; a policy wins a variant when its time is the lowest.",
        "",
    ]
    out += _summary_table(summary, ref)
    names = [s["policy"] for s in summary]
    out += _losses(rows, ref, names)
    for key in spec.vary:
        out += _by_field(rows, ref, names, key, spec.vary[key])
    if failed:
        out += ["", f"## Failed variants ({len(failed)})", "", "See `failures/<variant>.json`.", ""]
        out += [f"- `{vid}`" for vid in failed]
    return "\n".join(out) + "\n"


def _summary_table(summary: Sequence[Mapping[str, Any]], ref: str) -> list[str]:
    """One row per policy: runs, mean and interval, the paired difference to ``ref``, the
    ratio and the win rate."""
    return _table(
        [
            "Policy",
            "n",
            "Mean (s)",
            "95% CI",
            f"Diff vs {ref} (s)",
            "95% CI",
            "p (paired t)",
            f"Ratio to {ref}",
            "Win rate",
        ],
        [
            [
                s["policy"],
                str(s["n"]),
                _cell(s["mean"]),
                "" if s["ci_low"] is None else f"[{_cell(s['ci_low'])}, {_cell(s['ci_high'])}]",
                _cell(s["diff"]),
                ""
                if s["diff_ci_low"] is None
                else f"[{_cell(s['diff_ci_low'])}, {_cell(s['diff_ci_high'])}]",
                _cell(s["p_value"], 3),
                _cell(s["ratio"], 3),
                f"{s['win_rate']:.0%} ({s['wins']}/{s['n']})",
            ]
            for s in summary
        ],
    )


def _losses(rows: Sequence[Mapping[str, Any]], ref: str, names: Sequence[str]) -> list[str]:
    """The variants where ``ref`` is not (one of) the fastest, with every policy's time."""
    losses = [r for r in rows if ref in r["times"] and ref not in winners(r["times"])]
    out = ["", f"## Variants where `{ref}` is not the fastest ({len(losses)})", ""]
    if losses:
        out += _table(
            ["Variant", "Overrides", *names],
            [
                [f"`{r['id']}`", _describe(r["overrides"])]
                + [_cell(r["times"].get(n)) for n in names]
                for r in losses
            ],
        )
    else:
        out.append("None.")
    return out


def _by_field(
    rows: Sequence[Mapping[str, Any]],
    ref: str,
    names: Sequence[str],
    key: str,
    values: Sequence[Any],
) -> list[str]:
    """The policies' mean times and win rates grouped by the value of the varied field ``key``."""
    out = ["", f"## By `{key}`", ""]
    body = []
    for value in values:
        group = [r for r in rows if r["overrides"].get(key) == value]
        if not group:
            continue
        sub = {s["policy"]: s for s in summarize(group, ref)}
        body.append(
            [f"`{json.dumps(value)}`", str(len(group))]
            + [
                f"{_cell(sub[n]['mean'])} ({sub[n]['win_rate']:.0%})" if n in sub else ""
                for n in names
            ]
        )
    out += _table([key, "n", *[f"{n} mean (win rate)" for n in names]], body)
    return out


def render_csv(summary: Sequence[Mapping[str, Any]]) -> str:
    keys = [
        "policy",
        "n",
        "mean",
        "ci_low",
        "ci_high",
        "diff",
        "diff_ci_low",
        "diff_ci_high",
        "p_value",
        "ratio",
        "wins",
        "win_rate",
    ]
    lines = [",".join(keys)]
    for s in summary:
        lines.append(
            ",".join(
                "" if s[k] is None else (f"{s[k]:.6g}" if isinstance(s[k], float) else str(s[k]))
                for k in keys
            )
        )
    return "\n".join(lines) + "\n"


def render_runs_csv(rows: Sequence[Mapping[str, Any]], names: Sequence[str]) -> str:
    """runs.csv: one line per done variant with its overrides (as JSON) and times."""
    keys = sorted({k for r in rows for k in r["overrides"]})
    lines = [",".join(["variant", *keys, *names])]
    for r in rows:
        cells = [r["id"]]
        cells += ['"' + json.dumps(r["overrides"].get(k)).replace('"', '""') + '"' for k in keys]
        cells += ["" if n not in r["times"] else f"{r['times'][n]:.6g}" for n in names]
        lines.append(",".join(cells))
    return "\n".join(lines) + "\n"


def plot_summary(path: str | Path, summary: Sequence[Mapping[str, Any]], reference: str) -> None:
    """summary.png: mean times with 95% intervals, and the paired differences to ``reference``."""
    # A bare Figure on an Agg canvas: no pyplot (its import is most of this function's time).
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    names = [s["policy"] for s in summary]
    fig = Figure(figsize=(9, 3.6), layout="constrained")
    FigureCanvasAgg(fig)
    left, right = fig.subplots(1, 2)
    x = np.arange(len(names))

    def err(s: Mapping[str, Any], key: str, low: str, high: str) -> list[float]:
        if s[low] is None:
            return [0.0, 0.0]
        return [s[key] - s[low], s[high] - s[key]]

    means = [s["mean"] for s in summary]
    left.bar(
        x,
        means,
        color="#8da0cb",
        yerr=np.array([err(s, "mean", "ci_low", "ci_high") for s in summary]).T,
        capsize=5,
    )
    left.set_xticks(x, names)
    left.set_ylabel("mean time to a target (s)")
    left.set_title("per policy, 95% CI")
    others = [s for s in summary if s["diff"] is not None]
    if others:
        xo = np.arange(len(others))
        right.errorbar(
            xo,
            [s["diff"] for s in others],
            yerr=np.array([err(s, "diff", "diff_ci_low", "diff_ci_high") for s in others]).T,
            fmt="o",
            capsize=5,
            color="#e78ac3",
        )
        right.set_xticks(xo, [s["policy"] for s in others])
        right.set_xlim(-0.5, len(others) - 0.5)
    right.axhline(0.0, color="0.4", lw=0.8)
    right.set_ylabel(f"paired difference vs {reference} (s)")
    right.set_title("policy - reference, 95% CI")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")


def write_summary(
    directory: str | Path, spec: SweepSpec, variants: Sequence[Variant]
) -> list[Path]:
    """Write summary.md, summary.csv, runs.csv and (with any run done) summary.png."""
    d = Path(directory)
    rows = collect(d, variants, spec.target_count)
    summary = summarize(rows, spec.reference)
    failed = [v.id for v in variants if (d / "failures" / f"{v.id}.json").is_file()]
    names = [s["policy"] for s in summary]
    paths = [
        atomic_write_text(
            d / "summary.md", render_markdown(spec, rows, summary, len(variants), failed)
        ),
        atomic_write_text(d / "summary.csv", render_csv(summary)),
        atomic_write_text(d / "runs.csv", render_runs_csv(rows, names)),
    ]
    if summary:
        plot_summary(d / "summary.png", summary, spec.reference)
        paths.append(d / "summary.png")
    return paths
