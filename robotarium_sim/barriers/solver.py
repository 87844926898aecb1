"""Solving barrier QPs with OSQP, and checking the answer ourselves.

A barrier QP is ``min f(u) = 1/2 u^T P u + q^T u`` subject to ``G u <= h`` and
``lb <= u <= ub`` (:mod:`.qp` and :mod:`.wheel_qp` build them as :class:`qpsolvers.Problem`).
Safety is the primal constraint; optimality comes second. Every answer is judged by two
numbers computed here from the problem, never by the solver's status:

residual
    the largest violation of ``G u <= h`` and of the bounds: the certificate's safety test
    (:data:`RESIDUAL_TOLERANCE`, 1e-6).
duality gap
    ``f(u) - g(y)``, with ``g`` the Lagrange dual function at the solver's multipliers ``y``
    (clipped to be dual feasible; with a diagonal ``P`` the bounds stay inside ``g``, whose
    minimum over the box has a closed form). ``g(y) <= f(u*)`` for every such ``y``, so an
    answer with gap ``<= GAP_TOLERANCE`` has ``f(u) <= f(u*) + 1e-6``: it is 1e-6-feasible
    and 1e-6-optimal. For a feasible ``u`` the gap also bounds ``lambda_min(P) ||u - u*||^2``
    (``P = 2I`` for the single integrator: within 1e-3 m/s over all robots); an answer that
    uses some of the 1e-6 allowance can be farther from ``u*`` in an ill-conditioned crowd
    (its minimiser moves by hundreds of times a change of ``h``) and may have a negative gap,
    but it is near-optimal for constraints relaxed by at most its residual.

Presets
    ``"fast"`` (default). OSQP is set up directly (``osqp.OSQP``; problems are still built as
    ``qpsolvers.Problem``) because the steps below need its iterates and multipliers between
    chunks of :data:`CHUNK` iterations, which ``qpsolvers.solve_problem`` does not give:

    * the iterate, clipped to the bounds, is accepted as soon as its residual and gap pass,
      whatever OSQP's status ('maximum iterations reached' is the usual one: the chunk cap
      stops it before OSQP's own 1e-9 tolerances are met);
    * before accepting, and whenever the estimated active set survives a chunk unchanged, the
      equality-constrained QP on that active set is solved directly (:func:`polish`); its
      answer is taken when it passes with a gap at rounding level, i.e. it is the exact
      minimiser. OSQP's polishing stays off (it fails on the degenerate active sets of packed
      crowds, and OSQP 1.x prints "Polishing not needed" to stdout);
    * ``rho`` follows 2x OSQP's residual-balancing estimate (:data:`RHO_BIAS`);
    * with at least as many rows as variables, OSQP first sees only the rows that can
      plausibly be active (a working set, :data:`WORKING_SET_SLACK`), grown by any row the
      answer violates; in a packed crowd that is about a third of the rows, and an iteration
      costs half as much;
    * a :class:`WarmStart` (previous answer, multipliers matched to rows by identity, last
      ``rho``) starts the solve; certificates keep one from call to call.

    When the first attempt finds no answer, a cold second attempt on every row with OSQP's own
    adaptive rho follows. The best iterate that satisfied the constraints (lowest gap) is
    returned even if its gap is too large, so a certificate brakes only when no iterate
    satisfied them. Caps are on iterations only, never on time: same inputs (and the same
    warm start), same bits.

    ``"legacy"``: the previous behaviour, kept to measure against: :data:`OSQP_SETTINGS` then
    :data:`OSQP_RETRY_SETTINGS` through ``qpsolvers.solve_problem``, accepted only when OSQP
    reports success and the residual passes. It can brake in packed crowds although the
    residual is tiny, and with OSQP's polishing on it may print to stdout.
"""

from __future__ import annotations

import copy
import math
import warnings
from dataclasses import dataclass

import numpy as np
import osqp
import qpsolvers
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

#: Default bound on every kept constraint's violation after solving.
RESIDUAL_TOLERANCE = 1e-6

#: Default bound on the duality gap of an accepted answer (objective units, (m/s)^2 for the
#: barrier QPs here): ``||u - u*|| <= 1e-3`` m/s over all robots when ``P = 2I``.
GAP_TOLERANCE = 1e-6

#: Iterations between two checks of the fast preset (under 1 ms at 200 robots in a crowd).
CHUNK = 25

#: A polished answer must have a duality gap below this, relative to ``max(1, |f|)``.
POLISH_GAP = 1e-10

#: Polishing solves its reduced system densely (Cholesky) up to this many active rows.
DENSE_POLISH_ROWS = 300

#: Preset names accepted by :func:`solve_barrier_qp`.
PRESETS = ("fast", "legacy")

#: OSQP settings of the legacy preset's first attempt. Tight tolerances plus polishing give
#: residuals far below :data:`RESIDUAL_TOLERANCE` on sparse configurations, but in packed crowds
#: (degenerate active sets) polishing fails and ADMM needs thousands of iterations.
OSQP_SETTINGS: dict[str, float | int | bool] = {
    "eps_abs": 1e-7,
    "eps_rel": 1e-7,
    "eps_prim_inf": 1e-9,
    "eps_dual_inf": 1e-9,
    "rho": 3.0,
    "polishing": True,
    "polish_refine_iter": 5,
    "max_iter": 15_000,
}

#: Settings of the legacy preset's one retry.
OSQP_RETRY_SETTINGS: dict[str, float | int | bool] = {
    **OSQP_SETTINGS,
    "eps_abs": 1e-9,
    "eps_rel": 1e-9,
    "rho": 10.0,
    "max_iter": 40_000,
    "polish_refine_iter": 20,
}

#: OSQP settings of every fast-preset chunk. OSQP checks its own termination once per chunk,
#: which detects infeasibility (its solved test, 1e-9, rarely triggers first) and updates
#: ``info.rho_estimate``. Its polishing stays off: ours replaces it, and OSQP's prints to
#: stdout.
FAST_OSQP_SETTINGS: dict[str, float | int | bool] = {
    "verbose": False,
    "eps_abs": 1e-9,
    "eps_rel": 0.0,
    "eps_prim_inf": 1e-7,
    "eps_dual_inf": 1e-7,
    "alpha": 1.6,
    "sigma": 1e-6,
    "scaling": 10,
    "adaptive_rho": False,
    "polishing": False,
    "warm_starting": True,
    "check_termination": CHUNK,
    "max_iter": CHUNK,
}

#: ``rho`` of a cold first attempt (later calls of a certificate start from the last ``rho``).
RHO_START = 1.0

#: Between chunks ``rho`` is reset to ``RHO_BIAS`` times OSQP's estimate (the value that
#: balances its primal and dual residuals) when it is more than ``RHO_UPDATE_FACTOR`` away.
#: The bias favours the primal residual, which is what certifies safety. Measured with
#: benchmarks/barrier_qp.py: OSQP's own adaptive rho can stall in packed crowds (no feasible
#: iterate in 6,000 iterations), any fixed rho is wrong somewhere (about 20 suits crowds,
#: 0.1-1 sparse configurations), and biases of 2-3 did best on both; each change refactors the
#: KKT matrix.
RHO_BIAS = 2.0
RHO_UPDATE_FACTOR = 2.0
RHO_RANGE = (1e-3, 1e3)


@dataclass(frozen=True)
class FastAttempt:
    """One OSQP run of the fast preset.

    Attributes
    ----------
    max_iter : int
        Iteration cap of the run (a multiple of :data:`CHUNK`).
    warm : bool
        Start from the warm start and its ``rho``; else cold at :data:`RHO_START`.
    biased_rho : bool
        Adapt ``rho`` between chunks with :data:`RHO_BIAS`; else OSQP's own adaptive rho
        (interval one chunk), a differently behaved fallback.
    working_set : bool
        Solve first with the rows that can plausibly be active (:data:`WORKING_SET_SLACK`),
        adding rows the answer violates; else with every row.
    """

    max_iter: int
    warm: bool
    biased_rho: bool
    working_set: bool


#: The fast preset's attempts: warm with the biased rho; then, only when that found no
#: answer, cold with OSQP's balancing adaptive rho.
FAST_ATTEMPTS: tuple[FastAttempt, ...] = (
    FastAttempt(max_iter=2_000, warm=True, biased_rho=True, working_set=True),
    FastAttempt(max_iter=4_000, warm=False, biased_rho=False, working_set=False),
)

#: A working set holds the rows whose :meth:`BarrierProblem.slack_ratio` at the warm start
#: (or at u = 0 cold) is at most this. In closed loop every row active at the new answer had
#: a ratio below 0.02 at the previous one (packed crowd and sparse runs); in a packed crowd
#: the set is about a third of the rows, and each ADMM iteration costs about half as much.
WORKING_SET_SLACK = 0.05

#: Working sets are used only with at least this many rows per variable (below, the saving
#: per iteration does not pay for the bookkeeping).
WORKING_SET_MIN_ROWS = 1.0

#: Rounds of adding violated rows before the working set gives way to every row.
WORKING_SET_ROUNDS = 4

#: A working set with more than this fraction of the rows is not worth it: every row is used.
WORKING_SET_MAX_FRACTION = 0.75


@dataclass(frozen=True)
class WarmStart:
    """A previous answer to start the next solve from.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,)
        Primal solution.
    y : numpy.ndarray, shape (m + n,)
        Multipliers of the ``m`` rows of ``G`` then of the ``n`` bounds (OSQP's convention:
        positive at an upper bound, negative at a lower one).
    keys : numpy.ndarray of int64, shape (m,), optional
        Identity of each row of ``G`` (as from
        :func:`~robotarium_sim.barriers.qp.build_si_barrier_qp_with_keys`). With keys of the
        new problem, multipliers are carried over row by row; without them only ``x`` and the
        bound multipliers are used.
    rho : float, optional
        OSQP's ``rho`` at the end of the previous solve (:data:`RHO_START` when ``None``).
    """

    x: np.ndarray
    y: np.ndarray
    keys: np.ndarray | None = None
    rho: float | None = None


@dataclass(frozen=True)
class QPResult:
    """Outcome of :func:`solve_barrier_qp`.

    Attributes
    ----------
    x : numpy.ndarray or None, shape (n,)
        The solution, ``None`` when the solver returned none.
    ok : bool
        ``residual <= tolerance`` (and, for the legacy preset, the solver reported success).
    residual : float
        Largest violation of a kept constraint or bound at ``x`` (``inf`` without ``x``).
    status : str
        OSQP's status at the end of the attempt returned (for the fast preset usually
        'maximum iterations reached': the chunks are stopped by their cap and judged here);
        ``"nominal feasible"`` or ``"box only"`` when solved in closed form.
    attempts : int
        OSQP runs: 0 (closed form), 1, or 2 after a retry.
    iterations : int
        OSQP iterations over all attempts.
    gap : float
        Duality gap of ``x`` (module docstring); 0 for closed forms, ``nan`` when not
        computed (legacy preset), ``inf`` without ``x``.
    polished : bool
        ``x`` is the solution of the equality-constrained QP on the active set (exact).
    y : numpy.ndarray or None, shape (m + n,)
        Multipliers that go with ``x`` (for a :class:`WarmStart`); ``None`` if unknown.
    rho : float or None
        OSQP's ``rho`` at the end (for a :class:`WarmStart`).
    """

    x: np.ndarray | None
    ok: bool
    residual: float
    status: str
    attempts: int
    iterations: int = 0
    gap: float = math.nan
    polished: bool = False
    y: np.ndarray | None = None
    rho: float | None = None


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
        become active unless the answer moves by that fraction of the box.
        """
        reach = abs(self.G_rows) @ np.maximum(np.abs(self.lb), np.abs(self.ub))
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


@dataclass
class _Candidate:
    x: np.ndarray
    y: np.ndarray
    residual: float
    gap: float
    polished: bool
    rho: float


def _warm_duals(
    barrier: BarrierProblem, warm: WarmStart, keys: np.ndarray | None
) -> np.ndarray | None:
    """``warm.y`` mapped onto this problem's rows by identity (zeros for new rows)."""
    if warm.y.size < barrier.n:
        return None
    y = np.zeros(barrier.m + barrier.n)
    y[barrier.m :] = warm.y[-barrier.n :]
    if (
        keys is not None
        and warm.keys is not None
        and keys.size == barrier.m
        and warm.keys.size == warm.y.size - barrier.n
    ):
        _, old, new = np.intersect1d(warm.keys, keys, assume_unique=True, return_indices=True)
        y[new] = warm.y[old]
    return y


def _fast_attempt(
    barrier: BarrierProblem,
    attempt: FastAttempt,
    start: tuple[np.ndarray, np.ndarray | None, float | None] | None,
    max_iter: int,
    tolerance: float,
    gap_tolerance: float,
    overrides: dict[str, float | int | bool],
) -> tuple[_Candidate | None, _Candidate | None, str, int]:
    """Run OSQP on ``barrier`` from ``start = (x, y or None, rho or None)``.

    Returns (accepted, best candidate with residual <= tolerance, OSQP status, iterations).
    """
    A, lower, upper = barrier.osqp_data()
    rho = RHO_START if start is None or start[2] is None else start[2]
    settings = {**FAST_OSQP_SETTINGS, "rho": rho}
    if not attempt.biased_rho:
        settings.update(adaptive_rho=True, adaptive_rho_interval=CHUNK)
    settings.update(overrides)
    rho = float(settings["rho"])
    # algebra="builtin": the default probes the CUDA and MKL modules on every construction.
    solver = osqp.OSQP(algebra="builtin")
    solver.setup(P=barrier.P, q=barrier.q, A=A, l=lower, u=upper, **settings)
    if start is not None:
        solver.warm_start(x=start[0], y=start[1])
    best: _Candidate | None = None
    status = "not run"
    iterations = 0
    previous_active: np.ndarray | None = None
    polished_active: np.ndarray | None = None
    while iterations < max_iter:
        result = solver.solve(raise_error=False)
        iterations += int(result.info.iter)
        status = str(result.info.status)
        if result.x is None or not np.all(np.isfinite(result.x)):
            break
        x = barrier.clip(np.asarray(result.x, dtype=np.float64))
        y = np.asarray(result.y, dtype=np.float64)
        residual = barrier.residual(x)
        active = barrier.active_set(y)
        candidate = None
        if residual <= tolerance:
            candidate = _Candidate(x, y, residual, barrier.gap(x, y), False, rho)
            if best is None or candidate.gap < best.gap:
                best = candidate
        accept = candidate is not None and candidate.gap <= gap_tolerance
        # Our polishing: before accepting an iterate, and for every active set that survived a
        # whole chunk unchanged (at most once each).
        stable = previous_active is not None and np.array_equal(active, previous_active)
        if (accept or stable) and (
            polished_active is None or not np.array_equal(active, polished_active)
        ):
            polished_active = active
            found = polish(barrier, y, active)
            if found is not None:
                x_p, y_p = found
                residual_p = barrier.residual(x_p)
                if residual_p <= tolerance:
                    # Accepted only as what it should be, the exact minimiser (gap at rounding
                    # level); a wrong active set gives a KKT point of another QP.
                    gap_p = barrier.gap(x_p, y_p)
                    exact = POLISH_GAP * max(1.0, abs(barrier.objective(x_p)))
                    if abs(gap_p) <= min(gap_tolerance, exact):
                        polished = _Candidate(x_p, y_p, residual_p, gap_p, True, rho)
                        return polished, polished, status, iterations
        if accept:
            return candidate, candidate, status, iterations
        previous_active = active
        if "infeasible" in status or status == "solved":
            break
        if attempt.biased_rho:
            estimate = float(result.info.rho_estimate)
            target = min(max(RHO_BIAS * estimate, RHO_RANGE[0]), RHO_RANGE[1])
            if math.isfinite(target) and max(target / rho, rho / target) > RHO_UPDATE_FACTOR:
                rho = target
                solver.update_settings(rho=rho)
        else:
            rho = float(result.info.rho_estimate) if result.info.rho_updates else rho
    return None, best, status, iterations


def _closed_form(barrier: BarrierProblem, tolerance: float) -> QPResult | None:
    """The answer without the solver, when there is one.

    When the nominal input already satisfies every constraint it is the minimiser, returned
    exactly; with no rows and a diagonal ``P`` the bounds clip it.
    """
    x = barrier.unconstrained_minimiser()
    if barrier.residual(x) <= 0.0:
        y = np.zeros(barrier.m + barrier.n)
        return QPResult(x, True, 0.0, "nominal feasible", 0, gap=0.0, y=y)
    if barrier.m == 0 and barrier.diagonal is not None:
        x = barrier.clip(x)
        residual = barrier.residual(x)
        return QPResult(x, residual <= tolerance, residual, "box only", 0, gap=0.0)
    return None


def _lift(candidate: _Candidate, rows: np.ndarray, barrier: BarrierProblem) -> _Candidate:
    """A candidate of ``barrier.restricted(rows)`` as one of ``barrier`` (residual of all rows)."""
    y = np.zeros(barrier.m + barrier.n)
    y[rows] = candidate.y[: rows.size]
    y[barrier.m :] = candidate.y[rows.size :]
    return _Candidate(
        candidate.x,
        y,
        barrier.residual(candidate.x),
        candidate.gap,
        candidate.polished,
        candidate.rho,
    )


def _working_set_attempt(
    barrier: BarrierProblem,
    attempt: FastAttempt,
    start: tuple[np.ndarray, np.ndarray | None, float | None] | None,
    tolerance: float,
    gap_tolerance: float,
    overrides: dict[str, float | int | bool],
) -> tuple[_Candidate | None, _Candidate | None, str, int]:
    """:func:`_fast_attempt` on a working set of rows, grown until no row is violated.

    The QP on a subset of the rows is a relaxation: its multipliers, zero on the other rows,
    are multipliers of the whole QP with the same dual value, so an answer of the subset that
    satisfies every row to ``tolerance`` passes the same residual and gap tests for the whole
    QP (and a polished one is its exact minimiser). An infeasible subset means an infeasible QP.
    """
    reference = barrier.clip(np.zeros(barrier.n)) if start is None else start[0]
    keep = barrier.slack_ratio(reference) <= WORKING_SET_SLACK
    best: _Candidate | None = None
    status = "not run"
    iterations = 0
    for _ in range(WORKING_SET_ROUNDS):
        rows = np.flatnonzero(keep)
        if rows.size > WORKING_SET_MAX_FRACTION * barrier.m:
            break
        sub = barrier.restricted(rows)
        sub_start = None
        if start is not None:
            y = (
                None
                if start[1] is None
                else np.concatenate((start[1][rows], start[1][barrier.m :]))
            )
            sub_start = (start[0], y, start[2])
        accepted, feasible, status, used = _fast_attempt(
            sub,
            attempt,
            sub_start,
            attempt.max_iter - iterations,
            tolerance,
            gap_tolerance,
            overrides,
        )
        iterations += used
        for found in (feasible, accepted):
            if found is not None:
                lifted = _lift(found, rows, barrier)
                if lifted.residual <= tolerance and (best is None or lifted.gap < best.gap):
                    best = lifted
        if accepted is None:
            return None, best, status, iterations
        lifted = _lift(accepted, rows, barrier)
        if lifted.residual <= tolerance:
            return lifted, lifted, status, iterations
        # Rows the answer violates or nearly reaches join; continue from the answer.
        start = (lifted.x, lifted.y, lifted.rho)
        keep |= barrier.slack_ratio(lifted.x) <= WORKING_SET_SLACK
    accepted, feasible, status, used = _fast_attempt(
        barrier,
        attempt,
        start,
        attempt.max_iter - iterations,
        tolerance,
        gap_tolerance,
        overrides,
    )
    if feasible is not None and (best is None or feasible.gap < best.gap):
        best = feasible
    return accepted, best, status, iterations + used


def _solve_fast(
    problem: qpsolvers.Problem,
    barrier: BarrierProblem,
    tolerance: float,
    gap_tolerance: float,
    warm_start: WarmStart | None,
    row_keys: np.ndarray | None,
    overrides: dict[str, float | int | bool],
) -> QPResult:
    warm = None
    if warm_start is not None and warm_start.x.size == barrier.n:
        warm = (warm_start.x, _warm_duals(barrier, warm_start, row_keys), warm_start.rho)
    best: _Candidate | None = None
    status = "not run"
    iterations = 0
    attempts = 0
    for attempt in FAST_ATTEMPTS:
        attempts += 1
        start = warm if attempt.warm else None
        if attempt.working_set and barrier.m >= WORKING_SET_MIN_ROWS * barrier.n:
            accepted, feasible, status, used = _working_set_attempt(
                barrier, attempt, start, tolerance, gap_tolerance, overrides
            )
        else:
            accepted, feasible, status, used = _fast_attempt(
                barrier, attempt, start, attempt.max_iter, tolerance, gap_tolerance, overrides
            )
        iterations += used
        if feasible is not None and (best is None or feasible.gap < best.gap):
            best = feasible
        if accepted is not None:
            best = accepted
            break
    if best is None:
        return QPResult(None, False, math.inf, status, attempts, iterations, math.inf)
    # The reported residual is recomputed from the problem as given.
    residual = constraint_residual(problem, best.x)
    return QPResult(
        best.x,
        residual <= tolerance,
        residual,
        status,
        attempts,
        iterations,
        best.gap,
        best.polished,
        best.y,
        best.rho,
    )


def _run_osqp_legacy(
    problem: qpsolvers.Problem, settings: dict[str, float | int | bool], initvals: np.ndarray | None
) -> tuple[np.ndarray | None, bool, str, int]:
    with warnings.catch_warnings():
        # qpsolvers warns on every unsuccessful status; the certificate reports failures itself.
        warnings.simplefilter("ignore")
        solution = qpsolvers.solve_problem(
            problem, solver="osqp", initvals=initvals, raise_error=False, **settings
        )
    info = solution.extras.get("info") if solution.extras else None
    status = str(getattr(info, "status", "unknown"))
    iterations = int(getattr(info, "iter", 0))
    x = None if solution.x is None else np.asarray(solution.x, dtype=np.float64)
    return x, bool(solution.found), status, iterations


def _solve_legacy(
    problem: qpsolvers.Problem,
    tolerance: float,
    initvals: np.ndarray | None,
    overrides: dict[str, float | int | bool],
) -> QPResult:
    attempts = 0
    iterations = 0
    result = QPResult(None, False, math.inf, "not run", 0)
    for settings in ({**OSQP_SETTINGS, **overrides}, OSQP_RETRY_SETTINGS):
        attempts += 1
        x, found, status, used = _run_osqp_legacy(problem, settings, initvals)
        iterations += used
        residual = constraint_residual(problem, x) if x is not None else math.inf
        ok = found and residual <= tolerance
        result = QPResult(x, ok, residual, status, attempts, iterations)
        if result.ok or "infeasible" in status:
            break
    return result


def solve_barrier_qp(
    problem: qpsolvers.Problem,
    *,
    tolerance: float = RESIDUAL_TOLERANCE,
    initvals: np.ndarray | None = None,
    preset: str = "fast",
    gap_tolerance: float = GAP_TOLERANCE,
    warm_start: WarmStart | None = None,
    row_keys: np.ndarray | None = None,
    **osqp_settings: float | int | bool,
) -> QPResult:
    """Solve a barrier QP with OSQP and verify the answer (module docstring).

    Global solver state is never touched.

    Parameters
    ----------
    problem : qpsolvers.Problem
    tolerance : float
        Largest acceptable violation of any kept constraint or bound.
    initvals : numpy.ndarray, shape (n,), optional
        Primal warm start (used when ``warm_start`` is not given).
    preset : {"fast", "legacy"}
    gap_tolerance : float
        Largest accepted duality gap (fast preset).
    warm_start : WarmStart, optional
        Previous answer (fast preset); ignored when its size does not match.
    row_keys : numpy.ndarray of int64, shape (m,), optional
        Identity of this problem's rows, to carry ``warm_start``'s multipliers over.
    **osqp_settings
        Overrides of OSQP settings (the legacy preset's first attempt, or every chunk of the
        fast preset, e.g. ``rho``).

    Returns
    -------
    QPResult
    """
    if preset not in PRESETS:
        raise ValueError(f"preset must be one of {PRESETS}; got {preset!r}")
    if problem.A is not None:
        return _solve_legacy(problem, tolerance, initvals, dict(osqp_settings))
    barrier = BarrierProblem(problem)
    closed = _closed_form(barrier, tolerance)
    if closed is not None:
        return closed
    if preset == "legacy":
        return _solve_legacy(problem, tolerance, initvals, dict(osqp_settings))
    if warm_start is None and initvals is not None:
        warm_start = WarmStart(np.asarray(initvals, dtype=np.float64), np.empty(0))
    return _solve_fast(
        problem, barrier, tolerance, gap_tolerance, warm_start, row_keys, dict(osqp_settings)
    )
