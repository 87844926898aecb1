"""A cell's boundary: oriented line segments and circular arcs, the cell on their left."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.exact import curves

#: Labels of the rectangle's edges in `CellBoundary.neighbor` (robots are labelled 0..N-1).
EDGE_LEFT, EDGE_BOTTOM, EDGE_RIGHT, EDGE_TOP = -1, -2, -3, -4


@dataclass(frozen=True)
class Segment:
    """Line segment from ``start`` to ``end`` (each ``(2,)``); the cell lies on its left."""

    start: FloatArray
    end: FloatArray
    neighbor: int

    def sample(self, max_step: float = 0.01) -> FloatArray:
        """Both end points (a segment needs no more); shape ``(2, 2)``, rows are points."""
        return np.stack([self.start, self.end])


@dataclass(frozen=True)
class Arc:
    """Circular arc; counter-clockwise from ``start_angle`` to ``end_angle`` if orientation is
    +1 (the disk side is the cell), clockwise if -1 (the cell is outside the circle, e.g. a
    hole). ``end_angle - start_angle`` is the signed sweep, so it is never wrapped."""

    centre: FloatArray
    radius: float
    start_angle: float
    end_angle: float
    orientation: int
    neighbor: int

    def sample(self, max_step: float = 0.01) -> FloatArray:
        """Points along the arc no further apart than ``max_step``; shape ``(k, 2)``."""
        sweep = abs(self.end_angle - self.start_angle)
        count = max(2, int(np.ceil(sweep * self.radius / max_step)) + 1, int(sweep * 16) + 2)
        theta = np.linspace(self.start_angle, self.end_angle, count)
        return self.centre + self.radius * np.stack([np.cos(theta), np.sin(theta)], axis=-1)


@dataclass(frozen=True, eq=False)
class CellBoundary:
    """The boundary of one cell as ``M`` oriented pieces of lines and circles.

    Piece ``k`` is the part ``start[k] <= s <= stop[k]`` of the curve with anchor
    ``anchor[k]`` ``(2,)``, unit tangent ``tangent[k]`` and signed curvature ``curvature[k]``
    (see `coverage_policies.exact.curves`), traversed with increasing ``s``: outer boundaries
    counter-clockwise, holes clockwise, so Green's theorem applies piece by piece.
    ``neighbor[k]`` is the robot on the other side, or a negative `EDGE_*` label for the
    domain's edges. An empty cell has ``M = 0``.

    Attributes
    ----------
    robot : index of the cell's robot.
    anchor, tangent : ``(M, 2)``.
    curvature, start, stop : ``(M,)``.
    neighbor : ``(M,)`` int.
    """

    robot: int
    anchor: FloatArray
    tangent: FloatArray
    curvature: FloatArray
    start: FloatArray
    stop: FloatArray
    neighbor: IntArray

    @property
    def size(self) -> int:
        """Number of pieces ``M``."""
        return int(self.start.size)

    @property
    def is_empty(self) -> bool:
        return self.size == 0

    def endpoints(self) -> tuple[FloatArray, FloatArray]:
        """First and last points of every piece, each ``(M, 2)``."""
        k = self.curvature
        return (
            curves.points(self.anchor, self.tangent, k, self.start),
            curves.points(self.anchor, self.tangent, k, self.stop),
        )

    def neighbors(self) -> IntArray:
        """Sorted robots that share a boundary piece with this cell."""
        return np.unique(self.neighbor[self.neighbor >= 0])

    def pieces(self) -> list[Segment | Arc]:
        """The boundary as `Segment` and `Arc` objects, in storage order."""
        first, last = self.endpoints()
        out: list[Segment | Arc] = []
        for k in range(self.size):
            kappa = float(self.curvature[k])
            label = int(self.neighbor[k])
            if kappa == 0.0:
                out.append(Segment(first[k], last[k], label))
                continue
            nu = curves.rot90(self.tangent[k])
            centre = self.anchor[k] + nu / kappa
            start_angle = float(np.arctan2(*(first[k] - centre)[::-1]))
            sweep = kappa * float(self.stop[k] - self.start[k])
            out.append(
                Arc(
                    centre,
                    1.0 / abs(kappa),
                    start_angle,
                    start_angle + sweep,
                    int(np.sign(kappa)),
                    label,
                )
            )
        return out

    def sample(self, max_step: float = 0.01) -> list[FloatArray]:
        """Each piece as a polyline ``(k, 2)``, points no further apart than ``max_step``."""
        if not max_step > 0:
            raise ValueError(f"max_step must be positive, got {max_step!r}")
        out = []
        for k in range(self.size):
            count = 2
            if self.curvature[k] != 0:
                length = float(self.stop[k] - self.start[k])
                turn = abs(float(self.curvature[k])) * length
                count = max(int(np.ceil(length / max_step)) + 1, int(np.ceil(turn * 16)) + 1, 2)
            s = np.linspace(self.start[k], self.stop[k], count)
            out.append(curves.points(self.anchor[k], self.tangent[k], self.curvature[k], s))
        return out

    def loops(self, max_step: float = 0.01, tol: float = 1e-9) -> list[FloatArray]:
        """The boundary chained into closed polylines ``(k, 2)`` (first point repeated last):
        counter-clockwise outer boundaries and clockwise holes, ready for a matplotlib Path.

        Pieces are joined end to start when the gap is under ``tol`` times the cell's size.
        """
        polylines = self.sample(max_step)
        if not polylines:
            return []
        first, last = self.endpoints()
        size = float(np.ptp(np.concatenate([first, last]), axis=0).max()) or 1.0
        unused = set(range(self.size))
        loops: list[FloatArray] = []
        while unused:
            k = min(unused)
            unused.remove(k)
            head = k
            chain = [polylines[k]]
            while True:
                if not unused:
                    break
                cand = np.array(sorted(unused))
                gap = np.linalg.norm(first[cand] - last[k], axis=1)
                if np.linalg.norm(first[head] - last[k]) <= gap.min() or gap.min() > tol * size:
                    break
                k = int(cand[np.argmin(gap)])
                unused.remove(k)
                chain.append(polylines[k][1:])
            loop = np.concatenate(chain)
            loops.append(np.concatenate([loop, loop[:1]]))
        return loops


def empty_boundary(robot: int) -> CellBoundary:
    """A cell with no pieces."""
    z2 = np.zeros((0, 2))
    z = np.zeros(0)
    return CellBoundary(robot, z2, z2.copy(), z, z.copy(), z.copy(), np.zeros(0, dtype=np.intp))
