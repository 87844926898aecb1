"""Obstacles as the constructors take them: ``(M, 2, 2)`` arrays of line segments."""

from __future__ import annotations

from typing import Literal

import numpy as np


def obstacle_segments(
    obstacles: np.ndarray | None, layout: Literal["columns", "rows"]
) -> np.ndarray:
    """Segments ``(M, 2, 2)`` as ``[segment, end, (x, y)]`` from a script's obstacle array.

    Parameters
    ----------
    obstacles : array_like, shape (M, 2, 2), or None
        In ``layout``: ``"columns"`` (v1.0.0) writes one obstacle ``[[x1, x2], [y1, y2]]``,
        ``"rows"`` (V2.0.0) ``[[x1, y1], [x2, y2]]``. Segments with a NaN coordinate (v1's
        default is one all-NaN segment) are dropped: the reference never sees them.
    layout : {"columns", "rows"}

    Raises
    ------
    ValueError
        If the shape is not ``(M, 2, 2)`` or a coordinate is infinite.
    """
    if obstacles is None:
        return np.zeros((0, 2, 2))
    try:
        array = np.array(obstacles, dtype=float)
    except (TypeError, ValueError) as exc:
        raise ValueError(f"obstacles must be numeric, shape (M, 2, 2): {exc}") from exc
    if array.size == 0:
        return np.zeros((0, 2, 2))
    if array.ndim != 3 or array.shape[1:] != (2, 2):
        raise ValueError(f"obstacles must have shape (M, 2, 2), got {array.shape}")
    if np.any(np.isinf(array)):
        raise ValueError("obstacles contain inf; give finite end points")
    if layout == "columns":
        array = array.transpose(0, 2, 1)
    elif layout != "rows":
        raise ValueError(f"layout must be 'columns' or 'rows', got {layout!r}")
    keep = ~np.any(np.isnan(array), axis=(1, 2))
    return np.ascontiguousarray(array[keep])
