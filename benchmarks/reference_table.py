"""The comparison rows as a markdown table."""

from __future__ import annotations

import math
from collections.abc import Sequence

from reference_metrics import Row


def format_table(rows: Sequence[Row]) -> str:
    """The rows as a markdown table."""
    header = [
        "script",
        "release",
        "backend",
        "steps ref/ours",
        "ended ref/ours",
        "collisions ref/ours",
        "closest m ref/ours",
        "start Δ m",
        "final Δ m",
        "final Δθ rad",
        "own c/b/a ref; ours",
        "verdict",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        steps = f"{_int(row.steps[0])}/{_int(row.steps[1])}"
        if any(row.init_steps):
            steps += f" (init {row.init_steps[0]}/{row.init_steps[1]})"
        cells = [
            row.script,
            row.release,
            row.backend,
            steps,
            f"{row.ended[0]}/{row.ended[1]}",
            f"{_int(row.collisions[0])}/{_int(row.collisions[1])}",
            f"{_num(row.closest[0])}/{_num(row.closest[1])}",
            _num(row.start_error),
            _num(row.final_position_error),
            _num(row.final_heading_error),
            f"{_counts(row.own_reference)}; {_counts(row.own_ours)}",
            row.verdict.replace("|", "/"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _int(value: int | None) -> str:
    return "-" if value is None else str(value)


def _num(value: float) -> str:
    return "-" if value is None or math.isnan(value) else f"{value:.3f}"


def _counts(own: dict[str, int | None]) -> str:
    if not own or all(v is None for v in own.values()):
        return "-"
    return "/".join(_int(own.get(key)) for key in ("collisions", "boundary", "actuator"))
