"""Charts of a run: each controller's cost against time and the distribution of the times to
reach a target."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.lines import Line2D
from matplotlib.ticker import FuncFormatter
from numpy.typing import ArrayLike

from robotarium_experiments.figures.canvas import new_figure, save_figure
from robotarium_experiments.figures.style import (
    policy_color,
    policy_name,
)
from robotarium_sim.validation import real


def figure_costs(path: str | os.PathLike[str], costs: Mapping[str, ArrayLike], dt: float) -> Path:
    """Each policy's own cost (H, H_p or H_v: different functionals) against time, one line
    per policy, each normalised to its first value so their decay compares; a log scale when
    every value is positive and they span more than a factor 10 (the axis label says which).

    ``costs`` maps a policy name to ``(T+1,)`` values at ``t = k dt`` (``dt`` in seconds).
    """
    real("dt", dt, positive=True)
    if not costs:
        raise ValueError("costs must hold at least one policy")
    series = []
    for name, values in costs.items():
        c = np.asarray(values, dtype=float)
        if c.ndim != 1 or c.size < 1:
            raise ValueError(f"costs[{name!r}] must have shape (T+1,), got shape {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError(f"costs[{name!r}] must be finite")
        if c[0] == 0:
            raise ValueError(f"costs[{name!r}][0] is 0: cannot normalise to the first value")
        series.append((name, c / abs(c[0])))
    positive = all(np.all(c > 0) for _, c in series)
    span = max(c.max() for _, c in series) / min(c.min() for _, c in series) if positive else 0
    log = positive and span > 10
    fig = new_figure()
    ax = fig.add_subplot()
    for k, (name, c) in enumerate(series):
        t = np.arange(c.size) * dt
        color = policy_color(name, k)
        ax.plot(t, c, color=color, linewidth=2.0, label=f"{policy_name(name)} ({t[-1]:.1f} s)")
        ax.plot(t[-1], c[-1], marker="o", color=color)
    if log:
        ax.set_yscale("log")
        if span < 1e3:  # a decade or two: label the minor ticks too
            plain = FuncFormatter(lambda value, _: f"{value:g}")
            ax.yaxis.set_major_formatter(plain)
            ax.yaxis.set_minor_formatter(plain)
    scale = "log scale" if log else "linear scale"
    denominator = "H(0)" if positive else "|H(0)|"
    ax.set_ylabel(f"cost H(t) / {denominator} ({scale})")
    ax.set_xlabel("time t (s)")
    ax.grid(True, which="both", alpha=0.3)
    ax.set_title("Each controller's own cost against time (normalised to its start)")
    ax.legend(title="policy (time to stop)")
    return save_figure(fig, path)


def figure_time_distributions(path: str | os.PathLike[str], times: Mapping[str, ArrayLike]) -> Path:
    """Distribution of the time to reach a target, per policy (``times[name]`` ``(M,)``, s):
    histograms on shared bins (left) and empirical CDFs (right), with each policy's mean
    (dashed) and 95th percentile (dotted, `numpy.percentile` linear, as the metrics) marked."""
    if not times:
        raise ValueError("times must hold at least one policy")
    data = []
    for name, values in times.items():
        t = np.asarray(values, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise ValueError(f"times[{name!r}] must have shape (M,), M >= 1, got {t.shape}")
        if not np.all(np.isfinite(t)) or np.any(t < 0):
            raise ValueError(f"times[{name!r}] must be finite and nonnegative")
        data.append((name, t))
    top = max(float(np.percentile(t, 99.5)) for _, t in data)
    top = top if top > 0 else 1.0
    bins = np.linspace(0.0, top, 61)
    fig = new_figure()
    hist_ax, cdf_ax = fig.subplots(1, 2)
    for k, (name, t) in enumerate(data):
        color = policy_color(name, k)
        mean = float(t.mean())
        p95 = float(np.percentile(t, 95))
        label = f"{policy_name(name)}: mean {mean:.3f} s, p95 {p95:.3f} s"
        hist_ax.hist(
            np.minimum(t, top), bins=bins, density=True, histtype="step", linewidth=2.0,
            color=color, label=label,
        )  # fmt: skip
        ordered = np.sort(t)
        ecdf = np.arange(1, ordered.size + 1) / ordered.size
        cdf_ax.step(ordered, ecdf, where="post", color=color, linewidth=2.0, label=label)
        for ax in (hist_ax, cdf_ax):
            ax.axvline(mean, color=color, linestyle="--", linewidth=1.2)
            ax.axvline(p95, color=color, linestyle=":", linewidth=1.6)
    m = data[0][1].size
    hist_ax.set_xlabel("time to reach a target (s)")
    hist_ax.set_ylabel("probability density (1/s)")
    hist_ax.set_title(f"Histogram ({m:,} targets; the last bin holds the tail)")
    cdf_ax.set_xlabel("time to reach a target (s)")
    cdf_ax.set_ylabel("fraction of targets reached")
    cdf_ax.set_xlim(0.0, top)
    cdf_ax.set_ylim(0.0, 1.01)
    cdf_ax.set_title("Empirical CDF")
    for ax in (hist_ax, cdf_ax):
        ax.grid(True, alpha=0.3)
    handles = cdf_ax.get_legend_handles_labels()[0]
    handles += [
        Line2D([], [], color="0.3", linestyle="--", label="mean"),
        Line2D([], [], color="0.3", linestyle=":", linewidth=1.6, label="95th percentile"),
    ]
    fig.legend(handles=handles, loc="outside lower center", ncol=min(len(handles), 3))
    fig.suptitle("Time for the responding robot to reach a target")
    return save_figure(fig, path)


def figure_table2(
    path: str | os.PathLike[str],
    ours: Mapping[int, Mapping[str, float | None]],
    published: Mapping[int, Mapping[str, float]],
) -> Path:
    """Table II as a chart: per target count (``ours`` count -> policy -> mean time, s), a bar
    per controller, beside the published value (hatched) where the paper has that count; the
    ratios to temporal are written over the bars."""
    counts = sorted(ours)
    if not counts:
        raise ValueError("ours must hold at least one target count")
    names = [n for n in ("lloyd", "temporal", "power") if any(n in ours[c] for c in counts)]
    names += sorted({n for c in counts for n in ours[c]} - set(names))
    fig = new_figure()
    ax = fig.add_subplot()
    width = 0.8 / (2 * len(names))
    x = np.arange(len(counts))
    for k, name in enumerate(names):
        color = policy_color(name, k)
        left = x - 0.4 + (2 * k + 0.5) * width
        mine = np.array([np.nan if ours[c].get(name) is None else ours[c][name] for c in counts])
        bars = ax.bar(left, mine, width, color=color, label=f"{policy_name(name)}, ours")
        theirs = np.array([published.get(c, {}).get(name, np.nan) for c in counts])
        paper = ax.bar(left + width, theirs, width, color=color, alpha=0.35, hatch="//",
                       edgecolor=color, label=f"{policy_name(name)}, published")  # fmt: skip
        if name == "temporal":
            continue
        for source, group in ((ours, bars), (published, paper)):
            for bar, c in zip(group, counts, strict=True):
                t = source.get(c, {}).get("temporal")
                height = bar.get_height()
                if t and np.isfinite(height):
                    top = (bar.get_x() + width / 2, height)
                    ax.annotate(f"{height / t:.3f}x", top, ha="center", va="bottom", fontsize=10)
    ax.set_xticks(x, [f"{c:,} targets" for c in counts])
    ax.set_ylabel("mean time to reach a target (s)")
    ax.grid(axis="y", alpha=0.3)
    ax.set_title("Table II: ours (solid) beside the published (hatched); ratios to temporal above")
    ax.legend(ncol=len(names), loc="upper center", bbox_to_anchor=(0.5, -0.08), frameon=False)
    return save_figure(fig, path)
