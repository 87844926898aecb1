"""Single-integrator barrier QP: built sparse with array operations, solved apart (:mod:`.solver`).

Decision vector
    ``u = [u_0x, u_0y, u_1x, u_1y, ...]``: the columns of a ``(2, N)`` velocity array in turn,
    so ``u.reshape((2, N), order="F")`` recovers the array.

QP (the reference's, plus a box)
    minimise ``||u - u_nom||^2`` (``P = 2I``, ``q = -2 u_nom``) subject to

    * for each kept pair ``i < j``, with ``d = x_i - x_j`` and ``h_ij = ||d||^2 - r^2``:
      ``-2 d^T (u_i - u_j) <= gamma h_ij^3``;
    * for each robot and wall, when a boundary ``[xmin, xmax, ymin, ymax]`` is given:
      ``u_y <= 0.4 gamma (ymax - r/2 - y)^3``, ``-u_y <= 0.4 gamma (y - ymin - r/2)^3``, and
      likewise in x;
    * the box ``|u_ik| <= m`` on every component (``m`` the magnitude limit). From a safe start
      ``u = 0`` satisfies every constraint, so the box bounds the QP without making it
      infeasible.

Row keys
    :func:`build_si_barrier_qp_with_keys` also names each row: pair ``(i, j)`` is
    ``i N + j`` and wall ``w`` (0..3: +y, -y, +x, -x) of robot ``i`` is ``N^2 + 4 i + w``, so a
    certificate can carry the multipliers of its last answer over to the next QP (warm start,
    :mod:`.solver`).

Pruning (why dropping pairs cannot change the answer)
    Over the box each component of ``u_i - u_j`` lies in ``[-2m, 2m]``, so the left side of a
    pair constraint is at most ``4 m ||d||_1 <= 4 sqrt(2) m ||d||`` (that is
    ``2 ||d|| * 2 sqrt(2) m``). A pair with ``gamma h^3 >= 4 m ||d||_1`` holds for every input
    in the box: it can never be active, and dropping it leaves the feasible set, hence the
    unique minimiser, unchanged. ``g(s) = gamma (s^2 - r^2)^3 - 4 sqrt(2) m s`` is convex on
    ``[r, inf)`` and negative at ``s = r``, so it has exactly one root ``s* > r`` (found once
    per certificate by :func:`pair_cutoff_distance`); every pair farther apart than ``s*`` is
    redundant. A KD-tree query at ``s*`` finds the candidates and the exact ``||d||_1`` test
    drops more. Walls are pruned the same way (``0.4 gamma e^3 >= m``). Both tests use ``m``
    inflated by :data:`BOX_MARGIN` so that constraints on the edge of redundancy are kept.
"""

from __future__ import annotations

import math

import numpy as np
import qpsolvers
import scipy.sparse as sp
from scipy.optimize import brentq
from scipy.spatial import cKDTree

from robotarium_sim.barriers.solver import (
    OSQP_RETRY_SETTINGS,
    OSQP_SETTINGS,
    RESIDUAL_TOLERANCE,
    QPResult,
    constraint_residual,
    solve_barrier_qp,
)

__all__ = [
    "BOX_MARGIN",
    "OSQP_RETRY_SETTINGS",
    "OSQP_SETTINGS",
    "RESIDUAL_TOLERANCE",
    "WALL_GAIN_FRACTION",
    "QPResult",
    "all_pairs",
    "build_si_barrier_qp",
    "build_si_barrier_qp_with_keys",
    "candidate_pairs",
    "constraint_residual",
    "inequality_matrix",
    "pair_cutoff_distance",
    "pair_keys",
    "scale_to_magnitude",
    "si_pair_cutoff",
    "solve_barrier_qp",
    "start_violation",
    "wall_keys",
]

#: Relative inflation of the box in the redundancy tests: a constraint is dropped only if it
#: holds for inputs up to ``(1 + BOX_MARGIN)`` times the box, so the solver's own tolerance on
#: the box can never make a dropped constraint bind.
BOX_MARGIN = 1e-3

#: Wall constraints use this fraction of the barrier gain (the reference's choice).
WALL_GAIN_FRACTION = 0.4


def pair_cutoff_distance(barrier_gain: float, safety_radius: float, rate: float) -> float:
    """Distance beyond which a pair constraint holds for every input in the box.

    Solves ``barrier_gain (s^2 - r^2)^3 = rate * s`` for the single root ``s > r``, where
    ``rate * ||d||`` bounds the left side of the pair constraint over the box.

    Parameters
    ----------
    barrier_gain, safety_radius, rate : float
        Positive.

    Returns
    -------
    float
        The cutoff distance, greater than ``safety_radius``.
    """
    r = safety_radius

    def gap(s: float) -> float:
        return barrier_gain * (s * s - r * r) ** 3 - rate * s

    high = 2.0 * r
    while gap(high) <= 0.0:  # a handful of doublings at most
        high *= 2.0
    return float(brentq(gap, r, high, xtol=1e-12, rtol=1e-12))


def si_pair_cutoff(barrier_gain: float, safety_radius: float, magnitude_limit: float) -> float:
    """:func:`pair_cutoff_distance` for the single-integrator QP (``rate = 4 sqrt(2) m``)."""
    rate = 4.0 * math.sqrt(2.0) * magnitude_limit * (1.0 + BOX_MARGIN)
    return pair_cutoff_distance(barrier_gain, safety_radius, rate)


def all_pairs(n: int) -> np.ndarray:
    """All pairs ``i < j`` of ``n`` robots, shape ``(n (n - 1) / 2, 2)``."""
    return np.column_stack(np.triu_indices(n, 1)).astype(np.intp)


def candidate_pairs(points: np.ndarray, cutoff: float) -> np.ndarray:
    """Pairs ``i < j`` of points no farther apart than ``cutoff``, shape ``(K, 2)``, sorted.

    Parameters
    ----------
    points : numpy.ndarray, shape (2, N)
    cutoff : float
    """
    if points.shape[1] < 2:
        return np.empty((0, 2), dtype=np.intp)
    pairs = cKDTree(points.T).query_pairs(cutoff, output_type="ndarray").astype(np.intp)
    if pairs.size == 0:
        return np.empty((0, 2), dtype=np.intp)
    return pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))]


def scale_to_magnitude(velocities: np.ndarray, limit: float) -> np.ndarray:
    """Scale each column down to norm ``limit`` if it is longer (a new array).

    Parameters
    ----------
    velocities : numpy.ndarray, shape (2, N)
    limit : float
    """
    norms = np.hypot(velocities[0], velocities[1])
    factors = np.minimum(1.0, limit / np.maximum(norms, np.finfo(float).tiny))
    return velocities * factors


def start_violation(
    points: np.ndarray, safety_radius: float, boundary: np.ndarray | None = None
) -> str | None:
    """Describe why a start is outside the safe set, or return ``None`` if it is inside.

    Unsafe: two points closer than ``safety_radius`` (``h < 0``), or a point outside the
    boundary rectangle.

    Parameters
    ----------
    points : numpy.ndarray, shape (2, N)
    safety_radius : float
    boundary : numpy.ndarray, shape (4,), optional
        ``[xmin, xmax, ymin, ymax]``.
    """
    n = points.shape[1]
    if n >= 2:
        close = candidate_pairs(points, safety_radius)
        if close.size:
            d = points[:, close[:, 0]] - points[:, close[:, 1]]
            gaps = np.hypot(d[0], d[1])
            inside = gaps < safety_radius
            if np.any(inside):
                k = int(np.argmin(gaps))
                i, j = close[k]
                return (
                    f"{int(np.count_nonzero(inside))} pair(s) closer than the safety radius "
                    f"{safety_radius:.4g} m (robots {i} and {j} at {gaps[k]:.4g} m)"
                )
    if boundary is not None and n:
        xmin, xmax, ymin, ymax = boundary
        out = (points[0] < xmin) | (points[0] > xmax) | (points[1] < ymin) | (points[1] > ymax)
        if np.any(out):
            k = int(np.flatnonzero(out)[0])
            return (
                f"{int(np.count_nonzero(out))} robot(s) outside the boundary "
                f"[{xmin:g}, {xmax:g}] x [{ymin:g}, {ymax:g}] (robot {k} at "
                f"({points[0, k]:.4g}, {points[1, k]:.4g}))"
            )
    return None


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


def build_si_barrier_qp(
    u_nominal: np.ndarray,
    x: np.ndarray,
    *,
    barrier_gain: float,
    safety_radius: float,
    magnitude_limit: float,
    boundary: np.ndarray | None = None,
    prune: bool = True,
    cutoff: float | None = None,
) -> qpsolvers.Problem:
    """Build the single-integrator barrier QP (see the module docstring for its form).

    Parameters
    ----------
    u_nominal : numpy.ndarray, shape (2, N)
        Nominal velocities, used as given (the certificate scales them to the magnitude
        limit first).
    x : numpy.ndarray, shape (2, N)
        Positions of the certified points.
    barrier_gain, safety_radius, magnitude_limit : float
        ``gamma``, ``r`` and the box half-width ``m``.
    boundary : numpy.ndarray, shape (4,), optional
        ``[xmin, xmax, ymin, ymax]``; no wall constraints when omitted.
    prune : bool
        Keep only constraints that can be active over the box (default). ``False`` keeps
        every pair and every wall: the reference's QP plus the box.
    cutoff : float, optional
        Precomputed :func:`si_pair_cutoff` (certificates compute it once).

    Returns
    -------
    qpsolvers.Problem
        ``P`` (2N x 2N) and ``G`` (K x 2N) sparse CSC, ``q``, ``h``, ``lb``, ``ub``; ``G`` and
        ``h`` are ``None`` when no constraint is kept.
    """
    return build_si_barrier_qp_with_keys(
        u_nominal,
        x,
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        magnitude_limit=magnitude_limit,
        boundary=boundary,
        prune=prune,
        cutoff=cutoff,
    )[0]


def build_si_barrier_qp_with_keys(
    u_nominal: np.ndarray,
    x: np.ndarray,
    *,
    barrier_gain: float,
    safety_radius: float,
    magnitude_limit: float,
    boundary: np.ndarray | None = None,
    prune: bool = True,
    cutoff: float | None = None,
) -> tuple[qpsolvers.Problem, np.ndarray]:
    """:func:`build_si_barrier_qp` plus the identity of each row of ``G``.

    Returns
    -------
    problem : qpsolvers.Problem
    keys : numpy.ndarray of int64, shape (K,)
        :func:`pair_keys` for pair rows, then :func:`wall_keys` for wall rows: the same pair
        or wall has the same key from call to call, which lets a warm start carry its
        multiplier over.
    """
    n = x.shape[1]
    m_test = magnitude_limit * (1.0 + BOX_MARGIN)
    r2 = safety_radius * safety_radius

    if prune:
        if cutoff is None:
            cutoff = si_pair_cutoff(barrier_gain, safety_radius, magnitude_limit)
        pairs = candidate_pairs(x, cutoff)
    else:
        pairs = all_pairs(n)
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[:, i] - x[:, j]
    pair_rhs = barrier_gain * (d[0] * d[0] + d[1] * d[1] - r2) ** 3
    if prune:
        keep = pair_rhs < 4.0 * m_test * (np.abs(d[0]) + np.abs(d[1]))
        i, j, d, pair_rhs = i[keep], j[keep], d[:, keep], pair_rhs[keep]
    k = i.size

    # Row p: -2 d^T u_i + 2 d^T u_j <= gamma h^3.
    rows = [np.repeat(np.arange(k), 4)]
    cols = [np.column_stack((2 * i, 2 * i + 1, 2 * j, 2 * j + 1)).ravel()]
    vals = [np.column_stack((-2.0 * d[0], -2.0 * d[1], 2.0 * d[0], 2.0 * d[1])).ravel()]
    rhs = [pair_rhs]
    keys = [pair_keys(i, j, n)]

    if boundary is not None and n:
        xmin, xmax, ymin, ymax = boundary
        half = 0.5 * safety_radius
        robots = np.arange(n)
        # Walls in the order +y, -y, +x, -x: component index, sign, distance to the wall.
        component = np.concatenate((2 * robots + 1, 2 * robots + 1, 2 * robots, 2 * robots))
        sign = np.repeat([1.0, -1.0, 1.0, -1.0], n)
        wall_key = wall_keys(np.tile(robots, 4), np.repeat(np.arange(4), n), n)
        margin = np.concatenate(
            (ymax - half - x[1], x[1] - ymin - half, xmax - half - x[0], x[0] - xmin - half)
        )
        wall_rhs = WALL_GAIN_FRACTION * barrier_gain * margin**3
        if prune:
            keep_wall = wall_rhs < m_test
            component, sign = component[keep_wall], sign[keep_wall]
            wall_rhs, wall_key = wall_rhs[keep_wall], wall_key[keep_wall]
        rows.append(k + np.arange(wall_rhs.size))
        cols.append(component)
        vals.append(sign)
        rhs.append(wall_rhs)
        keys.append(wall_key)

    h = np.concatenate(rhs)
    n_var = 2 * n
    if h.size:
        G = inequality_matrix(
            np.concatenate(rows), np.concatenate(cols), np.concatenate(vals), (h.size, n_var)
        )
        h_vec: np.ndarray | None = h
    else:
        G, h_vec = None, None
    P = sp.identity(n_var, format="csc", dtype=np.float64) * 2.0
    q = -2.0 * u_nominal.reshape(n_var, order="F")
    bound = np.full(n_var, magnitude_limit)
    problem = qpsolvers.Problem(P, q, G, h_vec, lb=-bound, ub=bound)
    return problem, np.concatenate(keys)
