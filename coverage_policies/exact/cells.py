"""Exact cells on a rectangle: multiplicatively weighted (MW), power and standard Voronoi.

Every cell is ``D`` intersected with one region per other robot: a disk, a disk complement or
a half-plane. Its boundary lies on the rectangle's four edges and on the bisectors with the
other robots. Each candidate curve is split at its crossings with the others; a sub-piece
lies on the cell's boundary iff its midpoint satisfies every other constraint (its own curve
holds it with equality, and its left side is the cell's side by construction). No planar
arrangement is built.

Bisectors of robot i against robot j (``d = |p_j - p_i|``, ``n = (p_j - p_i) / d``), all
written with the cell of i on their left (`coverage_policies.exact.curves`):

- MW (``|q - p_i| / v_i <= |q - p_j| / v_j``): the Apollonius circle of Lemma 1, anchored at
  the point dividing ``p_i p_j`` in the ratio ``v_i : v_j``, with curvature
  ``(v_j^2 - v_i^2) / (v_i v_j d)``: positive (i owns the disk, Lemma 2) when j is faster,
  negative (i owns the outside) when j is slower, zero (a line) for equal speeds.
- power (``|q - p_i|^2 - w_i^2 <= |q - p_j|^2 - w_j^2``): the line through
  ``p_i + n (d^2 + w_i^2 - w_j^2) / (2 d)`` normal to ``n``. Voronoi is ``w = 0``.

Robots that cannot touch a cell are dropped safely first, by a quadtree over the rectangle. A
robot is a candidate of a square (centre g, half-diagonal delta) if its cost at g is within
the Lipschitz slack of the lowest cost there: then every robot owning a point of the square is
a candidate. Squares with more than `LEAF_CANDIDATES` candidates are split (children test only
their parent's candidates). A point on the boundary of cells i and j is owned by both, so i
and j are candidates of a common leaf: only such pairs are cut against each other. Each cell
also lies within ``rho_i`` of ``p_i`` (the farthest leaf it is a candidate of, plus delta),
which filters midpoints cheaply, and kept midpoints are finally checked against every robot
left out.

Coincident robots: the dominant one (fastest; largest power weight; then lowest index) takes
the shared region, the others get empty cells.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coverage_policies.array_types import FloatArray
from coverage_policies.exact import curves
from coverage_policies.exact.boundary import (
    EDGE_BOTTOM,
    EDGE_LEFT,
    EDGE_RIGHT,
    EDGE_TOP,
    CellBoundary,
    empty_boundary,
)
from coverage_policies.kinds import CELL_KINDS, CellKind, check_positions, check_weights
from robotarium_sim.constants import ARENA

#: Robots closer than this (times the domain's diagonal) count as coincident.
COINCIDENT_TOL = 1e-12
#: A midpoint this close (times the diagonal) to another curve, at the quarter points too,
#: means the two curves coincide.
COINCIDENT_CURVE_TOL = 1e-10
#: Sub-pieces shorter than this (times the diagonal) are dropped: repeated split points.
MIN_PIECE = 1e-14
#: Pruning quadtree: squares across the longer side at the root; squares with more candidate
#: robots than LEAF_CANDIDATES are split, down to a half-diagonal of MIN_SQUARE times the
#: domain's diagonal.
ROOT_SQUARES = 32
LEAF_CANDIDATES = 4
MIN_SQUARE = 1e-6
#: Budget of array elements per chunk of cells in the midpoint test.
CHUNK_ELEMENTS = 1_500_000


def check_domain(domain: Iterable[float] | None) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` from a 4-sequence (or a ``Domain``); the arena if None."""
    values = ARENA if domain is None else tuple(float(v) for v in domain)
    if len(values) != 4:
        raise ValueError(f"domain must be (xmin, xmax, ymin, ymax), got {values!r}")
    xmin, xmax, ymin, ymax = values
    if not all(math.isfinite(v) for v in values) or not (xmin < xmax and ymin < ymax):
        raise ValueError(f"domain must be finite with xmin < xmax and ymin < ymax, got {values!r}")
    return xmin, xmax, ymin, ymax


def _dominated(p: FloatArray, strength: FloatArray, tol: float) -> NDArray[np.bool_]:
    """Robots sharing their position with a stronger one (or an equal one of lower index)."""
    n = p.shape[0]
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=-1)
    idx = np.arange(n)
    stronger = (strength[None, :] > strength[:, None]) | (
        (strength[None, :] == strength[:, None]) & (idx[None, :] < idx[:, None])
    )
    return np.any((d <= tol) & stronger & (idx[None, :] != idx[:, None]), axis=1)


def _pair_costs(
    p: FloatArray, kind: str, w: FloatArray, robots: NDArray[np.intp], q: FloatArray
) -> FloatArray:
    """Cost of robot ``robots[k]`` at point ``q[k]`` (broadcast), shape of ``robots``."""
    d = np.hypot(q[..., 0] - p[robots, 0], q[..., 1] - p[robots, 1])
    if kind == "mw":
        return d / w[robots]
    return d * d - w[robots] ** 2


def _edge_curves(dom: tuple[float, ...]) -> tuple[FloatArray, FloatArray, NDArray[np.intp]]:
    """Anchors (4, 2), tangents (4, 2) and labels (4,) of the edges, interior on the left."""
    xmin, xmax, ymin, ymax = dom
    xm, ym = 0.5 * (xmin + xmax), 0.5 * (ymin + ymax)
    anchor = np.array([[xmin, ym], [xm, ymin], [xmax, ym], [xm, ymax]])
    tangent = np.array([[0.0, -1.0], [1.0, 0.0], [0.0, 1.0], [-1.0, 0.0]])
    labels = np.array([EDGE_LEFT, EDGE_BOTTOM, EDGE_RIGHT, EDGE_TOP], dtype=np.intp)
    return anchor, tangent, labels


def _bisectors(
    p: FloatArray, kind: str, w: FloatArray, i: NDArray[np.intp], j: NDArray[np.intp]
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Anchors (J, 2), tangents (J, 2), curvatures (J,) of the bisectors of pairs (i, j)
    ``(J,)``, the cell of i on their left."""
    diff = p[j] - p[i]
    d = np.hypot(diff[:, 0], diff[:, 1])
    n = diff / d[:, None]
    if kind == "mw":
        vi, vj = w[i], w[j]
        anchor = p[i] + n * (d * vi / (vi + vj))[:, None]
        kappa = (vj - vi) * (vj + vi) / (vi * vj * d)
    else:
        anchor = p[i] + n * ((d * d + w[i] ** 2 - w[j] ** 2) / (2.0 * d))[:, None]
        kappa = np.zeros(j.size)
    nu = -n  # towards p_i: the cell's side
    tangent = np.stack([nu[:, 1], -nu[:, 0]], axis=-1)  # rot90(tangent) == nu
    return anchor, tangent, kappa


def build_cells(
    positions: ArrayLike,
    kind: CellKind,
    weights: ArrayLike | None = None,
    domain: Iterable[float] | None = None,
) -> list[CellBoundary]:
    """Exact cells of all robots on the rectangle ``domain``.

    Parameters
    ----------
    positions : ``(N, 2)`` robot positions.
    kind : ``"mw"`` (``weights`` are the speeds ``v_i > 0``), ``"power"`` (``weights`` are
        ``w_i`` in ``|q - p_i|^2 - w_i^2``) or ``"voronoi"`` (``weights`` ignored).
    domain : ``(xmin, xmax, ymin, ymax)``; the Robotarium arena if None.

    Returns
    -------
    One `CellBoundary` per robot, in robot order (empty ones included).
    """
    p = check_positions(positions)
    w = check_weights(kind, weights, p.shape[0], kinds=CELL_KINDS)
    dom = check_domain(domain)
    diag = math.hypot(dom[1] - dom[0], dom[3] - dom[2])
    strength = w if kind == "mw" else w**2
    active = ~_dominated(p, strength, COINCIDENT_TOL * diag)
    rho, near = _reach(p, kind, w, active, dom)
    robots = np.flatnonzero(np.isfinite(rho))
    return _cells(p, kind, w, rho, near, active, robots, dom, diag)


def _reach(
    p: FloatArray, kind: str, w: FloatArray, active: NDArray[np.bool_], dom: tuple[float, ...]
) -> tuple[FloatArray, NDArray[np.bool_]]:
    """Radii ``rho`` (N,) with each cell inside ``|q - p_i| <= rho_i`` (-inf for an empty cell
    or an inactive robot), and which pairs of robots may share a boundary, ``(N, N)``."""
    n = p.shape[0]
    xmin, xmax, ymin, ymax = dom
    width, height = xmax - xmin, ymax - ymin
    diag = math.hypot(width, height)
    step = max(width, height) / ROOT_SQUARES
    nx, ny = math.ceil(width / step), math.ceil(height / step)
    hx, hy = width / nx, height / ny
    gx, gy = np.meshgrid(xmin + (np.arange(nx) + 0.5) * hx, ymin + (np.arange(ny) + 0.5) * hy)
    centre = np.stack([gx.ravel(), gy.ravel()], axis=-1)
    ids = np.flatnonzero(active)
    rho = np.full(n, -np.inf)
    near = np.zeros((n, n), dtype=bool)
    # Work list of batches of equal-sized squares with padded candidate lists.
    cand = np.broadcast_to(ids, (centre.shape[0], ids.size))
    batches = [(centre, cand, np.ones(cand.shape, dtype=bool), hx, hy)]
    while batches:
        centre, cand, mask, hx, hy = batches.pop()
        delta = 0.5 * math.hypot(hx, hy)
        dist = np.hypot(centre[:, None, 0] - p[cand, 0], centre[:, None, 1] - p[cand, 1])
        cost = np.where(mask, _pair_costs(p, kind, w, cand, centre[:, None, :]), np.inf)
        best = np.argmin(cost, axis=1)[:, None]
        low = np.take_along_axis(cost, best, axis=1)
        if kind == "mw":
            # F(q) <= F(g) + delta / v_best and t_i(g) <= t_i(q) + delta / v_i.
            slack = delta / np.take_along_axis(w[cand], best, axis=1) + delta / w[cand]
        else:
            # F(q) <= F(g) + 2 delta |g - p_best| + delta^2, and
            # f_i(g) <= f_i(q) + 2 delta (|g - p_i| + delta) + delta^2.
            d_best = np.take_along_axis(dist, best, axis=1)
            slack = 2.0 * delta * (d_best + dist + delta) + 2.0 * delta**2
        mask = mask & (cost <= low + slack * (1.0 + 1e-9) + 1e-12 * (np.abs(low) + 1.0))
        count = mask.sum(axis=1)
        leaf = (count <= LEAF_CANDIDATES) | (delta <= MIN_SQUARE * diag)
        # Candidates first, so that a prefix of the columns holds them all.
        order = np.argsort(~mask, axis=1, kind="stable")
        cand, mask, dist = (np.take_along_axis(x, order, axis=1) for x in (cand, mask, dist))
        # Leaves: how far each cell reaches, which cells may share a boundary.
        if leaf.any():
            width_leaf = int(count[leaf].max())
            lc, lm = cand[leaf, :width_leaf], mask[leaf, :width_leaf]
            np.maximum.at(rho, lc[lm], dist[leaf, :width_leaf][lm] + delta)
            sq, i, j = np.nonzero(lm[:, :, None] & lm[:, None, :])
            near[lc[sq, i], lc[sq, j]] = True
        # The other squares split in four, keeping only their candidates, batched by count
        # (rounded up to a power of two) so that padding stays small.
        split = np.flatnonzero(~leaf)
        if split.size == 0:
            continue
        bucket = np.ceil(np.log2(count[split])).astype(np.intp)
        hx, hy = 0.5 * hx, 0.5 * hy
        offsets = 0.5 * np.array([[-hx, -hy], [hx, -hy], [-hx, hy], [hx, hy]])
        for b in np.unique(bucket):
            rows = split[bucket == b]
            width = int(count[rows].max())
            kids = (centre[rows][:, None, :] + offsets[None, :, :]).reshape(-1, 2)
            batches.append(
                (
                    kids,
                    np.repeat(cand[rows, :width], 4, axis=0),
                    np.repeat(mask[rows, :width], 4, axis=0),
                    hx,
                    hy,
                )
            )
    finite = np.isfinite(rho)
    rho[finite] = rho[finite] * (1.0 + 1e-9) + 1e-12 * diag
    np.fill_diagonal(near, False)
    return rho, near


def _cells(
    p: FloatArray,
    kind: str,
    w: FloatArray,
    rho: FloatArray,
    near: NDArray[np.bool_],
    active: NDArray[np.bool_],
    robots: NDArray[np.intp],
    dom: tuple[float, ...],
    diag: float,
) -> list[CellBoundary]:
    """Cells of ``robots`` cut by the edges and their bisectors with ``near[i]``."""
    cells = [empty_boundary(i) for i in range(p.shape[0])]
    # Cells by decreasing number of curves, chunked so that padding to the chunk's largest
    # count wastes little (a chunk stops where the count falls below 2/3 of its first).
    curves_of = 4 + near.sum(axis=1)
    order = sorted(robots.tolist(), key=lambda i: -int(curves_of[i]))
    start = 0
    while start < len(order):
        k_max = int(curves_of[order[start]])
        count = max(1, CHUNK_ELEMENTS // (2 * k_max**3))
        chunk = order[start : start + count]
        chunk = [i for i in chunk if 3 * curves_of[i] >= 2 * k_max]
        start += len(chunk)
        for cell in _chunk_cells(p, kind, w, rho, near, active, chunk, k_max, dom, diag):
            cells[cell.robot] = cell
    return cells


def _chunk_cells(
    p: FloatArray,
    kind: str,
    w: FloatArray,
    rho: FloatArray,
    near: NDArray[np.bool_],
    active: NDArray[np.bool_],
    chunk: list[int],
    k_max: int,
    dom: tuple[float, ...],
    diag: float,
) -> list[CellBoundary]:
    """Cells of the robots in ``chunk``, their curves padded to ``k_max``."""
    anchor, tangent, kappa, labels, valid = _chunk_curves(p, kind, w, near, chunk, k_max, dom)
    starts, stops, ok = _split_pieces(anchor, tangent, kappa, valid, diag)
    ci, ki, s0, s1, q_mid, own = _boundary_pieces(
        p, rho, chunk, dom, diag, anchor, tangent, kappa, valid, starts, stops, ok
    )
    # The robots left out hold strictly at every point of the cell; check them at the survivors.
    if ci.size:
        others = active[None, :] & ~near[own]
        others[np.arange(own.size), own] = False
        everyone = np.arange(p.shape[0])[:, None]
        cost = _pair_costs(p, kind, w, everyone, q_mid[None, :, :])  # (N, Q)
        mine = cost[own, np.arange(own.size)]
        beaten = np.any(others.T & (cost < mine[None, :]), axis=0)
        ci, ki, s0, s1 = (a[~beaten] for a in (ci, ki, s0, s1))

    out = []
    bounds = np.searchsorted(ci, np.arange(len(chunk) + 1))
    for r, i in enumerate(chunk):
        sl = slice(bounds[r], bounds[r + 1])
        kc = ki[sl]
        out.append(
            CellBoundary(
                robot=int(i),
                anchor=anchor[r, kc],
                tangent=tangent[r, kc],
                curvature=kappa[r, kc],
                start=s0[sl],
                stop=s1[sl],
                neighbor=labels[r, kc],
            )
        )
    return out


def _chunk_curves(
    p: FloatArray,
    kind: str,
    w: FloatArray,
    near: NDArray[np.bool_],
    chunk: list[int],
    k_max: int,
    dom: tuple[float, ...],
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.intp], NDArray[np.bool_]]:
    """The curves of each cell of ``chunk``, padded to ``k_max``: the four edges, then the
    bisectors with its ``near`` robots: anchors and tangents ``(C, k_max, 2)``, curvatures,
    labels (the neighbour, edges negative, padding -99) and which are valid."""
    c = len(chunk)
    anchor = np.zeros((c, k_max, 2))
    tangent = np.zeros((c, k_max, 2))
    tangent[..., 0] = 1.0
    kappa = np.zeros((c, k_max))
    labels = np.full((c, k_max), -99, dtype=np.intp)
    valid = np.zeros((c, k_max), dtype=bool)
    e_anchor, e_tangent, e_labels = _edge_curves(dom)
    anchor[:, :4], tangent[:, :4], labels[:, :4] = e_anchor, e_tangent, e_labels
    rows, js = np.nonzero(near[chunk])
    first = np.searchsorted(rows, np.arange(c))
    slot = 4 + np.arange(rows.size) - first[rows]
    i = np.asarray(chunk, dtype=np.intp)[rows]
    anchor[rows, slot], tangent[rows, slot], kappa[rows, slot] = _bisectors(p, kind, w, i, js)
    labels[rows, slot] = js
    valid[:, :4] = True
    valid[rows, slot] = True
    return anchor, tangent, kappa, labels, valid


def _split_pieces(
    anchor: FloatArray,
    tangent: FloatArray,
    kappa: FloatArray,
    valid: NDArray[np.bool_],
    diag: float,
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Each curve cut at its crossings with the cell's other curves: piece starts and stops
    ``(C, K, S)`` (arc length; a closed curve's last piece wraps) and which pieces exist."""
    c, k_max = kappa.shape
    # Split points: crossings of every pair, solved on the lower-indexed curve.
    s_a, s_b = curves.intersect(
        anchor[:, :, None, :],
        tangent[:, :, None, :],
        kappa[:, :, None],
        anchor[:, None, :, :],
        tangent[:, None, :, :],
        kappa[:, None, :],
    )
    kk = np.arange(k_max)
    upper = (kk[:, None] < kk[None, :])[None, :, :, None]
    splits = np.where(upper, s_a, s_b.transpose(0, 2, 1, 3))
    pair_ok = valid[:, :, None] & valid[:, None, :] & (kk[:, None] != kk[None, :])[None]
    splits = np.where(pair_ok[..., None], splits, np.nan).reshape(c, k_max, 2 * k_max)
    per = curves.period(kappa)
    closed = np.isfinite(per)
    per_safe = np.where(closed, per, 1.0)[..., None]
    wrapped = splits - per_safe * np.floor(splits / per_safe + 0.5)
    splits = np.where(closed[..., None], wrapped, splits)
    srt = np.sort(splits, axis=-1)  # NaN last
    count = np.sum(np.isfinite(srt), axis=-1)
    srt = srt[..., : max(1, int(count.max()))]

    starts = srt
    stops = np.concatenate([srt[..., 1:], np.full((c, k_max, 1), np.nan)], axis=-1)
    rows, cols = np.nonzero(closed & valid & (count > 0))
    last = count[rows, cols] - 1
    stops[rows, cols, last] = srt[rows, cols, 0] + per[rows, cols]
    rows, cols = np.nonzero(closed & valid & (count == 0))
    starts[rows, cols, 0] = -0.5 * per[rows, cols]
    stops[rows, cols, 0] = 0.5 * per[rows, cols]
    with np.errstate(invalid="ignore"):
        ok = (
            np.isfinite(starts)
            & np.isfinite(stops)
            & (stops - starts > MIN_PIECE * diag)
            & valid[..., None]
        )
    return np.where(ok, starts, 0.0), np.where(ok, stops, 0.0), ok


_Pieces = tuple[
    NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray, FloatArray, NDArray[np.intp]
]


def _boundary_pieces(
    p: FloatArray,
    rho: FloatArray,
    chunk: list[int],
    dom: tuple[float, ...],
    diag: float,
    anchor: FloatArray,
    tangent: FloatArray,
    kappa: FloatArray,
    valid: NDArray[np.bool_],
    starts: FloatArray,
    stops: FloatArray,
    ok: NDArray[np.bool_],
) -> tuple[
    NDArray[np.intp], NDArray[np.intp], FloatArray, FloatArray, FloatArray, NDArray[np.intp]
]:
    """The pieces on the cells' boundaries, cheap tests first (the rectangle, the disk of
    reach), then the cell's side of every other curve. Per piece: its cell (chunk row), curve,
    start, stop, midpoint ``(Q, 2)`` and robot."""
    ci, ki, mi = np.nonzero(ok)
    s0, s1 = starts[ci, ki, mi], stops[ci, ki, mi]
    mid = 0.5 * (s0 + s1)
    q_mid = curves.points(anchor[ci, ki], tangent[ci, ki], kappa[ci, ki], mid)
    xmin, xmax, ymin, ymax = dom
    tie_tol = COINCIDENT_CURVE_TOL * diag
    own = np.asarray(chunk, dtype=np.intp)[ci]
    pre = (
        (q_mid[:, 0] >= xmin - tie_tol)
        & (q_mid[:, 0] <= xmax + tie_tol)
        & (q_mid[:, 1] >= ymin - tie_tol)
        & (q_mid[:, 1] <= ymax + tie_tol)
        & (np.hypot(q_mid[:, 0] - p[own, 0], q_mid[:, 1] - p[own, 1]) <= rho[own])
    )
    ci, ki, s0, s1, mid, q_mid, own = (a[pre] for a in (ci, ki, s0, s1, mid, q_mid, own))
    h = curves.side(anchor[ci], tangent[ci], kappa[ci], q_mid[:, None, :])  # (Q, K)
    passes = h > 0
    small = np.abs(h) <= tie_tol
    if np.any(small):
        qi, li = np.nonzero(small)
        passes[qi, li] = _near_ties(
            anchor, tangent, kappa, ci[qi], ki[qi], li, s0[qi], s1[qi], mid[qi], q_mid[qi], tie_tol
        )
    kk = np.arange(kappa.shape[1])
    ignore = ~valid[ci] | (kk[None, :] == ki[:, None])
    keep = np.all(passes | ignore, axis=-1)
    return ci[keep], ki[keep], s0[keep], s1[keep], q_mid[keep], own[keep]


def _near_ties(
    anchor: FloatArray,
    tangent: FloatArray,
    kappa: FloatArray,
    cq: NDArray[np.intp],
    kq: NDArray[np.intp],
    li: NDArray[np.intp],
    s0: FloatArray,
    s1: FloatArray,
    mid: FloatArray,
    q_mid: FloatArray,
    tie_tol: float,
) -> NDArray[np.bool_]:
    """Whether pieces ``(cq, kq)`` with midpoints within ``tie_tol`` of curve ``li`` pass it:
    coincident curves with the same side keep the piece on the lowest-indexed one; otherwise
    the other curve only touches the piece near its midpoint, so any other point decides."""
    length = s1 - s0
    coincident = np.ones(cq.size, dtype=bool)
    clearest = np.zeros(cq.size)  # H at the quarter point farthest from the other curve
    for frac in (0.25, 0.75):
        q = curves.points(anchor[cq, kq], tangent[cq, kq], kappa[cq, kq], s0 + frac * length)
        hq = curves.side(anchor[cq, li], tangent[cq, li], kappa[cq, li], q)
        coincident &= np.abs(hq) <= tie_tol
        clearest = np.where(np.abs(hq) > np.abs(clearest), hq, clearest)
    grad = curves.side_gradient(anchor[cq, li], tangent[cq, li], kappa[cq, li], q_mid)
    normal = curves.rot90(curves.tangents(tangent[cq, kq], kappa[cq, kq], mid))
    same = np.sum(grad * normal, axis=-1) > 0
    return np.where(coincident, same & (li > kq), clearest > 0)


def mw_cells(
    positions: ArrayLike, speeds: ArrayLike, domain: Iterable[float] | None = None
) -> list[CellBoundary]:
    """Multiplicatively weighted Voronoi cells ``|q - p_i| / v_i <= |q - p_j| / v_j``.

    ``positions`` ``(N, 2)``, ``speeds`` ``(N,)`` positive; see `build_cells`.
    """
    return build_cells(positions, "mw", speeds, domain)


def power_cells(
    positions: ArrayLike, weights: ArrayLike, domain: Iterable[float] | None = None
) -> list[CellBoundary]:
    """Power cells ``|q - p_i|^2 - w_i^2 <= |q - p_j|^2 - w_j^2`` (convex polygons)."""
    return build_cells(positions, "power", weights, domain)


def voronoi_cells(
    positions: ArrayLike, domain: Iterable[float] | None = None
) -> list[CellBoundary]:
    """Standard Voronoi cells (convex polygons)."""
    return build_cells(positions, "voronoi", None, domain)
