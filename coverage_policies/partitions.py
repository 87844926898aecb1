"""Partitions of the domain among robots, on the pixel grid: labels, cell moments and costs.

Every partition here assigns a point q to the robot minimising one score,

    s_i(q) = a_i ||q - p_i||^2 - b_i,

which covers the three kinds of the paper and the general form of (9):

============  =============================  ================================
kind          owner rule                     coefficients
============  =============================  ================================
``voronoi``   min ||q - p_i||                a_i = 1, b_i = 0
``power``     min ||q - p_i||^2 - w_i^2      a_i = 1, b_i = w_i^2
``mw``        min ||q - p_i|| / v_i          a_i = (v_min / v_i)^2, b_i = 0
``general``   min alpha_i ||q - p_i||        a_i = (alpha_i / alpha_max)^2
============  =============================  ================================

(The ``a_i`` are scaled so that equal weights give exactly a_i = 1, hence labels identical to
the standard Voronoi ones.) Ties go to the lowest robot index, as ``np.argmin`` would.

`GridPartitioner` holds a fixed grid and density and labels pixels by their centres. Instead
of scoring every pixel against every robot it refines blocks of pixels: for a block and a
robot, the distance from the robot to the block's pixel-centre bounding box gives a lower and
an upper bound of the robot's score over the block; a robot whose lower bound exceeds the
smallest upper bound owns no pixel of the block and is dropped; a block left with one robot is
owned by it whole and contributes its precomputed density sums; the rest split into four.
The bounds carry a slack far above their rounding error and single pixels are scored with the
same floating-point operations as brute force, so the labels equal brute force exactly, ties
included (`brute_force_labels` is the reference). The refinement itself is
`coverage_policies.block_refinement`.

Cells that hold no pixel (or no mass) get mass 0 and centroid equal to the robot's own
position, never NaN.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.block_refinement import BlockGrid, Resolved, refine
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import PAPER_RESOLUTION, Domain, check_resolution
from coverage_policies.kinds import PartitionKind, check_positions, check_weights

# Block sizes of the refinement, coarse to fine (each divides the previous one).
DEFAULT_LEVELS: tuple[int, ...] = (32, 16, 8, 4, 2, 1)


def score_coefficients(
    kind: str, n: int, weights: ArrayLike | None = None, *, name: str = "weights"
) -> tuple[FloatArray, FloatArray]:
    """Coefficients ``(a, b)``, each shape ``(n,)``, of the score ``a_i ||q - p_i||^2 - b_i``.

    Parameters
    ----------
    kind : "voronoi" (weights ignored), "power" (weights = w_i, any sign), "mw" (weights =
        maximum speeds v_i > 0) or "general" (weights = alpha_i > 0 of (9)); the weights are
        checked by `coverage_policies.kinds.check_weights`.
    name : the argument named in errors.
    """
    w = check_weights(kind, weights, n, name=name)
    if kind == "voronoi":
        return np.ones(n), np.zeros(n)
    if kind == "power":
        return np.ones(n), w * w
    if kind == "mw":
        return (w.min() / w) ** 2, np.zeros(n)
    return (w / w.max()) ** 2, np.zeros(n)  # "general"


def owners_of_points(
    points: ArrayLike, positions: ArrayLike, a: ArrayLike, b: ArrayLike, *, chunk: int = 1 << 18
) -> IntArray:
    """Owner index of each point, shape ``(M,)``: argmin_i a_i ||q - p_i||^2 - b_i.

    Brute force over all robots in chunks of about ``chunk`` point-robot pairs; this is the
    reference the grid refinement must reproduce, pixel for pixel.
    """
    q = np.asarray(points, dtype=float).reshape(-1, 2)
    p = np.asarray(positions, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    out = np.empty(q.shape[0], dtype=np.intp)
    step = max(1, chunk // p.shape[0])
    for s in range(0, q.shape[0], step):
        qx = q[s : s + step, 0, None]
        qy = q[s : s + step, 1, None]
        dx = qx - p[:, 0]
        dy = qy - p[:, 1]
        out[s : s + step] = np.argmin(a * (dx * dx + dy * dy) - b, axis=1)
    return out


def brute_force_labels(
    domain: Domain,
    resolution: Sequence[int],
    positions: ArrayLike,
    kind: str,
    weights: ArrayLike | None = None,
) -> IntArray:
    """Label image ``(rows, cols)`` by scoring every pixel centre against every robot."""
    grid = domain.grid(tuple(resolution))
    p = check_positions(positions)
    a, b = score_coefficients(kind, p.shape[0], weights)
    X, Y = grid.mesh()
    q = np.column_stack([X.ravel(), Y.ravel()])
    return owners_of_points(q, p, a, b).reshape(grid.shape)


@dataclass(frozen=True, eq=False)
class GridPartition:
    """A partition on the grid and its per-cell integrals (midpoint rule on the pixels).

    Attributes
    ----------
    positions : (N, 2)
    mass : (N,) ``m_i = int_{V_i} phi``.
    first : (N, 2) ``int_{V_i} q phi``.
    second : (N,) ``int_{V_i} ||q||^2 phi``.
    centroid : (N, 2) ``first / mass``; the robot's position where the mass is 0.
    labels : (rows, cols) owner of each pixel (row 0 at ymin), or None if not requested.
    """

    positions: FloatArray
    mass: FloatArray
    first: FloatArray
    second: FloatArray
    centroid: FloatArray
    labels: IntArray | None

    @property
    def squared_distance_integrals(self) -> FloatArray:
        """``int_{V_i} ||q - p_i||^2 phi``, shape ``(N,)``."""
        p = self.positions
        j = self.second - 2.0 * np.einsum("ij,ij->i", p, self.first) + (p * p).sum(1) * self.mass
        return np.maximum(j, 0.0)  # rounding can leave -1e-17 for empty-ish cells


class GridPartitioner:
    """Cell labels and moments on a fixed grid with a fixed density.

    The density is evaluated once, at the pixel centres; ``phi dA`` and its products with x,
    y and ||q||^2 are summed once per refinement block size.

    Parameters
    ----------
    domain : the rectangle (the arena by default).
    density : any density or vectorised callable phi(x, y).
    resolution : ``(rows, cols)``, the paper's (400, 640) by default.
    levels : refinement block sizes, coarse to fine; each divides the previous; the last is 1.
    """

    def __init__(
        self,
        domain: Domain | Sequence[float] | None = None,
        density: Density | object = 1.0,
        resolution: Sequence[int] = PAPER_RESOLUTION,
        *,
        levels: Sequence[int] = DEFAULT_LEVELS,
    ) -> None:
        self.domain = Domain.from_any(domain)
        self.resolution = check_resolution(resolution)
        self.density = as_density(density)
        self.grid = self.domain.grid(self.resolution)
        self.levels = _check_levels(levels)
        rows, cols = self.resolution
        top = self.levels[0]
        # Pad the grid to whole top-level blocks with zero-weight pixels beyond the domain.
        self._rows_p = -(-rows // top) * top
        self._cols_p = -(-cols // top) * top
        g = self.grid
        X, Y = g.mesh()
        w = np.asarray(self.density(X, Y), dtype=float) * g.pixel_area
        if w.shape != (rows, cols) or not np.all(np.isfinite(w)) or w.min() < 0:
            raise ValueError("density must give finite nonnegative values on the grid")
        self.total_mass = float(w.sum())
        pix = np.zeros((self._rows_p, self._cols_p, 4))
        pix[:rows, :cols, 0] = w
        pix[:rows, :cols, 1] = w * X
        pix[:rows, :cols, 2] = w * Y
        pix[:rows, :cols, 3] = w * (X * X + Y * Y)
        # Per level, row-major over blocks: density sums (n_blocks, 4) of phi dA times
        # 1, x, y, ||q||^2; the centre of each block's pixel-centre box (2, n_blocks), which
        # for s = 1 is exactly the pixel centre of `Domain.grid`; and the box half-widths.
        self._sums: dict[int, FloatArray] = {}
        self._centres: dict[int, FloatArray] = {}
        self._half: dict[int, tuple[float, float]] = {}
        for s in self.levels:
            nbr, nbc = self._rows_p // s, self._cols_p // s
            self._sums[s] = pix.reshape(nbr, s, nbc, s, 4).sum(axis=(1, 3)).reshape(-1, 4)
            cx = self.domain.xmin + (np.arange(nbc) * s + 0.5 * s) * g.dx
            cy = self.domain.ymin + (np.arange(nbr) * s + 0.5 * s) * g.dy
            self._centres[s] = np.stack([np.tile(cx, nbr), np.repeat(cy, nbc)])
            self._half[s] = (0.5 * (s - 1) * g.dx, 0.5 * (s - 1) * g.dy)
        self._child = {}
        for i in range(len(self.levels) - 1):
            f = self.levels[i] // self.levels[i + 1]
            self._child[f] = np.divmod(np.arange(f * f), f)
        self._blocks = BlockGrid(
            levels=self.levels,
            rows=self._rows_p,
            cols=self._cols_p,
            centres=self._centres,
            half=self._half,
            child=self._child,
            extent2=self.domain.width**2 + self.domain.height**2,
        )

    def partition(
        self,
        positions: ArrayLike,
        kind: PartitionKind = "voronoi",
        weights: ArrayLike | None = None,
        *,
        labels: bool = False,
    ) -> GridPartition:
        """Partition for robots at ``positions`` ``(N, 2)`` (anywhere: `coverage_policies.kinds`).

        ``kind`` and ``weights`` as in `score_coefficients`; ``labels=True`` also returns the
        label image (costs a little more).
        """
        p = check_positions(positions)
        a, b = score_coefficients(kind, p.shape[0], weights)
        return self.partition_scores(p, a, b, labels=labels)

    def partition_scores(
        self, positions: FloatArray, a: FloatArray, b: FloatArray, *, labels: bool = False
    ) -> GridPartition:
        """`partition` with the score coefficients given directly (already validated)."""
        n = positions.shape[0]
        resolved = refine(self._blocks, positions, a, b)
        owner = np.concatenate([own for _, _, _, _, own in resolved])
        sums = np.concatenate([self._sums[s].take(flat, axis=0) for s, flat, *_ in resolved])
        acc = np.empty((n, 4))
        for k in range(4):
            acc[:, k] = np.bincount(owner, weights=sums[:, k], minlength=n)
        mass = acc[:, 0]
        first = acc[:, 1:3]
        safe = np.where(mass > 0, mass, 1.0)
        centroid = np.where((mass > 0)[:, None], first / safe[:, None], positions)
        return GridPartition(
            positions=positions,
            mass=mass,
            first=first,
            second=acc[:, 3],
            centroid=centroid,
            labels=self._paint(resolved) if labels else None,
        )

    def _paint(self, resolved: list[Resolved]) -> IntArray:
        image = np.empty((self._rows_p, self._cols_p), dtype=np.intp)
        for s, _, br, bc, own in resolved:
            view = image.reshape(self._rows_p // s, s, self._cols_p // s, s).transpose(0, 2, 1, 3)
            view[br, bc] = own[:, None, None]
        rows, cols = self.resolution
        return image[:rows, :cols].copy()


def _check_levels(levels: Sequence[int]) -> tuple[int, ...]:
    lv = tuple(int(s) for s in levels)
    if not lv or lv[-1] != 1 or any(s < 1 for s in lv):
        raise ValueError(f"levels must be positive block sizes ending in 1, got {levels!r}")
    if any(lv[i] % lv[i + 1] or lv[i] == lv[i + 1] for i in range(len(lv) - 1)):
        raise ValueError(f"levels must decrease, each dividing the previous, got {levels!r}")
    return lv


# --------------------------------------------------------------------------------------------
# A small cache of partitioners: the grid and density are fixed across a run's control steps.

_CACHE_SIZE = 8
_cache: OrderedDict[tuple, tuple[object, GridPartitioner]] = OrderedDict()


def grid_partitioner(
    density: Density | object,
    domain: Domain | Sequence[float] | None = None,
    resolution: Sequence[int] = PAPER_RESOLUTION,
) -> GridPartitioner:
    """A cached `GridPartitioner` for ``(domain, resolution, density)``.

    The density is keyed by identity; the cache holds a reference to it, so its id cannot be
    reused by another object while the entry lives (least recently used of 8 is dropped).
    Mutating a density object after use is not detected.
    """
    dom = Domain.from_any(domain)
    res = check_resolution(resolution)
    key = (dom, res, id(density))
    hit = _cache.get(key)
    if hit is not None and hit[0] is density:
        _cache.move_to_end(key)
        return hit[1]
    part = GridPartitioner(dom, density, res)
    _cache[key] = (density, part)
    _cache.move_to_end(key)
    while len(_cache) > _CACHE_SIZE:
        _cache.popitem(last=False)
    return part


# --------------------------------------------------------------------------------------------
# Costs (7), (8), H_p and (9) on the grid.


def locational_cost(
    grid: GridPartitioner, positions: ArrayLike, *, per_cell: bool = False
) -> float | FloatArray:
    """H (7): ``sum_i int_{V_i} ||q - p_i||^2 phi`` over standard Voronoi cells."""
    j = grid.partition(positions, "voronoi").squared_distance_integrals
    return j if per_cell else float(j.sum())


def power_cost(
    grid: GridPartitioner, positions: ArrayLike, weights: ArrayLike, *, per_cell: bool = False
) -> float | FloatArray:
    """H_p: ``sum_i int_{V_p,i} (||q - p_i||^2 - w_i^2) phi`` over power cells."""
    part = grid.partition(positions, "power", weights)
    w = np.asarray(weights, dtype=float)
    c = part.squared_distance_integrals - w * w * part.mass
    return c if per_cell else float(c.sum())


def temporal_cost(
    grid: GridPartitioner, positions: ArrayLike, speeds: ArrayLike, *, per_cell: bool = False
) -> float | FloatArray:
    """H_v (8): ``sum_i int_{V_MW,i} ||q - p_i||^2 / v_i^2 phi`` over MW cells, s^2."""
    part = grid.partition(positions, "mw", speeds)
    v = np.asarray(speeds, dtype=float)
    c = part.squared_distance_integrals / (v * v)
    return c if per_cell else float(c.sum())


def generalized_cost(
    grid: GridPartitioner,
    positions: ArrayLike,
    alpha: ArrayLike,
    beta: ArrayLike,
    densities: Sequence[Density | object] | None = None,
    *,
    per_cell: bool = False,
) -> float | FloatArray:
    """H_g (9): ``sum_i int_{V_MW,i(alpha)} beta_i ||q - p_i||^2 phi_i``.

    Parameters
    ----------
    alpha : (N,) > 0, cell weights (owner minimises alpha_i ||q - p_i||).
    beta : (N,) > 0, cost weights.
    densities : N per-robot densities phi_i, or None for the partitioner's density. With
        per-robot densities each phi_i is evaluated at the pixel centres of cell i.
    """
    p = check_positions(positions)
    n = p.shape[0]
    a, b0 = score_coefficients("general", n, alpha, name="alpha")
    beta = np.asarray(beta, dtype=float)
    if beta.shape != (n,) or not np.all(np.isfinite(beta)) or np.any(beta <= 0):
        raise ValueError(f"beta must be finite and positive with shape ({n},)")
    if densities is None:
        part = grid.partition_scores(p, a, b0)
        c = beta * part.squared_distance_integrals
        return c if per_cell else float(c.sum())
    if len(densities) != n:
        raise ValueError(f"densities must hold {n} densities, one per robot, got {len(densities)}")
    phis = [as_density(d) for d in densities]
    labels = grid.partition_scores(p, a, b0, labels=True).labels.ravel()
    X, Y = grid.grid.mesh()
    X, Y = X.ravel(), Y.ravel()
    order = np.argsort(labels, kind="stable")
    bounds = np.concatenate([[0], np.cumsum(np.bincount(labels, minlength=n))])
    c = np.zeros(n)
    for i, phi in enumerate(phis):
        idx = order[bounds[i] : bounds[i + 1]]
        if idx.size:
            qx, qy = X[idx], Y[idx]
            d2 = (qx - p[i, 0]) ** 2 + (qy - p[i, 1]) ** 2
            c[i] = beta[i] * float(np.sum(d2 * np.asarray(phi(qx, qy), dtype=float)))
    c *= grid.grid.pixel_area
    return c if per_cell else float(c.sum())
