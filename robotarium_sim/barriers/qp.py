"""Single-integrator barrier QP: built sparse with array operations, solved apart with OSQP.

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
import warnings
from dataclasses import dataclass

import numpy as np
import qpsolvers
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.optimize import brentq
from scipy.spatial import cKDTree

#: Relative inflation of the box in the redundancy tests: a constraint is dropped only if it
#: holds for inputs up to ``(1 + BOX_MARGIN)`` times the box, so the solver's own tolerance on
#: the box can never make a dropped constraint bind.
BOX_MARGIN = 1e-3

#: Wall constraints use this fraction of the barrier gain (the reference's choice).
WALL_GAIN_FRACTION = 0.4

#: Default bound on every kept constraint's violation after solving.
RESIDUAL_TOLERANCE = 1e-6

#: OSQP settings of the first attempt. Tight tolerances plus polishing give residuals far
#: below :data:`RESIDUAL_TOLERANCE` (the residual is checked anyway). A larger initial ``rho``
#: than OSQP's 0.1 suits these QPs, whose constraints are mostly near-active in crowds
#: (measured: 2-3 times fewer iterations on packed configurations, no loss elsewhere).
OSQP_SETTINGS: dict[str, float | int | bool] = {
    "eps_abs": 1e-7,
    "eps_rel": 1e-7,
    "eps_prim_inf": 1e-9,
    "eps_dual_inf": 1e-9,
    "rho": 3.0,
    "polishing": True,
    "polish_refine_iter": 5,
    # Iteration caps (not time limits, so runs stay reproducible) bound the worst case: about
    # 0.1 ms an iteration at 200 robots in a packed crowd, where up to ~10,000 were seen.
    "max_iter": 15_000,
}

#: Settings of the one retry when the first attempt fails or its residual is too large.
OSQP_RETRY_SETTINGS: dict[str, float | int | bool] = {
    **OSQP_SETTINGS,
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "rho": 10.0,
    "max_iter": 40_000,
    "polish_refine_iter": 20,
}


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

    if boundary is not None and n:
        xmin, xmax, ymin, ymax = boundary
        half = 0.5 * safety_radius
        robots = np.arange(n)
        # Walls in the order +y, -y, +x, -x: component index, sign, distance to the wall.
        component = np.concatenate((2 * robots + 1, 2 * robots + 1, 2 * robots, 2 * robots))
        sign = np.repeat([1.0, -1.0, 1.0, -1.0], n)
        margin = np.concatenate(
            (ymax - half - x[1], x[1] - ymin - half, xmax - half - x[0], x[0] - xmin - half)
        )
        wall_rhs = WALL_GAIN_FRACTION * barrier_gain * margin**3
        if prune:
            keep_wall = wall_rhs < m_test
            component, sign, wall_rhs = component[keep_wall], sign[keep_wall], wall_rhs[keep_wall]
        rows.append(k + np.arange(wall_rhs.size))
        cols.append(component)
        vals.append(sign)
        rhs.append(wall_rhs)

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
    return qpsolvers.Problem(P, q, G, h_vec, lb=-bound, ub=bound)


@dataclass(frozen=True)
class QPResult:
    """Outcome of :func:`solve_barrier_qp`.

    Attributes
    ----------
    x : numpy.ndarray or None, shape (n,)
        The solution, ``None`` when the solver returned none.
    ok : bool
        Solver reported success and ``residual <= tolerance``.
    residual : float
        Largest violation of a kept constraint or bound at ``x`` (``inf`` without ``x``).
    status : str
        Solver status of the attempt returned; ``"nominal feasible"`` when the nominal input
        satisfied every constraint and ``"box only"`` when only bounds were left (both solved
        in closed form).
    attempts : int
        Solver runs: 0 (closed form), 1, or 2 after a retry with tighter settings.
    """

    x: np.ndarray | None
    ok: bool
    residual: float
    status: str
    attempts: int


def constraint_residual(problem: qpsolvers.Problem, x: np.ndarray) -> float:
    """Largest violation of ``G x <= h``, ``lb <= x <= ub`` at ``x`` (0 when all hold)."""
    if x is None or not np.all(np.isfinite(x)):
        return math.inf
    worst = 0.0
    if problem.G is not None and problem.h is not None and problem.h.size:
        worst = max(worst, float(np.max(problem.G @ x - problem.h)))
    if problem.lb is not None:
        worst = max(worst, float(np.max(problem.lb - x, initial=0.0)))
    if problem.ub is not None:
        worst = max(worst, float(np.max(x - problem.ub, initial=0.0)))
    return worst


def _unconstrained_minimiser(problem: qpsolvers.Problem) -> np.ndarray:
    """``-P^{-1} q``: the nominal input itself for a barrier QP."""
    P = sp.csc_matrix(problem.P)
    diagonal = P.diagonal()
    if P.nnz == np.count_nonzero(diagonal):
        return -problem.q / diagonal
    return np.asarray(spla.spsolve(P, -problem.q), dtype=np.float64)


def _box_only_solution(problem: qpsolvers.Problem) -> np.ndarray | None:
    """Closed-form minimiser when there is no ``G`` and ``P`` is diagonal, else ``None``."""
    if problem.G is not None or problem.A is not None:
        return None
    P = sp.csc_matrix(problem.P)
    diagonal = P.diagonal()
    if P.nnz != np.count_nonzero(diagonal):
        return None
    x = -problem.q / diagonal
    if problem.lb is not None:
        x = np.maximum(x, problem.lb)
    if problem.ub is not None:
        x = np.minimum(x, problem.ub)
    return x


def _run_osqp(
    problem: qpsolvers.Problem, settings: dict[str, float | int | bool], initvals: np.ndarray | None
) -> tuple[np.ndarray | None, bool, str]:
    with warnings.catch_warnings():
        # qpsolvers warns on every unsuccessful status; the certificate reports failures itself.
        warnings.simplefilter("ignore")
        solution = qpsolvers.solve_problem(
            problem, solver="osqp", initvals=initvals, raise_error=False, **settings
        )
    info = solution.extras.get("info") if solution.extras else None
    status = str(getattr(info, "status", "unknown"))
    x = None if solution.x is None else np.asarray(solution.x, dtype=np.float64)
    return x, bool(solution.found), status


def solve_barrier_qp(
    problem: qpsolvers.Problem,
    *,
    tolerance: float = RESIDUAL_TOLERANCE,
    initvals: np.ndarray | None = None,
    **osqp_settings: float | int | bool,
) -> QPResult:
    """Solve a barrier QP with OSQP and verify the answer.

    The first attempt uses :data:`OSQP_SETTINGS` (updated by ``osqp_settings``); when the
    solver fails or the residual exceeds ``tolerance`` the QP is solved once more with
    :data:`OSQP_RETRY_SETTINGS`. Global solver state is never touched.

    Parameters
    ----------
    problem : qpsolvers.Problem
    tolerance : float
        Largest acceptable violation of any kept constraint or bound.
    initvals : numpy.ndarray, shape (n,), optional
        Primal warm start.
    **osqp_settings
        Overrides of the first attempt's OSQP settings.

    Returns
    -------
    QPResult
    """
    # When the nominal input already satisfies every constraint it is the minimiser: return
    # it exactly, without the solver (OSQP 1.x also prints an unconditional "Polishing not
    # needed" line to stdout on such problems, osqp/osqp#785).
    x = _unconstrained_minimiser(problem)
    if constraint_residual(problem, x) <= 0.0:
        return QPResult(x, True, 0.0, "nominal feasible", 0)
    x = _box_only_solution(problem)
    if x is not None:
        residual = constraint_residual(problem, x)
        return QPResult(x, residual <= tolerance, residual, "box only", 0)

    attempts = 0
    result = QPResult(None, False, math.inf, "not run", 0)
    for settings in ({**OSQP_SETTINGS, **osqp_settings}, OSQP_RETRY_SETTINGS):
        attempts += 1
        x, found, status = _run_osqp(problem, settings, initvals)
        residual = constraint_residual(problem, x) if x is not None else math.inf
        result = QPResult(x, found and residual <= tolerance, residual, status, attempts)
        if result.ok or "infeasible" in status:
            break
    return result
