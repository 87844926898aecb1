"""Two runs of one script compared: collisions, distances, pose errors, verdict; the table row.

Collisions are counted on both trajectories by the reference release's own rule
(:func:`collision_count`); :func:`compare` gathers everything in a :class:`Row`.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from side_results import SideResult

#: The shim's names of the releases (``run_script`` returns the one it ran a script as).
SHIM_RELEASES = {"classic": "classic", "v1.0.0": "v1", "V2.0.0": "v2"}
#: Collision rule ``(offset, diameter)`` when the reference could not report its own.
FALLBACK_RULES = {"classic": (0.0, 0.11), "v1.0.0": (0.025, 0.135), "V2.0.0": (0.025, 0.135)}


@dataclass
class Row:
    """One line of the table: a script on the reference and on one of our backends."""

    script: str
    release: str
    backend: str
    steps: tuple[int | None, int | None]
    init_steps: tuple[int, int]
    ended: tuple[str, str]
    collisions: tuple[int | None, int | None]
    closest: tuple[float, float]
    start_error: float
    final_position_error: float
    final_heading_error: float
    own_reference: dict[str, int | None]
    own_ours: dict[str, int | None]
    seconds: tuple[float, float]
    verdict: str
    numpy: tuple[str, str] = ("", "")

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (NaN becomes None)."""
        return _json_safe(asdict(self))


def collision_count(trajectory: np.ndarray, offset: float, diameter: float) -> int:
    """(pair, step) events by a reference's rule, on the poses each step starts from.

    Parameters
    ----------
    trajectory : numpy.ndarray, shape (steps + 1, 3, N)
    offset, diameter : float
        Check points ``offset`` metres ahead of each centre collide when at most ``diameter``
        apart (the reference's ``<=``).

    Returns
    -------
    int
        Summed over the first ``steps`` poses (the last pose starts no step).
    """
    checked = trajectory[:-1]
    if checked.shape[0] == 0 or checked.shape[2] < 2:
        return 0
    points = checked[:, :2, :] + offset * np.stack(
        (np.cos(checked[:, 2]), np.sin(checked[:, 2])), 1
    )
    distance = _pair_distances(points)
    return int(np.count_nonzero(distance <= diameter))


def closest_distance(trajectory: np.ndarray) -> float:
    """Smallest centre-to-centre distance over every pose of ``trajectory`` ``(S, 3, N)``.

    NaN with fewer than two robots or no poses.
    """
    if trajectory.shape[0] == 0 or trajectory.shape[2] < 2:
        return math.nan
    return float(_pair_distances(trajectory[:, :2, :]).min())


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Largest position error (m) and heading error (rad, wrapped) between poses ``(3, N)``.

    NaN, NaN when the shapes differ.
    """
    if a.shape != b.shape or a.size == 0:
        return math.nan, math.nan
    position = float(np.linalg.norm(a[:2] - b[:2], axis=0).max())
    heading = float(np.abs(np.angle(np.exp(1j * (a[2] - b[2])))).max())
    return position, heading


def _pair_distances(points: np.ndarray) -> np.ndarray:
    """Distances ``(S, P)`` of every pair ``i < j`` from points ``(S, 2, N)``."""
    i, j = np.triu_indices(points.shape[2], k=1)
    return np.linalg.norm(points[:, :, i] - points[:, :, j], axis=1)


def compare(
    script: str, release: str, backend: str, reference: SideResult, ours: SideResult
) -> Row:
    """The table row for one script: steps, collisions by the reference's rule, pose errors."""
    offset, diameter = reference.rule or FALLBACK_RULES.get(release, FALLBACK_RULES["V2.0.0"])
    both = reference.started and ours.started
    start = pose_error(reference.trajectory[0], ours.trajectory[0]) if both else (math.nan,) * 2
    # Where a run stopped on an error is no end to compare with.
    finished = both and not (reference.error or ours.error)
    final = (
        pose_error(reference.trajectory[-1], ours.trajectory[-1]) if finished else (math.nan,) * 2
    )
    collisions = (
        collision_count(reference.trajectory, offset, diameter) if reference.started else None,
        collision_count(ours.trajectory, offset, diameter) if ours.started else None,
    )
    return Row(
        script=script,
        release=release,
        backend=backend,
        steps=(
            reference.steps if reference.started else None,
            ours.steps if ours.started else None,
        ),
        init_steps=(reference.init_steps, ours.init_steps),
        ended=(_ended_word(reference), _ended_word(ours)),
        collisions=collisions,
        closest=(closest_distance(reference.trajectory), closest_distance(ours.trajectory)),
        start_error=start[0],
        final_position_error=final[0],
        final_heading_error=final[1],
        own_reference=reference.own,
        own_ours=ours.own,
        seconds=(reference.seconds, ours.seconds),
        verdict=_verdict(reference, ours, collisions, release),
        numpy=(reference.numpy, ours.numpy),
    )


def _ended_word(side: SideResult) -> str:
    if side.error:
        return "error"
    return "yes" if side.ended else "no"


def _verdict(
    reference: SideResult,
    ours: SideResult,
    collisions: tuple[int | None, int | None],
    release: str = "",
) -> str:
    notes = []
    if ours.release and SHIM_RELEASES.get(release, ours.release) != ours.release:
        notes.append(f"ours ran it as {ours.release}")
    if reference.error:
        notes.append(f"ref: {reference.error}")
    if ours.error:
        notes.append(f"ours: {ours.error}")
    if ours.replay_mismatches:
        notes.append("unreplayed draws: " + ", ".join(ours.replay_mismatches[:3]))
    if collisions[0] is None or collisions[1] is None or reference.error or ours.error:
        return "; ".join(notes) or "no comparison"
    same = (collisions[0] > 0) == (collisions[1] > 0)
    word = "same" if same else "DIFFERENT"
    if not (reference.ended and ours.ended):
        word += " (step cap)"
    return "; ".join([word, *notes])


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and math.isnan(value):
        return None
    return value
