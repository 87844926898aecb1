"""A barrier QP in arrays, its own checks, and the exact solve on an active set.

:class:`BarrierProblem` holds ``min 1/2 u^T P u + q^T u`` subject to ``G u <= h`` and
``lb <= u <= ub`` as the solver (:mod:`.solver`) works on it: the residual, the objective and
the duality gap it judges answers by. :func:`polish` solves the equality-constrained QP on an
estimated active set directly.
"""

from __future__ import annotations

import copy
import math

import numpy as np
import qpsolvers
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: Polishing solves its reduced system densely (Cholesky) up to this many active rows.
DENSE_POLISH_ROWS = 300


def constraint_residual(problem: qpsolvers.Problem, x: np.ndarray | None) -> float:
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


def _as_csc(matrix: object) -> sp.csc_matrix:
    """``matrix`` as float64 CSC, without a copy when it already is one."""
    if sp.isspmatrix_csc(matrix) and matrix.dtype == np.float64:
        return matrix
    return sp.csc_matrix(matrix, dtype=np.float64)


class BarrierProblem:
    """A barrier QP in the arrays the fast preset works on, with its checks.

    Parameters
    ----------
    problem : qpsolvers.Problem
        With ``P`` positive definite, inequalities ``G u <= h`` and optional bounds; no
        equality constraints.
    """

    def __init__(self, problem: qpsolvers.Problem) -> None:
        if problem.A is not None:
            raise ValueError("problem must not have equality constraints (A, b)")
        self.P = _as_csc(problem.P)
        self.q = np.asarray(problem.q, dtype=np.float64)
        n = self.q.size
        self.n = n
        if problem.G is None or problem.h is None:
            self.G = sp.csc_matrix((0, n))
            self.h = np.empty(0)
        else:
            self.G = _as_csc(problem.G)
            self.h = np.asarray(problem.h, dtype=np.float64)
        self.m = self.h.size
        self.lb = np.full(n, -np.inf) if problem.lb is None else np.asarray(problem.lb, float)
        self.ub = np.full(n, np.inf) if problem.ub is None else np.asarray(problem.ub, float)
        diagonal = self.P.diagonal()
        self.diagonal = diagonal if self.P.nnz == np.count_nonzero(diagonal) else None
        self._G_rows: sp.csr_matrix | None = None
        self._G_T: sp.csr_matrix | None = None
        self._P_factor: spla.SuperLU | None = None

    @property
    def G_rows(self) -> sp.csr_matrix:
        """``G`` by rows (CSR), for polishing and working sets."""
        if self._G_rows is None:
            self._G_rows = sp.csr_matrix(self.G)
        return self._G_rows

    @property
    def G_T(self) -> sp.csr_matrix:
        """``G^T``."""
        if self._G_T is None:
            self._G_T = self.G.T
        return self._G_T

    def unconstrained_minimiser(self) -> np.ndarray:
        """``-P^{-1} q``: the nominal input itself for a barrier QP."""
        if self.diagonal is not None:
            return -self.q / self.diagonal
        return np.asarray(spla.spsolve(self.P, -self.q), dtype=np.float64)

    def restricted(self, rows: np.ndarray) -> BarrierProblem:
        """The same QP with only the rows ``rows`` of ``G`` (a relaxation)."""
        sub = copy.copy(self)
        sub._G_rows = self.G_rows[rows]
        sub._G_T = None
        sub.G = sp.csc_matrix(sub._G_rows)
        sub.h = self.h[rows]
        sub.m = rows.size
        return sub

    def slack_ratio(self, x: np.ndarray) -> np.ndarray:
        """Slack of every row at ``x`` over the most its left side can change in the box.

        ``(h - G x) / (|G| max(|lb|, |ub|))``, shape ``(m,)``: a row well above 0 cannot
        become active unless the answer moves by that fraction of the box. Unbounded
        components count with the largest component of ``x`` or of the nominal input (a
        scale for the working-set heuristic only: without a box no row is ever certain).
        """
        box = np.maximum(np.abs(self.lb), np.abs(self.ub))
        if not np.all(np.isfinite(box)):
            scale = max(
                float(np.max(np.abs(x), initial=0.0)),
                float(np.max(np.abs(self.unconstrained_minimiser()), initial=0.0)),
            )
            box = np.where(np.isfinite(box), box, scale)
        reach = abs(self.G_rows) @ box
        with np.errstate(invalid="ignore", divide="ignore"):
            ratio = (self.h - self.G_rows @ x) / reach
        return np.where(np.isfinite(reach), ratio, -np.inf)

    def osqp_data(self) -> tuple[sp.csc_matrix, np.ndarray, np.ndarray]:
        """``A = [G; I]``, ``l`` and ``u`` in OSQP's form ``l <= A u <= u``."""
        G = self.G
        if not G.has_canonical_format:
            G = G.copy()
            G.sum_duplicates()
        # Column j of A is column j of G followed by the identity's entry in row m + j.
        indptr = G.indptr + np.arange(self.n + 1, dtype=G.indptr.dtype)
        last = indptr[1:] - 1
        from_G = np.ones(G.nnz + self.n, dtype=bool)
        from_G[last] = False
        indices = np.empty(G.nnz + self.n, dtype=G.indices.dtype)
        indices[from_G] = G.indices
        indices[last] = self.m + np.arange(self.n)
        data = np.empty(G.nnz + self.n)
        data[from_G] = G.data
        data[last] = 1.0
        A = sp.csc_matrix((data, indices, indptr), shape=(self.m + self.n, self.n))
        lower = np.concatenate((np.full(self.m, -np.inf), self.lb))
        upper = np.concatenate((self.h, self.ub))
        return A, lower, upper

    def clip(self, x: np.ndarray) -> np.ndarray:
        """``x`` clipped to the bounds (a new array)."""
        return np.minimum(np.maximum(x, self.lb), self.ub)

    def residual(self, x: np.ndarray) -> float:
        """:func:`constraint_residual` of this problem at ``x``."""
        if not np.all(np.isfinite(x)):
            return math.inf
        worst = float(np.max(self.G @ x - self.h)) if self.m else 0.0
        bounds = max(float(np.max(self.lb - x)), float(np.max(x - self.ub)), 0.0)
        return max(worst, bounds)

    def objective(self, x: np.ndarray) -> float:
        """``1/2 x^T P x + q^T x``."""
        Px = self.diagonal * x if self.diagonal is not None else self.P @ x
        return float(0.5 * x @ Px + self.q @ x)

    def dual_value(self, y: np.ndarray) -> float:
        """The Lagrange dual function at ``y`` (rows of ``G`` then bounds): a lower bound.

        The rows' multipliers are clipped to be non-negative. With a diagonal ``P`` the bounds
        stay in the inner minimisation (closed form per component) and their multipliers are
        ignored; otherwise the bounds are dualised too.
        """
        y_rows = np.maximum(y[: self.m], 0.0)
        c = self.q + self.G_T @ y_rows
        if self.diagonal is not None:
            u = np.minimum(np.maximum(-c / self.diagonal, self.lb), self.ub)
            return float(np.sum(0.5 * self.diagonal * u * u + c * u) - self.h @ y_rows)
        y_box = y[self.m :].copy()
        # An infinite bound cannot carry a multiplier.
        y_box[(y_box > 0.0) & ~np.isfinite(self.ub)] = 0.0
        y_box[(y_box < 0.0) & ~np.isfinite(self.lb)] = 0.0
        c = c + y_box
        if self._P_factor is None:
            self._P_factor = spla.splu(self.P)
        w = self._P_factor.solve(c)
        upper = np.where(y_box > 0.0, self.ub, 0.0)
        lower = np.where(y_box < 0.0, self.lb, 0.0)
        return float(
            -0.5 * c @ w
            - self.h @ y_rows
            - upper @ np.maximum(y_box, 0.0)
            + lower @ np.maximum(-y_box, 0.0)
        )

    def gap(self, x: np.ndarray, y: np.ndarray) -> float:
        """Duality gap ``f(x) - g(y)`` (module docstring)."""
        return self.objective(x) - self.dual_value(y)

    def active_set(self, y: np.ndarray) -> np.ndarray:
        """Rows and bounds whose multiplier is clearly non-zero, boolean ``(m + n,)``.

        ADMM multipliers of inactive rows are exactly 0 or at rounding level; the threshold
        is relative to the largest multiplier.
        """
        threshold = 1e-9 * max(1.0, float(np.max(np.abs(y), initial=0.0)))
        return np.concatenate((y[: self.m] > threshold, np.abs(y[self.m :]) > threshold))


def _dense_rows(matrix: sp.csr_matrix, rows: np.ndarray) -> np.ndarray:
    """``matrix[rows].toarray()`` for a canonical CSR matrix, without scipy's indexing."""
    starts = matrix.indptr[rows]
    counts = matrix.indptr[rows + 1] - starts
    # Positions in matrix.data of the selected rows' entries, row after row.
    offsets = np.repeat(starts - np.cumsum(counts) + counts, counts) + np.arange(counts.sum())
    dense = np.zeros((rows.size, matrix.shape[1]))
    dense[np.repeat(np.arange(rows.size), counts), matrix.indices[offsets]] = matrix.data[offsets]
    return dense


def polish(
    barrier: BarrierProblem, y: np.ndarray, active: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray] | None:
    """Solve the QP with the active rows as equalities and the active bounds fixed.

    Parameters
    ----------
    barrier : BarrierProblem
    y : numpy.ndarray, shape (m + n,)
        Multipliers whose signs give the active set (:meth:`BarrierProblem.active_set`).
    active : numpy.ndarray of bool, shape (m + n,), optional
        The active set, when already computed.

    Returns
    -------
    (x, y) or None
        The candidate and its multipliers, ``None`` when the reduced system is singular or
        has more active rows than free variables (then no unique multipliers exist: the
        degenerate active sets of packed crowds). The candidate is NOT checked here: the
        caller accepts it only if its residual and its duality gap pass, which certifies it
        as the minimiser (a KKT point).
    """
    m, n = barrier.m, barrier.n
    if active is None:
        active = barrier.active_set(y)
    rows = np.flatnonzero(active[:m])
    at_bound = active[m:]
    free = ~at_bound
    n_free = int(np.count_nonzero(free))
    if rows.size == 0 or rows.size > n_free:
        return None
    x = np.zeros(n)
    x[at_bound] = np.where(y[m:][at_bound] > 0.0, barrier.ub[at_bound], barrier.lb[at_bound])
    if not np.all(np.isfinite(x[at_bound])):
        return None
    dense = rows.size <= DENSE_POLISH_ROWS
    G_active: np.ndarray | sp.csr_matrix
    if dense:
        G_active = _dense_rows(barrier.G_rows, rows)
    else:
        G_active = barrier.G_rows[rows]
    # Right side of the rows once the fixed components are moved over.
    rhs_rows = barrier.h[rows] - G_active @ x
    try:
        if barrier.diagonal is not None:
            # P diagonal: x_F = -(q_F + G_F^T lam) / d_F, so the rows give a system in lam
            # alone, S lam = -G_F D^-1 q_F - rhs with S = G_F D^-1 G_F^T (positive definite
            # exactly when the active rows are independent).
            inverse = np.where(free, 1.0 / barrier.diagonal, 0.0)
            if dense:
                scaled = G_active * inverse
                right = -(scaled @ barrier.q) - rhs_rows
                factor = sla.cho_factor(scaled @ G_active.T, check_finite=False)
                lam = sla.cho_solve(factor, right, check_finite=False)
            else:
                scaled = G_active.multiply(inverse).tocsr()
                right = -(scaled @ barrier.q) - rhs_rows
                lam = spla.splu(sp.csc_matrix(scaled @ G_active.T)).solve(right)
            x[free] = -(inverse * (barrier.q + G_active.T @ lam))[free]
        else:
            G_free = sp.csc_matrix(G_active)[:, free]
            P_free = barrier.P[free][:, free]
            P_bound = barrier.P[free][:, at_bound]
            kkt = sp.bmat([[P_free, G_free.T], [G_free, None]], format="csc")
            rhs = np.concatenate((-barrier.q[free] - P_bound @ x[at_bound], rhs_rows))
            solution = spla.splu(kkt).solve(rhs)
            x[free] = solution[:n_free]
            lam = solution[n_free:]
    except (RuntimeError, np.linalg.LinAlgError):  # singular (SuperLU) or not definite
        return None
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(lam))):
        return None
    y_polished = np.zeros(m + n)
    y_polished[rows] = lam
    stationarity = barrier.P @ x + barrier.q + G_active.T @ lam
    y_polished[m:][at_bound] = -stationarity[at_bound]
    return x, y_polished
