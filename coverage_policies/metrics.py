"""Time for the team to reach targets: the paper's evaluation metric (Section IV).

Two responder rules (DESIGN.md section 4, ambiguity (c)):

- ``"owner"``: the robot whose cell of the given partition holds the target goes, at its
  maximum speed; time ``||q - p_o|| / v_o``. The paper's tables use this with each
  controller's own partition.
- ``"fastest"``: whichever robot arrives first, ``min_i ||q - p_i|| / v_i``. This is the owner
  rule for the MW partition with weights = speeds, by definition (3).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coverage_policies.kinds import PartitionKind, check_positions
from coverage_policies.partitions import owners_of_points, score_coefficients


@dataclass(frozen=True, eq=False)
class ResponseTimes:
    """Per-target response times and their summary, seconds.

    Attributes
    ----------
    times : (M,) time for the responding robot to reach each target.
    responders : (M,) index of the responding robot.
    mean, median, p95, worst : summary of ``times`` (p95 by ``np.percentile``, linear).
    """

    times: NDArray[np.float64]
    responders: NDArray[np.intp]
    mean: float
    median: float
    p95: float
    worst: float


def response_times(
    positions: ArrayLike,
    speeds: ArrayLike,
    targets: ArrayLike,
    *,
    rule: Literal["owner", "fastest"] = "owner",
    kind: PartitionKind = "mw",
    weights: ArrayLike | None = None,
) -> ResponseTimes:
    """Time for the team at ``positions`` to reach each of ``targets``.

    Parameters
    ----------
    positions : (N, 2) robot positions.
    speeds : (N,) maximum speeds v_i > 0, m/s.
    targets : (M, 2) target points, M >= 1.
    rule : "owner" (the owner of the target's cell in partition ``kind`` responds) or
        "fastest" (the robot that arrives first; ``kind`` and ``weights`` are unused).
    kind, weights : the partition for the owner rule, as in `score_coefficients`; for
        ``kind="mw"`` the weights default to ``speeds``.
    """
    p = check_positions(positions)
    n = p.shape[0]
    v = np.asarray(speeds, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"speeds must be finite and positive with shape ({n},), got {v!r}")
    q = np.asarray(targets, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2 or q.shape[0] < 1:
        raise ValueError(f"targets must have shape (M, 2) with M >= 1, got shape {q.shape}")
    if not np.all(np.isfinite(q)):
        raise ValueError("targets must be finite")
    if rule == "fastest":
        a, b = score_coefficients("mw", n, v)
    elif rule == "owner":
        if kind == "mw" and weights is None:
            weights = v
        a, b = score_coefficients(kind, n, weights)
    else:
        raise ValueError(f"rule must be 'owner' or 'fastest', got {rule!r}")
    owner = owners_of_points(q, p, a, b)
    times = np.hypot(q[:, 0] - p[owner, 0], q[:, 1] - p[owner, 1]) / v[owner]
    return ResponseTimes(
        times=times,
        responders=owner,
        mean=float(times.mean()),
        median=float(np.median(times)),
        p95=float(np.percentile(times, 95)),
        worst=float(times.max()),
    )
