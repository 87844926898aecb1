"""A run's tables from its results.json: the Table I and II analogues beside the published
values (owner and fastest-responder rules), the response table, their CSV rows and tables.md
(`render_tables`); `robotarium_experiments.outputs.write_tables` writes them."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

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


#: How the response table names the certificate the responders drove through.
_CERTIFICATE_WORDS = {
    "body_safe": "body-safe unicycle certificate",
    "unicycle_with_boundary": "rps 1.x unicycle barrier certificate with boundary",
}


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
        "the responder turns, drives at its v_i through the "
        f"{_CERTIFICATE_WORDS.get(settings['barrier']['kind'], settings['barrier']['kind'])}, "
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
    out = _preamble(results)
    out += _owner_tables(results)
    out += _response_markdown(results)
    out += _fastest_tables(results)
    if results.get("status") == "interrupted":
        out += ["*The run was interrupted; empty cells are controllers that did not finish.*", ""]
    return "\n".join(out)


def _preamble(results: Mapping[str, Any]) -> list[str]:
    """The title, any warnings, what the times are and which densities were used."""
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
    return out


def _owner_tables(results: Mapping[str, Any]) -> list[str]:
    """Tables I and II by the owner rule beside the paper's, and the ratios to temporal."""
    out: list[str] = []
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
    return out


def _fastest_tables(results: Mapping[str, Any]) -> list[str]:
    """Tables I and II by the fastest-responder rule (no published values)."""
    out: list[str] = []
    ours = [_TITLES[n] for n in TABLE_POLICIES]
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
    return out
