"""The block refinement behind `coverage_policies.partitions.GridPartitioner`: every block of
pixels resolved to the one robot that owns it, by bounds on each candidate's score over the block.

For a block and a robot, the distance from the robot to the block's pixel-centre bounding box
gives a lower and an upper bound of the robot's score ``a ||q - p||^2 - b`` over the block; a
robot whose lower bound exceeds the smallest upper bound owns no pixel of the block and is
dropped; a block left with one robot is owned by it whole; the rest split into their children.
Single pixels are scored with the same floating-point operations as brute force, ties to the
lowest robot index, so the labels equal brute force exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray, IntArray

#: A block resolved to one owner: (block size, flat block index, block row, block col, owner).
Resolved = tuple[int, IntArray, IntArray, IntArray, IntArray]

# A unit of work: (level index, block rows, block cols, candidate table (K, n_blocks)).
_Work = tuple[int, IntArray, IntArray, IntArray]

_FAR = 1e150  # dummy robot coordinate: squared distances ~1e300 stay finite

# Regroup unresolved blocks by surviving candidate count only when a level is this large
# (entries of the candidate table); below it the extra numpy calls cost more than padding.
_GROUP_MIN_ENTRIES = 40_000


@dataclass(frozen=True, eq=False)
class BlockGrid:
    """The blocks of a padded pixel grid at each refinement level.

    Attributes
    ----------
    levels : block sizes, coarse to fine, each dividing the previous, the last 1.
    cols : padded grid columns (whole top-level blocks); rows likewise in ``rows``.
    centres : per block size, the centres ``(2, n_blocks)`` of each block's pixel-centre box,
        row-major over blocks.
    half : per block size, the box half-widths ``(hx, hy)``.
    child : per split factor ``f``, the children's ``(row, col)`` offsets ``(f * f,)`` each.
    extent2 : ``width^2 + height^2`` of the domain (scales the bounds' slack).
    """

    levels: tuple[int, ...]
    rows: int
    cols: int
    centres: dict[int, FloatArray]
    half: dict[int, tuple[float, float]]
    child: dict[int, tuple[IntArray, IntArray]]
    extent2: float


def refine(blocks: BlockGrid, p: FloatArray, a: FloatArray, b: FloatArray) -> list[Resolved]:
    """Resolve every block of ``blocks`` to one owner among robots at ``p`` ``(N, 2)`` with score
    coefficients ``a``, ``b`` ``(N,)``.

    Work items are groups of same-size blocks with a dense ``(K, n_blocks)`` candidate table,
    candidate-major so that per-block reductions run across rows. A dropped candidate becomes a
    dummy robot far away (index N), never competitive, so no masks are needed. Unresolved blocks
    are regrouped by how many candidates survive, so a few crowded blocks do not pad the rest.
    Returns the resolved blocks as tuples ``(size, flat block index, block row, block col,
    owner)`` of arrays.
    """
    n = p.shape[0]
    use_a = bool(np.any(a != 1.0))
    use_b = bool(np.any(b != 0.0))
    # Rows x, y, a, b over N + 1 robots; the dummy N sits ~1e150 m away (finite scores).
    px = np.append(p[:, 0], _FAR)
    py = np.append(p[:, 1], _FAR)
    pa = np.append(a, 1.0)
    pb = np.append(b, 0.0)
    # Bounds on coarse blocks are computed from the box centre and half-widths, which can
    # round differently from the pixel scores; this slack covers that (pixels are scored
    # exactly as brute force does).
    slack = 1e-12 * (blocks.extent2 + float(np.abs(b).max()))
    s = blocks.levels[0]
    nbc = blocks.cols // s
    nb = (blocks.rows // s) * nbc
    br, bc = np.divmod(np.arange(nb), nbc)
    work: list[_Work] = [(0, br, bc, np.repeat(np.arange(n)[:, None], nb, axis=1))]
    resolved: list[Resolved] = []

    while work:
        li, br, bc, cand = work.pop()
        s = blocks.levels[li]
        flat = br * (blocks.cols // s) + bc
        centre = blocks.centres[s].take(flat, axis=1)  # (2, n_blocks)
        gx = px.take(cand)
        gx -= centre[0]
        np.abs(gx, out=gx)
        gy = py.take(cand)
        gy -= centre[1]
        np.abs(gy, out=gy)
        ca = pa.take(cand) if use_a else None
        cb = pb.take(cand) if use_b else None
        if s == 1:  # single pixels: exactly the brute-force score
            resolved.append((s, flat, br, bc, _pixel_owners(gx, gy, ca, cb, cand, n)))
            continue
        keep = _kept(gx, gy, blocks.half[s], ca, cb, slack)
        count = keep.sum(axis=0)
        done = count == 1
        if done.any():
            own = np.where(keep, cand, -1).max(axis=0)[done]
            resolved.append((s, flat[done], br[done], bc[done], own))
        todo = np.flatnonzero(~done)
        if todo.size == 0:
            continue
        keep = keep[:, todo]
        work.extend(
            _children(
                blocks, li, br[todo], bc[todo], np.where(keep, cand[:, todo], n), keep,
                count[todo], n,
            )
        )  # fmt: skip

    return resolved


def _pixel_owners(
    gx: FloatArray,
    gy: FloatArray,
    ca: FloatArray | None,
    cb: FloatArray | None,
    cand: IntArray,
    n: int,
) -> IntArray:
    """Owners of single pixels from the candidates' coordinate gaps ``(K, n_pixels)``."""
    gx *= gx
    gy *= gy
    score = _finish(gx, gy, ca, cb)
    tie = score == score.min(axis=0)
    # Lowest robot index among the minimisers, as np.argmin would pick.
    return np.where(tie, cand, n).min(axis=0)


def _kept(
    gx: FloatArray,
    gy: FloatArray,
    half: tuple[float, float],
    ca: FloatArray | None,
    cb: FloatArray | None,
    slack: float,
) -> NDArray[np.bool_]:
    """Which candidates ``(K, n_blocks)`` may own a pixel of their block: lower bound within
    ``slack`` of the block's smallest upper bound (``gx``, ``gy`` are overwritten)."""
    hx, hy = half
    near_x = np.maximum(gx - hx, 0.0)
    near_x *= near_x
    near_y = np.maximum(gy - hy, 0.0)
    near_y *= near_y
    lower = _finish(near_x, near_y, ca, cb)
    gx += hx
    gx *= gx
    gy += hy
    gy *= gy
    upper = _finish(gx, gy, ca, cb)
    return lower <= upper.min(axis=0) + slack


def _children(
    blocks: BlockGrid,
    li: int,
    br: IntArray,
    bc: IntArray,
    cand: IntArray,
    keep: NDArray[np.bool_],
    count: IntArray,
    n: int,
) -> list[_Work]:
    """The work items of the children of unresolved blocks ``(br, bc)`` at level ``li``: each
    child inherits its parent's surviving candidates (compacted when many were dropped)."""
    f = blocks.levels[li] // blocks.levels[li + 1]
    di, dj = blocks.child[f]
    items: list[_Work] = []
    for g in _groups(count, cand.size):
        cg, kg, ng = (cand, keep, count) if g is None else (cand[:, g], keep[:, g], count[g])
        nk = int(ng.max())
        if nk <= 0.75 * cg.shape[0]:
            cg = _compact(cg, kg, nk, n)
        rows, cols = (br, bc) if g is None else (br[g], bc[g])
        # Children, child-major; each inherits its parent's candidates.
        rows = (rows * f + di[:, None]).ravel()
        cols = (cols * f + dj[:, None]).ravel()
        items.append((li + 1, rows, cols, np.tile(cg, (1, f * f))))
    return items


def _finish(
    dx2: FloatArray, dy2: FloatArray, a: FloatArray | None, b: FloatArray | None
) -> FloatArray:
    """``a * (dx2 + dy2) - b`` in place in ``dx2``, in the operation order brute force uses."""
    dx2 += dy2
    if a is not None:
        dx2 *= a
    if b is not None:
        dx2 -= b
    return dx2


# Regroup unresolved blocks by surviving candidate count only when a level is this large
# (entries of the candidate table); below it the extra numpy calls cost more than padding.
_GROUP_MIN_ENTRIES = 40_000


def _groups(count: IntArray, entries: int) -> list[IntArray | None]:
    """Block groups of similar candidate count (powers of two), or [None] for one group."""
    if entries < _GROUP_MIN_ENTRIES:
        return [None]
    key = np.ceil(np.log2(count)).astype(np.intp)
    order = np.argsort(key, kind="stable")
    edges = np.flatnonzero(np.diff(key[order])) + 1
    return np.split(order, edges)


def _compact(cand: IntArray, keep: NDArray[np.bool_], nk: int, dummy: int) -> IntArray:
    """Move the kept entries of each column of ``cand`` (K, B) to its first ``nk`` rows."""
    k, nblk = cand.shape
    if k <= 32:  # row loop: short accumulations along axis 0 are slow in numpy
        slot = np.empty((k, nblk), dtype=np.intp)
        slot[0] = keep[0]
        for i in range(1, k):
            np.add(slot[i - 1], keep[i], out=slot[i])
    else:
        slot = np.cumsum(keep, axis=0)
    idx = np.flatnonzero(keep)
    cols = idx % nblk
    out = np.full((nk, nblk), dummy, dtype=np.intp)
    out.ravel()[(slot.ravel().take(idx) - 1) * nblk + cols] = cand.ravel().take(idx)
    return out
