"""What one side of a comparison recorded: :class:`SideResult`, read from its result file.

Both sides (the bootstrap of :mod:`reference_side`, the ours side of :mod:`ours_side`) write an
``.npz`` with the trajectory, a JSON ``meta`` and the reference's draws; :func:`load_side`
reads it back.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np


@dataclass
class SideResult:
    """One simulator's run of one script.

    Attributes
    ----------
    trajectory : numpy.ndarray, shape (steps + 1, 3, N)
        The start, then the poses after each script step; ``(0, 3, 0)`` if no Robotarium.
    ended : bool
        The script returned (not stopped by the step cap, not failed).
    error : str
        The last line of the failure, ``""`` if none.
    init_steps : int
        Steps taken by the constructor (an initialization phase).
    own : dict of str to int or None
        The simulator's own counts: ``collisions``, ``boundary``, ``actuator``.
    seconds : float
        Wall time of the subprocess.
    """

    trajectory: np.ndarray
    ended: bool
    error: str
    init_steps: int = 0
    own: dict[str, int | None] = field(default_factory=dict)
    rule: tuple[float, float] | None = None
    draws: list[tuple[str, np.ndarray]] = field(default_factory=list)
    replay_mismatches: list[str] = field(default_factory=list)
    seconds: float = 0.0
    numpy: str = ""
    release: str | None = None

    @property
    def steps(self) -> int:
        """Script steps recorded."""
        return max(self.trajectory.shape[0] - 1, 0)

    @property
    def started(self) -> bool:
        """A Robotarium existed, so there are poses to compare."""
        return self.trajectory.shape[0] > 0


def reference_counts(errors: dict[str, Any]) -> dict[str, int | None]:
    """The counts a reference prints, from its ``_errors`` dict (any of the three releases).

    v1.0.0 keeps per-robot tallies and prints the largest; classic and V2 keep totals.
    """

    def count(*keys: str) -> int:
        for key in keys:
            value = errors.get(key)
            if isinstance(value, dict):
                return int(max(value.values(), default=0))
            if isinstance(value, (int, float)):
                return int(value)
        return 0

    return {
        "collisions": count("collision", "robots_too_close"),
        "boundary": count("boundary", "robots_outside_boundaries"),
        "actuator": count("actuator", "exceeded_actuator_limits"),
    }


def failed_side(message: str, seconds: float) -> SideResult:
    """A run that left no result file: no poses, ``message`` as its error."""
    return SideResult(np.zeros((0, 3, 0)), ended=False, error=message, seconds=seconds)


def load_side(path: Path, seconds: float = 0.0) -> SideResult:
    """Read a result file written by the bootstrap or by :func:`ours_side.run_ours`."""
    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        trajectory = np.array(data["trajectory"], dtype=float)
        draws = [(name, np.array(data[f"draw_{i}"])) for i, name in enumerate(meta["draw_names"])]
    own = meta.get("own")
    if own is None:
        own = reference_counts(meta.get("reference_errors", {}))
    rule = meta.get("rule")
    return SideResult(
        trajectory=trajectory,
        ended=bool(meta["ended"]),
        error=str(meta["error"]),
        init_steps=int(meta.get("init_steps", 0)),
        own=own,
        rule=None if rule is None else (float(rule[0]), float(rule[1])),
        draws=draws,
        replay_mismatches=list(meta.get("replay_mismatches", [])),
        seconds=seconds,
        numpy=str(meta.get("numpy", "")),
        release=meta.get("release"),
    )
