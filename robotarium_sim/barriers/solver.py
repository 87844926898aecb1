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

import math
import warnings
from dataclasses import dataclass

import numpy as np
import osqp
import qpsolvers

from robotarium_sim.barriers.problem import BarrierProblem, constraint_residual, polish

#: Default bound on every kept constraint's violation after solving.
RESIDUAL_TOLERANCE = 1e-6

#: Default bound on the duality gap of an accepted answer (objective units, (m/s)^2 for the
#: barrier QPs here): ``||u - u*|| <= 1e-3`` m/s over all robots when ``P = 2I``.
GAP_TOLERANCE = 1e-6

#: Iterations between two checks of the fast preset (under 1 ms at 200 robots in a crowd).
CHUNK = 25

#: A polished answer must have a duality gap below this, relative to ``max(1, |f|)``.
POLISH_GAP = 1e-10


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
