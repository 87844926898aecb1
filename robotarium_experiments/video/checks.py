"""Argument checks shared by the video writers, on top of `robotarium_sim.validation`.

The same rule as the testbed's: ``TypeError`` for a wrong type, ``ValueError`` for a wrong
value, bools never numbers, messages ``"<name> must be ...; got <value>"``.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from robotarium_sim.validation import integer, shown

FloatArray = NDArray[np.float64]


def check_trajectory(
    positions: ArrayLike, headings: ArrayLike | None
) -> tuple[FloatArray, FloatArray | None]:
    """Positions ``(T+1, N, 2)`` and headings ``(T+1, N)`` (or None) as finite float arrays."""
    p = np.asarray(positions, dtype=float)
    if p.ndim != 3 or p.shape[2] != 2 or p.shape[0] < 1 or p.shape[1] < 1:
        raise ValueError(f"positions must have shape (T+1, N, 2); got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError("positions must be finite")
    if headings is None:
        return p, None
    h = np.asarray(headings, dtype=float)
    if h.shape != p.shape[:2]:
        raise ValueError(f"headings must have shape {p.shape[:2]} (T+1, N); got shape {h.shape}")
    if not np.all(np.isfinite(h)):
        raise ValueError("headings must be finite")
    return p, h


def at_least(name: str, value: object, minimum: int) -> int:
    """An integer argument ``>= minimum`` (a frame stride, a trail length, a strip width)."""
    number = integer(name, value)
    if number < minimum:
        raise ValueError(f"{name} must be >= {minimum}; got {shown(value)}")
    return number


def frame_size(size: Sequence[int], name: str = "size") -> tuple[int, int]:
    """``(width, height)`` in whole pixels, even and at least 16 each (what yuv420p needs)."""
    values = tuple(size)
    if len(values) != 2:
        raise ValueError(f"{name} must be (width, height); got {shown(size)}")
    width, height = (integer(f"{name}[{i}]", v) for i, v in enumerate(values))
    if width < 16 or height < 16 or width % 2 or height % 2:
        raise ValueError(
            f"{name} must be even and at least 16 pixels each way (yuv420p); got {values}"
        )
    return width, height
