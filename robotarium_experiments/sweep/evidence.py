"""The paper's Table II against our distributions over many starts, one sweep per setting.

Each sweep directory holds the runs of one setting (a density reading, a power-weight
mapping, ...) over seeded starts. Per setting: the distribution of the temporal controller's
mean time to a target and of the ratios Lloyd / temporal and power / temporal (mean, 95%
interval of the mean, 5th-95th percentile), how often the paper's order (temporal fastest,
then power, then Lloyd) holds, and where the published values fall in the distribution (the
fraction of our starts below them). Written as evidence.md, evidence.csv and evidence.png.

A power-weight sweep need not run the Lloyd and temporal controllers again: their runs do not
read the power weights, so `lend_controllers` takes them from another sweep's run of the same
scenario (same start, density, targets, backend; only the controllers run and their power
weights differ).
"""

from __future__ import annotations

import copy
import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from robotarium_experiments.outputs import atomic_path, atomic_write_text
from robotarium_experiments.sweep.stats import mean_ci, policy_times
from robotarium_experiments.tables import PUBLISHED_TABLE2

#: Scenario fields a borrowed Lloyd or temporal run may differ in: the controllers run, the
#: power controller's weights, the outputs, and the names.
NOT_MATCHED = (
    ("name",),
    ("description",),
    ("outputs",),
    ("policies", "names"),
    ("policies", "power_weights"),
    ("policies", "power_weight_max"),
    ("policies", "power_weight_values"),
)
#: The controllers that do not read the power weights, so a matching run can lend them.
LENDABLE = ("lloyd", "temporal")

#: The initial poses' seed of scenarios/paper.yaml (the main job), marked in the figure.
MAIN_JOB_START = 0

#: Table II at 100,000 targets (s).
PUBLISHED_TIMES = PUBLISHED_TABLE2[100_000]
#: The quantities compared: name -> (label, function of one run's times).
QUANTITIES = {
    "temporal": ("temporal mean (s)", lambda t: t["temporal"]),
    "lloyd_ratio": ("Lloyd / temporal", lambda t: t["lloyd"] / t["temporal"]),
    "power_ratio": ("power / temporal", lambda t: t["power"] / t["temporal"]),
}
#: The controllers each quantity needs in a run (a power-weight sweep may run two of three).
NEEDS = {
    "temporal": {"temporal"},
    "lloyd_ratio": {"lloyd", "temporal"},
    "power_ratio": {"power", "temporal"},
}
ALL_THREE_ORDER = ("lloyd", "temporal", "power")
ALL_THREE = set(ALL_THREE_ORDER)
PUBLISHED = {
    "temporal": PUBLISHED_TIMES["temporal"],
    "lloyd_ratio": PUBLISHED_TIMES["lloyd"] / PUBLISHED_TIMES["temporal"],
    "power_ratio": PUBLISHED_TIMES["power"] / PUBLISHED_TIMES["temporal"],
}


@dataclass(frozen=True)
class Setting:
    """The runs of one sweep: its name and description, and per run the policies' times,
    the key that matches it with another sweep's run of the same scenario (`start_key`) and
    the seed of its initial poses (both ``None`` without a scenario.yaml), the controllers it
    ran itself (``ran``) and those of them that stopped before converging (``unconverged``).
    ``lent_by`` names the sweep that lent the controllers ``lent_names``; ``lent`` counts the
    runs that borrowed."""

    name: str
    description: str
    times: tuple[Mapping[str, float], ...]
    keys: tuple[str | None, ...]
    starts: tuple[int | None, ...]
    ran: tuple[frozenset[str], ...]
    unconverged: tuple[frozenset[str], ...]
    lent_by: str | None = None
    lent: int = 0
    lent_names: frozenset[str] = frozenset()


def start_key(scenario: Mapping[str, Any]) -> str:
    """The resolved scenario without the fields of `NOT_MATCHED`, as canonical JSON."""
    doc = copy.deepcopy(dict(scenario))
    for *sections, field in NOT_MATCHED:
        parent = doc
        for section in sections:
            parent = parent.get(section) or {}
        parent.pop(field, None)
    return json.dumps(doc, sort_keys=True)


def _run_identity(run: Path) -> tuple[str | None, int | None]:
    """`start_key` and the initial poses' seed of a run, from its resolved scenario.yaml."""
    path = run / "scenario.yaml"
    if not path.is_file():
        return None, None
    scenario = yaml.safe_load(path.read_text(encoding="utf-8")) or {}
    seed = ((scenario.get("robots") or {}).get("initial") or {}).get("seed")
    return start_key(scenario), seed


def load_setting(
    directory: str | Path, target_count: int | None = None, converged_only: bool = False
) -> Setting:
    """The finished runs of the sweep in ``directory`` (its ``runs/*/results.json``); with
    ``converged_only`` a controller that stopped before converging gives no time.

    Raises
    ------
    FileNotFoundError
        If ``directory`` holds no sweep (no ``sweep.yaml``).
    """
    d = Path(directory)
    spec_path = d / "sweep.yaml"
    if not spec_path.is_file():
        raise FileNotFoundError(f"{d}: not a sweep directory (no sweep.yaml)")
    spec = yaml.safe_load(spec_path.read_text(encoding="utf-8")) or {}
    times, identities, ran, unconverged = [], [], [], []
    for path in sorted(d.glob("runs/*/results.json")):
        results = json.loads(path.read_text(encoding="utf-8"))
        if results.get("status") != "complete":
            continue
        own = policy_times(results, target_count)
        stopped = frozenset(
            n for n, e in results.get("policies", {}).items() if e.get("converged") is False
        )
        if converged_only:
            own = {n: t for n, t in own.items() if n not in stopped}
        times.append(own)
        identities.append(_run_identity(path.parent))
        ran.append(frozenset(results.get("policies", {})))
        unconverged.append(stopped)
    return Setting(
        name=str(spec.get("name") or d.name),
        description=" ".join(str(spec.get("description", "")).split()),
        times=tuple(times),
        keys=tuple(k for k, _ in identities),
        starts=tuple(seed for _, seed in identities),
        ran=tuple(ran),
        unconverged=tuple(unconverged),
    )


def lend_controllers(setting: Setting, lender: Setting) -> Setting:
    """``setting`` with each run's missing Lloyd and temporal times taken from ``lender``'s
    run of the same scenario (`start_key`); runs without a match keep what they have."""
    by_key = {k: t for k, t in zip(lender.keys, lender.times, strict=True) if k is not None}
    times, lent, names = [], 0, set()
    for key, own in zip(setting.keys, setting.times, strict=True):
        found = by_key.get(key, {})  # a run without a key matches nothing
        missing = [n for n in LENDABLE if n not in own and n in found]
        if missing:
            own = {**own, **{n: found[n] for n in missing}}
            lent += 1
            names.update(missing)
        times.append(own)
    if not lent:
        return setting
    return replace(
        setting, times=tuple(times), lent_by=lender.name, lent=lent, lent_names=frozenset(names)
    )


def describe(values: Sequence[float], published: float) -> dict[str, Any]:
    """Mean with its 95% interval, the 5th and 95th percentiles, and the fraction of
    ``values`` below ``published``."""
    x = np.asarray(values, dtype=float)
    mean, low, high = mean_ci(x)
    p5, p95 = np.percentile(x, [5, 95])
    return {
        "n": int(x.size),
        "mean": mean,
        "ci_low": low,
        "ci_high": high,
        "p5": float(p5),
        "p95": float(p95),
        "published": published,
        "published_rank": float(np.mean(x < published)),
    }


def paper_order_holds(times: Mapping[str, float]) -> bool:
    """The published order: temporal fastest, then power, then Lloyd."""
    return times["temporal"] < times["power"] < times["lloyd"]


def runs_having(setting: Setting, key: str) -> list[int]:
    """The runs of ``setting`` that have the controllers quantity ``key`` needs; none when
    all of them were lent (the quantity is the lender's, reported there)."""
    if NEEDS[key] <= setting.lent_names:
        return []
    return [i for i, t in enumerate(setting.times) if NEEDS[key] <= set(t)]


def values_of(setting: Setting, key: str, start: int | None = None) -> list[float]:
    """Quantity ``key`` over `runs_having`; with ``start``, of the runs from that seed only."""
    _, value = QUANTITIES[key]
    runs = runs_having(setting, key)
    if start is not None:
        runs = [i for i in runs if setting.starts[i] == start]
    return [value(setting.times[i]) for i in runs]


def summarize_setting(setting: Setting) -> dict[str, Any]:
    """One row of evidence: per quantity `describe` over the runs that have it, and the
    paper's order's frequency over the runs with all three controllers.

    ``n`` counts the runs with the temporal controller (own or lent); a quantity no run has
    is left out, and the order frequencies are ``None`` without a run of all three.
    """
    row: dict[str, Any] = {"setting": setting.name, "description": setting.description}
    row["n"] = sum("temporal" in t for t in setting.times)
    row["runs"] = len(setting.times)
    row["lent_by"], row["lent"] = setting.lent_by, setting.lent
    row["lent_names"] = setting.lent_names
    row["convergence"] = {
        n: (sum(n in r for r in setting.ran), sum(n in u for u in setting.unconverged))
        for n in ALL_THREE_ORDER
        if any(n in r for r in setting.ran)
    }
    for key in QUANTITIES:
        values = values_of(setting, key)
        if values:
            row[key] = describe(values, PUBLISHED[key])
    complete = [t for t in setting.times if ALL_THREE <= set(t)]
    row["paper_order"] = (
        float(np.mean([paper_order_holds(t) for t in complete])) if complete else None
    )
    row["temporal_fastest"] = (
        float(np.mean([t["temporal"] < min(t["lloyd"], t["power"]) for t in complete]))
        if complete
        else None
    )
    return row


def _f(value: float | None, digits: int = 3) -> str:
    return "—" if value is None else f"{value:.{digits}f}"


def render_markdown(rows: Sequence[Mapping[str, Any]], converged_only: bool = False) -> str:
    """evidence.md: one table per quantity, settings as rows, the order frequencies and how
    many runs of each controller converged."""
    out = [
        "# Table II against many starts",
        "",
        "Per setting (one sweep each): over its seeded starts, the mean with its 95% interval,",
        "the 5th-95th percentile, the published value and the fraction of our starts below it.",
        "Times: owner-rule mean time to one of the targets of the largest count.",
        "",
    ]
    if converged_only:
        out += ["Converged runs only: a controller stopped at max_steps gives no time.", ""]
    for key, (label, _) in QUANTITIES.items():
        out += [
            f"## {label} (published {PUBLISHED[key]:.4f})",
            "",
            "| setting | starts | mean | 95% CI | 5th-95th pct | published below |",
            "|---|---|---|---|---|---|",
        ]
        for row in rows:
            d = row.get(key)
            if d is None and NEEDS[key] <= row["lent_names"]:
                continue  # the lender's row
            if d is None:
                out.append(f"| {row['setting']} | 0 | — | — | — | — |")
                continue
            out.append(
                f"| {row['setting']} | {d['n']} | {_f(d['mean'])} | "
                f"{_f(d['ci_low'])}-{_f(d['ci_high'])} | {_f(d['p5'])}-{_f(d['p95'])} | "
                f"{100 * d['published_rank']:.0f}% |"
            )
        out.append("")
    out += [
        "## How often the paper's order holds",
        "",
        "| setting | starts | temporal < power < Lloyd | temporal fastest |",
        "|---|---|---|---|",
    ]
    for row in rows:
        if row["paper_order"] is not None:
            out.append(
                f"| {row['setting']} | {row['n']} | {100 * row['paper_order']:.0f}% | "
                f"{100 * row['temporal_fastest']:.0f}% |"
            )
    out += [
        "",
        "## Convergence (every robot within the tolerance of its centroid before max_steps)",
        "",
        "| setting | controller | runs | converged | stopped at max_steps |",
        "|---|---|---|---|---|",
    ]
    for row in rows:
        for name, (count, stopped) in row["convergence"].items():
            out.append(f"| {row['setting']} | {name} | {count} | {count - stopped} | {stopped} |")
    out += ["", "Settings:", ""]
    for row in rows:
        line = f"- `{row['setting']}`: {row['description']}"
        if row.get("lent_by"):
            line += (
                f" Lloyd and temporal from `{row['lent_by']}`'s runs of the same scenario "
                f"({row['lent']} of {row['runs']} runs)."
            )
        out.append(line)
    return "\n".join(out) + "\n"


def render_csv(rows: Sequence[Mapping[str, Any]]) -> str:
    """evidence.csv: one line per setting and quantity."""
    fields = ["n", "mean", "ci_low", "ci_high", "p5", "p95", "published", "published_rank"]
    lines = ["setting,quantity," + ",".join(fields) + ",paper_order"]
    for row in rows:
        for key in QUANTITIES:
            d = row.get(key)
            if d is None:
                continue
            values = ["" if d[f] is None else f"{d[f]:.6g}" for f in fields]
            order = "" if row["paper_order"] is None else f"{row['paper_order']:.6g}"
            lines.append(f"{row['setting']},{key}," + ",".join(values) + f",{order}")
    return "\n".join(lines) + "\n"


def plot_evidence(
    path: str | Path, settings: Sequence[Setting], mark_start: int | None = MAIN_JOB_START
) -> None:
    """evidence.png: per quantity, each setting's distribution over its starts (box and
    points) with the published value as a red line and the run from seed ``mark_start`` as
    a black diamond."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 1.2 + 0.55 * max(len(settings), 2)), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(QUANTITIES), sharey=True)
    rng = np.random.default_rng(0)  # jitter of the points only
    for ax, (key, (label, _)) in zip(axes, QUANTITIES.items(), strict=True):
        data = [values_of(s, key) for s in settings]
        y = np.arange(len(settings))
        shown = [i for i, v in enumerate(data) if v]
        if shown:
            ax.boxplot(
                [data[i] for i in shown],
                positions=y[shown],
                orientation="horizontal",
                widths=0.5,
                whis=(5, 95),
                showfliers=False,
            )
        for i in shown:
            ax.scatter(
                data[i], i + rng.uniform(-0.15, 0.15, len(data[i])), s=8, alpha=0.5, color="#4c72b0"
            )
        marked = (
            []
            if mark_start is None
            else [(v, i) for i in shown for v in values_of(settings[i], key, mark_start)]
        )
        if marked:
            xs, ys = zip(*marked, strict=True)
            ax.scatter(
                xs,
                ys,
                marker="D",
                s=28,
                color="black",
                zorder=3,
                label=f"seed {mark_start} (paper.yaml's start)",
            )
        ax.axvline(PUBLISHED[key], color="#d62728", lw=1.5, label="published")
        ax.set_title(label)
        ax.set_yticks(y, [s.name for s in settings])
        ax.grid(axis="x", alpha=0.3)
    axes[0].invert_yaxis()  # the settings top to bottom in the order given
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=120, format="png")


def write_evidence(
    directories: Sequence[str | Path],
    out: str | Path,
    target_count: int | None = None,
    lender: str | Path | None = None,
    converged_only: bool = False,
) -> list[Path]:
    """Read every sweep of ``directories`` and write evidence.md, evidence.csv and
    evidence.png into ``out`` (created); with ``lender`` (a sweep directory), runs lacking
    the Lloyd or temporal controller borrow them from it (`lend_controllers`); with
    ``converged_only``, see `load_setting`."""
    settings = [load_setting(d, target_count, converged_only) for d in directories]
    if lender is not None:
        lending = load_setting(lender, target_count, converged_only)
        settings = [lend_controllers(s, lending) for s in settings]
    rows = [summarize_setting(s) for s in settings]
    o = Path(out)
    o.mkdir(parents=True, exist_ok=True)
    paths = [
        atomic_write_text(o / "evidence.md", render_markdown(rows, converged_only)),
        atomic_write_text(o / "evidence.csv", render_csv(rows)),
    ]
    plot_evidence(o / "evidence.png", settings)
    return [*paths, o / "evidence.png"]
