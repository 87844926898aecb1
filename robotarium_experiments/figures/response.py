"""The response figure: measured against predicted travel times of the response runs."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.ticker import MaxNLocator

from coverage_policies.array_types import FloatArray
from coverage_policies.response import ResponseResult
from robotarium_experiments.figures.canvas import new_figure, save_figure
from robotarium_experiments.figures.style import (
    CLASS_MARKERS,
    policy_color,
    policy_name,
)

# -- response -------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ResponseDrawing:
    """What `draw_response` put on a figure.

    Attributes
    ----------
    medians : policy -> median of its finite measured/predicted ratios, as written on its
        histogram (``np.nanmedian(result.ratios)``; NaN when it has none).
    counts : policy -> ``{"events", "captured", "ratios", "abandoned", "unserved"}``: events,
        events reached, finite ratios among them, events given up (no measured time) and
        events neither reached nor given up (the run stopped first).
    bins : (B+1,) the histograms' common bin edges; ratios outside are counted in the first or
        last bin (``clipped`` says how many).
    clipped : policy -> number of its ratios outside the bins' range.
    histogram_axes : one histogram per policy, in the order of ``responses``.
    scatter_axes : measured against predicted travel time.
    """

    medians: dict[str, float]
    counts: dict[str, dict[str, int]]
    bins: FloatArray
    clipped: dict[str, int]
    histogram_axes: list[Axes]
    scatter_axes: Axes


def check_responses(responses: Mapping[str, ResponseResult]) -> int:
    """The common event count M of ``responses`` (policy -> run); ValueError naming
    ``responses`` when it is empty or the runs' event counts differ, TypeError when a value is
    not a `ResponseResult`."""
    if not isinstance(responses, Mapping) or not responses:
        raise ValueError("responses must map at least one policy name to its ResponseResult")
    first = None
    for name, result in responses.items():
        if not isinstance(result, ResponseResult):
            raise TypeError(
                f"responses[{name!r}] must be a ResponseResult, got {type(result).__name__}"
            )
        m = result.events.shape[0]
        if first is None:
            first = (name, m)
        elif m != first[1]:
            raise ValueError(
                f"responses must all serve the same events: {name!r} has {m} events, "
                f"{first[0]!r} has {first[1]}"
            )
    assert first is not None
    return first[1]


def _ratio_bins(ratios: Sequence[FloatArray]) -> FloatArray:
    """Common bin edges: from below the least ratio (and 0.95) to above the 99th percentile
    (and 1.05), on a 0.05 grid, 10 to 40 bins."""
    finite = np.concatenate([r[np.isfinite(r)] for r in ratios])
    if finite.size == 0:
        return np.linspace(0.5, 1.5, 21)
    lo = min(math.floor(finite.min() * 20) / 20, 0.95)
    top = np.percentile(finite, 99) if finite.size >= 100 else finite.max()
    hi = max(math.ceil(top * 20) / 20, 1.05)
    most = max(int(np.isfinite(r).sum()) for r in ratios)
    return np.linspace(lo, hi, int(np.clip(round(2 * math.sqrt(most)), 10, 40)) + 1)


def draw_response(
    fig: Figure, responses: Mapping[str, ResponseResult], *, title: str = ""
) -> ResponseDrawing:
    """`figure_response` on ``fig``: one ratio histogram per policy down the left (common
    bins, ratio 1 drawn, the median dashed and written), measured against predicted travel
    time on the right (y = x drawn, abandoned events as x on the top edge at their predicted
    time)."""
    m = check_responses(responses)
    names = list(responses)
    ratios = [responses[name].ratios for name in names]
    bins = _ratio_bins(ratios)
    lo, hi = float(bins[0]), float(bins[-1])
    grid = fig.add_gridspec(len(names), 2, width_ratios=(1.15, 1.0))
    hist_axes: list[Axes] = []
    for k in range(len(names)):
        share = hist_axes[0] if hist_axes else None
        hist_axes.append(fig.add_subplot(grid[k, 0], sharex=share))
    scatter = fig.add_subplot(grid[:, 1])
    medians: dict[str, float] = {}
    counts: dict[str, dict[str, int]] = {}
    clipped: dict[str, int] = {}
    top = 0.0
    for k, (name, ax) in enumerate(zip(names, hist_axes, strict=True)):
        r = ratios[k][np.isfinite(ratios[k])]
        counts[name] = _event_counts(responses[name], r, m)
        clipped[name] = int(np.sum((r < lo) | (r > hi)))
        medians[name] = _draw_histogram(ax, name, k, r, bins, counts[name], clipped[name])
        top = max(top, _largest_time(responses[name]))
    for ax in hist_axes[:-1]:
        ax.tick_params(labelbottom=False)
    hist_axes[-1].set_xlim(lo, hi)
    hist_axes[-1].set_xlabel("measured / predicted travel time (1: as the d/v model says)")
    _draw_scatter(scatter, responses, counts, 1.06 * top if top > 0 else 1.0)
    fig.suptitle(title or f"Response to {m} events: measured travel time against d/v")
    return ResponseDrawing(
        medians=medians,
        counts=counts,
        bins=bins,
        clipped=clipped,
        histogram_axes=hist_axes,
        scatter_axes=scatter,
    )


def _event_counts(result: ResponseResult, r: FloatArray, m: int) -> dict[str, int]:
    """Events, captured, ratios (``r`` the finite ones), abandoned and never reached."""
    captured = result.captured
    abandoned = result.abandoned & ~captured
    return {
        "events": m,
        "captured": int(captured.sum()),
        "ratios": int(r.size),
        "abandoned": int(abandoned.sum()),
        "unserved": int((~captured & ~abandoned).sum()),
    }


def _largest_time(result: ResponseResult) -> float:
    """The largest time the scatter shows for ``result`` (measured or predicted), or 0."""
    captured = result.captured
    abandoned = result.abandoned & ~captured
    ok = captured & np.isfinite(result.measured) & np.isfinite(result.predicted)
    gave_up = abandoned & np.isfinite(result.predicted)
    shown = np.concatenate([result.measured[ok], result.predicted[ok | gave_up], [0.0]])
    return float(shown.max())


def _draw_histogram(
    ax: Axes,
    name: str,
    k: int,
    r: FloatArray,
    bins: FloatArray,
    count: dict[str, int],
    clipped: int,
) -> float:
    """Policy ``name``'s (``k``-th) histogram of its finite ratios ``r`` on ``ax``, ratio 1 and
    the median drawn and the counts written; returns the median (NaN without ratios)."""
    color = policy_color(name, k)
    lo, hi = float(bins[0]), float(bins[-1])
    m = count["events"]
    median = float(np.median(r)) if r.size else math.nan
    ax.hist(
        np.clip(r, lo, hi), bins=bins, color=color, alpha=0.55, edgecolor=color,
        linewidth=1.0,
    )  # fmt: skip
    ax.axvline(1.0, color="black", linewidth=1.4)
    lines = [f"{count['ratios']} ratios of {m} events"]
    if r.size:
        ax.axvline(median, color=color, linestyle="--", linewidth=2.2)
        lines.insert(0, f"median {median:.3f} (dashed)")
    else:
        lines.insert(0, "no event reached")
    lines.append(f"{count['abandoned']} abandoned (no measured time)")
    if count["unserved"]:
        lines.append(f"{count['unserved']} never reached (run stopped)")
    if clipped:
        lines.append(f"{clipped} outside [{lo:.2f}, {hi:.2f}], in the edge bins")
    ax.text(
        0.985, 0.94, "\n".join(lines), transform=ax.transAxes, ha="right", va="top",
        fontsize=9, bbox={"boxstyle": "round", "facecolor": "white", "alpha": 0.85},
    )  # fmt: skip
    ax.set_title(policy_name(name), loc="left", fontsize=11, color=color)
    ax.set_ylabel("events")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.grid(True, alpha=0.3)
    return median


def _draw_scatter(
    scatter: Axes,
    responses: Mapping[str, ResponseResult],
    counts: Mapping[str, dict[str, int]],
    top: float,
) -> None:
    """Measured against predicted travel time of every policy on ``scatter`` up to ``top``
    seconds: y = x, the reached events, the abandoned ones as x on the top edge."""
    scatter.plot([0.0, top], [0.0, top], color="black", linewidth=1.2, zorder=2)
    any_abandoned = False
    for k, name in enumerate(responses):
        result = responses[name]
        color = policy_color(name, k)
        count = counts[name]
        ok = result.captured & np.isfinite(result.measured) & np.isfinite(result.predicted)
        scatter.scatter(
            result.predicted[ok], result.measured[ok], s=40,
            marker=CLASS_MARKERS[k % len(CLASS_MARKERS)], color=color, edgecolors="black",
            linewidths=0.5, alpha=0.85, zorder=3,
            label=f"{policy_name(name)}: {count['captured']} reached, "
            f"{count['abandoned']} abandoned",
        )  # fmt: skip
        gave_up = result.abandoned & ~result.captured & np.isfinite(result.predicted)
        if gave_up.any():
            any_abandoned = True
            scatter.scatter(
                result.predicted[gave_up], np.full(int(gave_up.sum()), top), s=70, marker="x",
                color=color, linewidths=2.0, clip_on=False, zorder=4,
            )  # fmt: skip
    scatter.set_xlim(0.0, top)
    scatter.set_ylim(0.0, top)
    scatter.set_aspect("equal", adjustable="box")
    scatter.set_xlabel("predicted ||q - p|| / v from the responder at dispatch (s)")
    scatter.set_ylabel("measured time to the capture circle (s)")
    scatter.set_title("Measured against predicted travel time")
    scatter.grid(True, alpha=0.3)
    handles = scatter.get_legend_handles_labels()[0]
    handles.append(Line2D([], [], color="black", linewidth=1.2, label="measured = predicted"))
    if any_abandoned:
        handles.append(
            Line2D(
                [], [], color="0.3", marker="x", linestyle="none", markersize=8, mew=2,
                label="abandoned: x on the top edge",
            )
        )  # fmt: skip
    scatter.legend(handles=handles, loc="lower right", fontsize=9)


def figure_response(
    path: str | os.PathLike[str],
    responses: Mapping[str, ResponseResult],
    *,
    title: str = "",
) -> Path:
    """Measured/predicted ratio histograms per policy (common bins, a line at 1, the median
    marked and written) and measured vs predicted travel time scatter (y = x line), per policy
    coloured with the module's policy colours; abandoned events shown apart (counted on each
    histogram and in the legend, marked x on the scatter's top edge), never silently dropped.

    ``responses`` maps a policy name to its `ResponseResult`; all serve the same events (the
    same count M, else ValueError naming ``responses``). ``title`` replaces the default
    suptitle. Returns ``path`` (a `Path`), where the PNG of `FIGURE_SIZE` pixels is written;
    `draw_response` draws it on a given figure and returns the medians it writes.
    """
    check_responses(responses)
    fig = new_figure()
    draw_response(fig, responses, title=title)
    return save_figure(fig, path)
