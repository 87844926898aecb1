"""Argument checks shared by the video writers: ValueError naming the argument."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]


def _check_trajectory(
    positions: ArrayLike, headings: ArrayLike | None
) -> tuple[FloatArray, FloatArray | None]:
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[2] != 2 or p.shape[0] < 1 or p.shape[1] < 1:
        raise ValueError(f"positions must have shape (T+1, N, 2), got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions must be finite")
    if headings is None:
        return p, None
    h = np.asarray(headings, dtype=float)
    if h.shape != p.shape[:2]:
        raise ValueError(f"headings must have shape {p.shape[:2]} (T+1, N), got shape {h.shape}")
    if not np.all(np.isfinite(h)):
        raise ValueError("headings must be finite")
    return p, h


def _check_int(value: object, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_positive(value: object, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    if not (math.isfinite(value) and value > 0):
        raise ValueError(f"{name} must be a positive number, got {value!r}")
    return float(value)


def _check_size(size: Sequence[int], name: str = "size") -> tuple[int, int]:
    values = tuple(size)
    if len(values) != 2 or not all(
        isinstance(v, (int, np.integer)) and not isinstance(v, bool) for v in values
    ):
        raise ValueError(f"{name} must be (width, height) in whole pixels, got {size!r}")
    width, height = (int(v) for v in values)
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise ValueError(
            f"{name} must be even and at least 16 pixels each way (yuv420p), got {values}"
        )
    return width, height
