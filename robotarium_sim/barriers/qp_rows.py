"""The rows of a barrier QP's ``G u <= h``: blocks of coordinate triplets, the keys that name
each row from call to call (so a warm start can carry its multiplier over), robot and obstacle
point pairs within a cutoff, and the sparse assembly (used by :mod:`~robotarium_sim.barriers.qp`
and :mod:`~robotarium_sim.barriers.wheel_qp`)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree


def inequality_matrix(
    rows: np.ndarray, columns: np.ndarray, values: np.ndarray, shape: tuple[int, int]
) -> sp.csc_matrix:
    """Assemble ``G`` (CSC) from coordinate triplets; duplicate entries are summed."""
    return sp.csc_matrix(sp.coo_matrix((values, (rows, columns)), shape=shape), dtype=np.float64)


def pair_keys(i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """Row identities ``i n + j`` of pair rows ``(i, j)`` among ``n`` robots, int64."""
    return i.astype(np.int64) * n + j.astype(np.int64)


def wall_keys(robot: np.ndarray, wall: np.ndarray, n: int) -> np.ndarray:
    """Row identities ``n^2 + 4 robot + wall`` of wall rows (``wall`` 0..3: +y, -y, +x, -x)."""
    return np.int64(n) * n + 4 * robot.astype(np.int64) + wall.astype(np.int64)


def octagon_keys(robot: np.ndarray, face: np.ndarray, n: int) -> np.ndarray:
    """Row identities ``n^2 + 4 n + 4 robot + face`` of diagonal octagon rows (``face`` 0..3)."""
    return np.int64(n) * n + 4 * n + 4 * robot.astype(np.int64) + face.astype(np.int64)


class RowBlock(NamedTuple):
    """Rows of ``G u <= h`` in coordinate form: each entry's row (counted from the block's first
    row), column and value, the right sides ``(K,)`` and the rows' keys (``None`` without)."""

    rows: np.ndarray
    cols: np.ndarray
    vals: np.ndarray
    rhs: np.ndarray
    keys: np.ndarray | None = None


def stack_rows(
    blocks: list[RowBlock], n_var: int
) -> tuple[sp.csc_matrix | None, np.ndarray | None]:
    """``G`` (CSC, :func:`inequality_matrix`) and ``h`` of ``blocks`` one below the other, over
    ``n_var`` variables; ``(None, None)`` when they hold no row."""
    h = np.concatenate([block.rhs for block in blocks])
    if not h.size:
        return None, None
    starts = np.cumsum([0] + [block.rhs.size for block in blocks[:-1]])
    rows = np.concatenate([start + block.rows for start, block in zip(starts, blocks, strict=True)])
    cols = np.concatenate([block.cols for block in blocks])
    vals = np.concatenate([block.vals for block in blocks])
    return inequality_matrix(rows, cols, vals, (h.size, n_var)), h


def wall_gaps(
    points: np.ndarray, B: np.ndarray, boundary: np.ndarray, margin: float
) -> tuple[np.ndarray, np.ndarray]:
    """Every robot's four walls, +y, -y, +x, -x (wall-major, ``4N`` rows): the coefficient
    rows ``(4N, 2)`` with which the robot's inputs move ``points`` ``(2, N)`` towards each
    wall (``B`` ``(N, 2, 2)``: the points' velocity per input), and the points' distances to
    the walls moved ``margin`` inwards ``(4N,)``."""
    xmin, xmax, ymin, ymax = boundary
    coefficients = np.concatenate((B[:, 1], -B[:, 1], B[:, 0], -B[:, 0]))
    gaps = np.concatenate(
        (
            ymax - margin - points[1],
            points[1] - ymin - margin,
            xmax - margin - points[0],
            points[0] - xmin - margin,
        )
    )
    return coefficients, gaps


def point_pairs(
    points: np.ndarray, fixed: np.ndarray, cutoff: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """``(robot, point)`` index pairs of ``points`` ``(2, N)`` and ``fixed`` ``(2, M)`` within
    ``cutoff``, sorted by robot then point; every pair when ``cutoff`` is None."""
    if cutoff is None:
        m = fixed.shape[1]
        return np.repeat(np.arange(points.shape[1]), m), np.tile(np.arange(m), points.shape[1])
    found = cKDTree(points.T).sparse_distance_matrix(
        cKDTree(fixed.T), cutoff, output_type="ndarray"
    )
    robot, point = found["i"].astype(np.intp), found["j"].astype(np.intp)
    order = np.lexsort((point, robot))
    return robot[order], point[order]
