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
    * optionally (``box=True``, the default of this builder) the box ``|u_ik| <= m`` on every
      component (``m`` the magnitude limit). From a safe start ``u = 0`` satisfies every
      constraint, so the box bounds the QP without making it infeasible. The classic rps
      certificates have no box (they scale the nominal input instead); the V2 ones bound each
      robot's velocity by an octagon (``octagon``): its four axis faces become the bounds
      ``lb``/``ub`` and its four diagonal faces ``+-(u_x +- u_y) / sqrt(2) <= o_k`` rows;
    * optionally (``unsafe_barrier_gain``) the pairs with ``h_ij < 0`` use another gain (the
      classic ``..._barrier_certificate2`` names).

Row keys
    :func:`build_si_barrier_qp_with_keys` also names each row: pair ``(i, j)`` is
    ``i N + j``, wall ``w`` (0..3: +y, -y, +x, -x) of robot ``i`` is ``N^2 + 4 i + w`` and
    diagonal octagon face ``f`` (0..3) of robot ``i`` is ``N^2 + 4 N + 4 i + f``, so a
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
    Without a box the tests use ``prune_speed`` instead of ``m``: the dropped rows then hold
    for every answer with no component above it, which the caller must check (the QP kept is
    a relaxation; its minimiser is the full QP's when it satisfies the dropped rows, see
    :class:`~robotarium_sim.barriers.certificate.SingleIntegratorBarrierCertificate`).
"""

from __future__ import annotations

import math

import numpy as np
import qpsolvers
import scipy.sparse as sp
from scipy.optimize import brentq
from scipy.spatial import cKDTree

from robotarium_sim.barriers.qp_rows import (
    RowBlock,
    octagon_keys,
    pair_keys,
    point_pairs,
    stack_rows,
    wall_keys,
)
from robotarium_sim.barriers.qp_rows import inequality_matrix as inequality_matrix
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
    "OCTAGON_NORMALS",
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
    "octagon_keys",
    "pair_cutoff_distance",
    "pair_keys",
    "scale_to_magnitude",
    "si_pair_cutoff",
    "si_row_count",
    "solve_barrier_qp",
    "start_violation",
    "v2_octagon",
    "wall_keys",
]

#: Relative inflation of the box in the redundancy tests: a constraint is dropped only if it
#: holds for inputs up to ``(1 + BOX_MARGIN)`` times the box, so the solver's own tolerance on
#: the box can never make a dropped constraint bind.
BOX_MARGIN = 1e-3

#: Wall constraints use this fraction of the barrier gain (the reference's choice).
WALL_GAIN_FRACTION = 0.4

#: Outward normals of the faces of a speed octagon, shape ``(8, 2)``, in the V2 reference's
#: order: +x, +x+y, +y, -x+y, -x, -x-y, -y, +x-y (every 45 degrees from +x).
_S = 1.0 / math.sqrt(2.0)
OCTAGON_NORMALS = np.array(
    [[1.0, 0.0], [_S, _S], [0.0, 1.0], [-_S, _S], [-1.0, 0.0], [-_S, -_S], [0.0, -1.0], [_S, -_S]]
)


def v2_octagon(magnitude_limit: float, *, full_plus_x: bool = False) -> np.ndarray:
    """Face offsets ``(8,)`` of the V2 reference's speed octagon (``OCTAGON_NORMALS`` order).

    Every face is ``magnitude_limit * cos(pi / 8)`` from the origin (the regular octagon whose
    corners lie on the circle of radius ``magnitude_limit``), except the +x face when
    ``full_plus_x``: V2's ``create_si_barrier_certificate`` puts that one at
    ``magnitude_limit`` (its ``..._with_boundary`` does not).
    """
    offsets = np.full(8, magnitude_limit * math.cos(math.pi / 8))
    if full_plus_x:
        offsets[0] = magnitude_limit
    return offsets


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


def si_row_count(n: int, *, boundary: bool, octagon: bool) -> int:
    """Rows of the unpruned single-integrator QP: pairs, walls, diagonal octagon faces."""
    return n * (n - 1) // 2 + (4 * n if boundary else 0) + (4 * n if octagon else 0)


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
    box: bool = True,
    octagon: np.ndarray | None = None,
    unsafe_barrier_gain: float | None = None,
    prune_speed: float | None = None,
    fixed_points: np.ndarray | None = None,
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
        every pair and every wall: the reference's QP (plus the box when ``box``).
    cutoff : float, optional
        Precomputed :func:`si_pair_cutoff` at the speed the redundancy tests use.
    box : bool
        Bound every component by ``magnitude_limit`` (default). ``False``: no bounds (classic
        rps); ignored when ``octagon`` is given.
    octagon : numpy.ndarray, shape (8,), optional
        Face offsets of a per-robot speed octagon (:data:`OCTAGON_NORMALS` order, e.g.
        :func:`v2_octagon`): the axis faces become the bounds, the diagonal faces rows.
    unsafe_barrier_gain : float, optional
        Gain of the pairs with ``h < 0`` (default: ``barrier_gain`` for every pair).
    prune_speed : float, optional
        The largest answer component the redundancy tests assume: by default the box
        half-width, or the octagon's largest axis offset; without either, ``magnitude_limit``,
        and the caller must check that the answer stays within it.
    fixed_points : numpy.ndarray, shape (2, M), optional
        Static obstacle points: each robot keeps ``-2 (x_i - o_k)^T u_i <= gamma h_ik^3``
        (rows keyed ``N^2 + 8 N + M i + k``); they have no velocity of their own.

    Returns
    -------
    qpsolvers.Problem
        ``P`` (2N x 2N) and ``G`` (K x 2N) sparse CSC, ``q``, ``h``, ``lb``, ``ub``; ``G`` and
        ``h`` are ``None`` when no constraint is kept, ``lb`` and ``ub`` when there is neither
        box nor octagon.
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
        box=box,
        octagon=octagon,
        unsafe_barrier_gain=unsafe_barrier_gain,
        prune_speed=prune_speed,
        fixed_points=fixed_points,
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
    box: bool = True,
    octagon: np.ndarray | None = None,
    unsafe_barrier_gain: float | None = None,
    prune_speed: float | None = None,
    fixed_points: np.ndarray | None = None,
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
    if prune_speed is None:
        prune_speed = (
            float(np.max(np.abs(octagon[::2]))) if octagon is not None else magnitude_limit
        )
    m_test = prune_speed * (1.0 + BOX_MARGIN)
    if prune and cutoff is None:
        cutoff = si_pair_cutoff(barrier_gain, safety_radius, prune_speed)
    blocks = [
        _si_pair_rows(
            x, barrier_gain, safety_radius, unsafe_barrier_gain, cutoff if prune else None, m_test
        )
    ]
    if boundary is not None and n:
        blocks.append(_si_wall_rows(x, boundary, barrier_gain, safety_radius, prune, m_test))
    if fixed_points is not None and fixed_points.shape[1] and n:
        blocks.append(
            _si_fixed_rows(x, fixed_points, barrier_gain, safety_radius, prune, cutoff, m_test)
        )
    n_var = 2 * n
    lb: np.ndarray | None = None
    ub: np.ndarray | None = None
    if octagon is not None and n:
        # Axis faces +x, +y, -x, -y as bounds; diagonal faces (odd indices) as rows.
        ub = np.tile([octagon[0], octagon[2]], n)
        lb = -np.tile([octagon[4], octagon[6]], n)
        blocks.append(_octagon_rows(octagon, n))
    elif box:
        ub = np.full(n_var, magnitude_limit)
        lb = -ub
    G, h_vec = stack_rows(blocks, n_var)
    P = sp.identity(n_var, format="csc", dtype=np.float64) * 2.0
    q = -2.0 * u_nominal.reshape(n_var, order="F")
    problem = qpsolvers.Problem(P, q, G, h_vec, lb=lb, ub=ub)
    return problem, np.concatenate([block.keys for block in blocks])


def _si_pair_rows(
    x: np.ndarray,
    barrier_gain: float,
    safety_radius: float,
    unsafe_barrier_gain: float | None,
    cutoff: float | None,
    m_test: float,
) -> RowBlock:
    """Pair rows ``-2 d^T u_i + 2 d^T u_j <= gamma h^3``: the pairs within ``cutoff`` whose
    row can bind over the box of half-width ``m_test`` (all pairs when ``cutoff`` is None)."""
    n = x.shape[1]
    pairs = all_pairs(n) if cutoff is None else candidate_pairs(x, cutoff)
    i, j = pairs[:, 0], pairs[:, 1]
    d = x[:, i] - x[:, j]
    h_pair = d[0] * d[0] + d[1] * d[1] - safety_radius * safety_radius
    gains = (
        barrier_gain
        if unsafe_barrier_gain is None
        else np.where(h_pair >= 0.0, barrier_gain, unsafe_barrier_gain)
    )
    pair_rhs = gains * h_pair**3
    if cutoff is not None:
        keep = pair_rhs < 4.0 * m_test * (np.abs(d[0]) + np.abs(d[1]))
        i, j, d, pair_rhs = i[keep], j[keep], d[:, keep], pair_rhs[keep]
    return RowBlock(
        np.repeat(np.arange(i.size), 4),
        np.column_stack((2 * i, 2 * i + 1, 2 * j, 2 * j + 1)).ravel(),
        np.column_stack((-2.0 * d[0], -2.0 * d[1], 2.0 * d[0], 2.0 * d[1])).ravel(),
        pair_rhs,
        pair_keys(i, j, n),
    )


def _si_wall_rows(
    x: np.ndarray,
    boundary: np.ndarray,
    barrier_gain: float,
    safety_radius: float,
    prune: bool,
    m_test: float,
) -> RowBlock:
    """Wall rows ``+-u <= 0.4 gamma (distance to the wall - r / 2)^3``, walls +y, -y, +x, -x."""
    n = x.shape[1]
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
    return RowBlock(np.arange(wall_rhs.size), component, sign, wall_rhs, wall_key)


def _si_fixed_rows(
    x: np.ndarray,
    fixed_points: np.ndarray,
    barrier_gain: float,
    safety_radius: float,
    prune: bool,
    cutoff: float | None,
    m_test: float,
) -> RowBlock:
    """Rows ``-2 (x_i - o_k)^T u_i <= gamma h_ik^3`` of each robot and static point."""
    n, m_fixed = x.shape[1], fixed_points.shape[1]
    robot, point = point_pairs(x, fixed_points, cutoff if prune else None)
    e = x[:, robot] - fixed_points[:, point]
    fixed_rhs = barrier_gain * (e[0] * e[0] + e[1] * e[1] - safety_radius * safety_radius) ** 3
    if prune:
        # Over the box the left side is at most 2 m ||e||_1 (one robot moves).
        keep_fixed = fixed_rhs < 2.0 * m_test * (np.abs(e[0]) + np.abs(e[1]))
        robot, point, e, fixed_rhs = (
            robot[keep_fixed],
            point[keep_fixed],
            e[:, keep_fixed],
            fixed_rhs[keep_fixed],
        )
    return RowBlock(
        np.repeat(np.arange(robot.size), 2),
        np.column_stack((2 * robot, 2 * robot + 1)).ravel(),
        (-2.0 * e).T.ravel(),
        fixed_rhs,
        np.int64(n) * n + 8 * n + m_fixed * robot.astype(np.int64) + point,
    )


def _octagon_rows(octagon: np.ndarray, n: int) -> RowBlock:
    """The diagonal faces of each robot's speed octagon as rows (the axis faces are bounds)."""
    face = np.repeat(np.arange(4), n)
    robot = np.tile(np.arange(n), 4)
    normals = OCTAGON_NORMALS[1::2]  # (4, 2)
    return RowBlock(
        np.repeat(np.arange(4 * n), 2),
        np.column_stack((2 * robot, 2 * robot + 1)).ravel(),
        normals[face].ravel(),
        np.repeat(octagon[1::2], n),
        octagon_keys(robot, face, n),
    )
