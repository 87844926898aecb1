"""The rectangular coverage domain and its pixel grid.

The paper covers the Robotarium arena [-1.6, 1.6] x [-1, 1] and computes cells on a 400 x 640
pixel grid (rows along y, columns along x). Pixels are cell-centred: pixel (r, c) is the square
whose centre is ``(x[c], y[r])``; row 0 is at ``ymin`` and column 0 at ``xmin``.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from robotarium_sim.constants import ARENA

#: The paper's grid, (rows, cols).
PAPER_RESOLUTION: tuple[int, int] = (400, 640)


@dataclass(frozen=True)
class Domain:
    """Axis-aligned rectangle ``[xmin, xmax] x [ymin, ymax]``, metres; the arena by default.

    Iterating yields ``(xmin, xmax, ymin, ymax)``, so ``xmin, xmax, ymin, ymax = domain`` works
    wherever the 4-tuple form is expected.
    """

    xmin: float = ARENA[0]
    xmax: float = ARENA[1]
    ymin: float = ARENA[2]
    ymax: float = ARENA[3]

    def __post_init__(self) -> None:
        for name in ("xmin", "xmax", "ymin", "ymax"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(
                value, (int, float, np.integer, np.floating)
            ):
                raise TypeError(f"Domain.{name} must be a real number, got {value!r}")
            if not math.isfinite(value):
                raise ValueError(f"Domain.{name} must be finite, got {value!r}")
            object.__setattr__(self, name, float(value))
        if not self.xmin < self.xmax:
            raise ValueError(f"Domain needs xmin < xmax, got xmin={self.xmin}, xmax={self.xmax}")
        if not self.ymin < self.ymax:
            raise ValueError(f"Domain needs ymin < ymax, got ymin={self.ymin}, ymax={self.ymax}")

    @classmethod
    def from_any(cls, domain: Domain | Sequence[float] | None) -> Domain:
        """Accept a `Domain`, a 4-sequence ``(xmin, xmax, ymin, ymax)`` or None (the arena)."""
        if domain is None:
            return cls()
        if isinstance(domain, Domain):
            return domain
        values = tuple(domain)
        if len(values) != 4:
            raise ValueError(
                f"domain must be (xmin, xmax, ymin, ymax), got {len(values)} values: {values!r}"
            )
        return cls(*values)

    def __iter__(self) -> Iterator[float]:
        return iter((self.xmin, self.xmax, self.ymin, self.ymax))

    def as_tuple(self) -> tuple[float, float, float, float]:
        """``(xmin, xmax, ymin, ymax)``."""
        return (self.xmin, self.xmax, self.ymin, self.ymax)

    @property
    def width(self) -> float:
        return self.xmax - self.xmin

    @property
    def height(self) -> float:
        return self.ymax - self.ymin

    @property
    def area(self) -> float:
        return self.width * self.height

    def contains(self, points: NDArray[np.floating], *, tol: float = 0.0) -> NDArray[np.bool_]:
        """Which of ``points`` (shape ``(..., 2)``) lie in the closed rectangle (grown by tol)."""
        pts = np.asarray(points, dtype=float)
        x, y = pts[..., 0], pts[..., 1]
        return (
            (x >= self.xmin - tol)
            & (x <= self.xmax + tol)
            & (y >= self.ymin - tol)
            & (y <= self.ymax + tol)
        )

    def grid(self, resolution: tuple[int, int] = PAPER_RESOLUTION) -> PixelGrid:
        """The cell-centred pixel grid with ``resolution = (rows, cols)``."""
        rows, cols = check_resolution(resolution)
        dx = self.width / cols
        dy = self.height / rows
        x = self.xmin + (np.arange(cols) + 0.5) * dx
        y = self.ymin + (np.arange(rows) + 0.5) * dy
        x.setflags(write=False)
        y.setflags(write=False)
        return PixelGrid(domain=self, x=x, y=y, dx=dx, dy=dy)


@dataclass(frozen=True, eq=False)
class PixelGrid:
    """Pixel centres of a `Domain`: ``x`` shape ``(cols,)``, ``y`` shape ``(rows,)``."""

    domain: Domain
    x: NDArray[np.float64]
    y: NDArray[np.float64]
    dx: float
    dy: float

    @property
    def shape(self) -> tuple[int, int]:
        """``(rows, cols)``."""
        return (self.y.size, self.x.size)

    @property
    def pixel_area(self) -> float:
        return self.dx * self.dy

    def mesh(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pixel-centre coordinates ``(X, Y)``, each shape ``(rows, cols)``."""
        return np.meshgrid(self.x, self.y)


def check_resolution(resolution: Sequence[int]) -> tuple[int, int]:
    """Validate ``resolution = (rows, cols)``, two positive integers."""
    try:
        rows, cols = resolution
    except (TypeError, ValueError):
        raise ValueError(f"resolution must be (rows, cols), got {resolution!r}") from None
    for name, value in (("rows", rows), ("cols", cols)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"resolution {name} must be a positive integer, got {value!r}")
    return int(rows), int(cols)
