"""The ``"fast"`` preset of :func:`~robotarium_sim.barriers.solver.solve_barrier_qp`.

OSQP is set up directly (``osqp.OSQP``; problems are still built as ``qpsolvers.Problem``)
because the steps below need its iterates and multipliers between chunks of :data:`CHUNK`
iterations, which ``qpsolvers.solve_problem`` does not give:

* the iterate, clipped to the bounds, is accepted as soon as its residual and gap pass,
  whatever OSQP's status ('maximum iterations reached' is the usual one: the chunk cap stops
  it before OSQP's own 1e-9 tolerances are met);
* before accepting, and whenever the estimated active set survives a chunk unchanged, the
  equality-constrained QP on that active set is solved directly
  (:func:`~robotarium_sim.barriers.problem.polish`); its answer is taken when it passes with a
  gap at rounding level, i.e. it is the exact minimiser. OSQP's polishing stays off (it fails
  on the degenerate active sets of packed crowds, and OSQP 1.x prints "Polishing not needed"
  to stdout);
* ``rho`` follows 2x OSQP's residual-balancing estimate (:data:`RHO_BIAS`);
* with at least as many rows as variables, OSQP first sees only the rows that can plausibly
  be active (a working set, :data:`WORKING_SET_SLACK`), grown by any row the answer violates;
  in a packed crowd that is about a third of the rows, and an iteration costs half as much;
* a :class:`~robotarium_sim.barriers.solution.WarmStart` (previous answer, multipliers matched
  to rows by identity, last ``rho``) starts the solve; certificates keep one from call to call.

When the first attempt finds no answer, a cold second attempt on every row with OSQP's own
adaptive rho follows (:data:`FAST_ATTEMPTS`). The best iterate that satisfied the constraints
(lowest gap) is returned even if its gap is too large, so a certificate brakes only when no
iterate satisfied them. Caps are on iterations only, never on time: same inputs (and the same
warm start), same bits.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import numpy as np
import osqp
import qpsolvers

from robotarium_sim.barriers.fast_records import AttemptOutcome, Candidate, FastAttempt, Limits
from robotarium_sim.barriers.problem import BarrierProblem, constraint_residual, polish
from robotarium_sim.barriers.solution import QPResult, WarmStart

#: Iterations between two checks of the fast preset (under 1 ms at 200 robots in a crowd).
CHUNK = 25

#: A polished answer must have a duality gap below this, relative to ``max(1, |f|)``.
POLISH_GAP = 1e-10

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


def _lower_gap(best: Candidate | None, found: Candidate | None) -> Candidate | None:
    """``found`` when it has a lower gap than ``best`` (or there is no ``best``)."""
    if found is not None and (best is None or found.gap < best.gap):
        return found
    return best


def _warm_duals(
    barrier: BarrierProblem, warm: WarmStart, keys: np.ndarray | None
) -> np.ndarray | None:
    """``warm.y`` mapped onto this problem's rows by identity (zeros for new rows)."""
    if warm.y is None or warm.y.size < barrier.n:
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


def _polished(
    barrier: BarrierProblem, y: np.ndarray, active: np.ndarray, rho: float, limits: Limits
) -> Candidate | None:
    """The exact minimiser on the active set ``active``, when polishing finds it.

    Accepted only as what it should be, the exact minimiser (gap at rounding level); a wrong
    active set gives a KKT point of another QP.
    """
    found = polish(barrier, y, active)
    if found is None:
        return None
    x, y_p = found
    residual = barrier.residual(x)
    if not residual <= limits.tolerance:
        return None
    gap = barrier.gap(x, y_p)
    exact = POLISH_GAP * max(1.0, abs(barrier.objective(x)))
    if not abs(gap) <= min(limits.gap_tolerance, exact):
        return None
    return Candidate(x=x, y=y_p, residual=residual, gap=gap, polished=True, rho=rho)


def _next_rho(solver: Any, attempt: FastAttempt, info: Any, rho: float) -> float:
    """``rho`` for the next chunk (set in ``solver`` when the biased rule changes it)."""
    if not attempt.biased_rho:
        return float(info.rho_estimate) if info.rho_updates else rho
    target = min(max(RHO_BIAS * float(info.rho_estimate), RHO_RANGE[0]), RHO_RANGE[1])
    if math.isfinite(target) and max(target / rho, rho / target) > RHO_UPDATE_FACTOR:
        solver.update_settings(rho=target)
        return target
    return rho


def _osqp_solver(
    barrier: BarrierProblem, attempt: FastAttempt, start: WarmStart | None, limits: Limits
) -> tuple[Any, float]:
    """OSQP set up on ``barrier`` for ``attempt`` from ``start``, and its ``rho``."""
    A, lower, upper = barrier.osqp_data()
    rho = RHO_START if start is None or start.rho is None else start.rho
    settings = {**FAST_OSQP_SETTINGS, "rho": rho}
    if not attempt.biased_rho:
        settings.update(adaptive_rho=True, adaptive_rho_interval=CHUNK)
    settings.update(limits.overrides)
    # algebra="builtin": the default probes the CUDA and MKL modules on every construction.
    solver = osqp.OSQP(algebra="builtin")
    solver.setup(P=barrier.P, q=barrier.q, A=A, l=lower, u=upper, **settings)
    if start is not None:
        solver.warm_start(x=start.x, y=start.y)
    return solver, float(settings["rho"])


def _fast_attempt(
    barrier: BarrierProblem,
    attempt: FastAttempt,
    start: WarmStart | None,
    max_iter: int,
    limits: Limits,
) -> AttemptOutcome:
    """Run OSQP on ``barrier`` from ``start`` (its ``y`` already matched to these rows) in
    chunks of :data:`CHUNK` iterations, at most ``max_iter`` in all."""
    solver, rho = _osqp_solver(barrier, attempt, start, limits)
    best: Candidate | None = None
    status = "not run"
    iterations = 0
    previous_active: np.ndarray | None = None
    polished_active: np.ndarray | None = None
    last: WarmStart | None = None
    while iterations < max_iter:
        result = solver.solve(raise_error=False)
        iterations += int(result.info.iter)
        status = str(result.info.status)
        if result.x is None or not np.all(np.isfinite(result.x)):
            break
        x = barrier.clip(np.asarray(result.x, dtype=np.float64))
        y = np.asarray(result.y, dtype=np.float64)
        last = WarmStart(x=x, y=y, rho=rho)
        residual = barrier.residual(x)
        active = barrier.active_set(y)
        candidate = None
        if residual <= limits.tolerance:
            gap = barrier.gap(x, y)
            candidate = Candidate(x=x, y=y, residual=residual, gap=gap, polished=False, rho=rho)
            best = _lower_gap(best, candidate)
        accept = candidate is not None and candidate.gap <= limits.gap_tolerance
        # Our polishing: before accepting an iterate, and for every active set that survived a
        # whole chunk unchanged (at most once each).
        stable = previous_active is not None and np.array_equal(active, previous_active)
        if (accept or stable) and (
            polished_active is None or not np.array_equal(active, polished_active)
        ):
            polished_active = active
            polished = _polished(barrier, y, active, rho, limits)
            if polished is not None:
                return AttemptOutcome(polished, polished, status, iterations, last)
        if accept:
            return AttemptOutcome(candidate, candidate, status, iterations, last)
        previous_active = active
        if "infeasible" in status or status == "solved":
            break
        rho = _next_rho(solver, attempt, result.info, rho)
    return AttemptOutcome(None, best, status, iterations, last)


def _lift(candidate: Candidate, rows: np.ndarray, barrier: BarrierProblem) -> Candidate:
    """A candidate of ``barrier.restricted(rows)`` as one of ``barrier`` (residual of all rows)."""
    y = np.zeros(barrier.m + barrier.n)
    y[rows] = candidate.y[: rows.size]
    y[barrier.m :] = candidate.y[rows.size :]
    return Candidate(
        x=candidate.x,
        y=y,
        residual=barrier.residual(candidate.x),
        gap=candidate.gap,
        polished=candidate.polished,
        rho=candidate.rho,
    )


def _lift_iterate(
    iterate: WarmStart | None, rows: np.ndarray, barrier: BarrierProblem
) -> WarmStart | None:
    """An iterate of ``barrier.restricted(rows)`` with multipliers for every row (0 elsewhere)."""
    if iterate is None or iterate.y is None:
        return iterate
    y = np.zeros(barrier.m + barrier.n)
    y[rows] = iterate.y[: rows.size]
    y[barrier.m :] = iterate.y[rows.size :]
    return WarmStart(x=iterate.x, y=y, rho=iterate.rho)


def _restricted_start(start: WarmStart | None, rows: np.ndarray, m: int) -> WarmStart | None:
    """``start`` for the QP with only the rows ``rows`` of its ``m``."""
    if start is None:
        return None
    y = None if start.y is None else np.concatenate((start.y[rows], start.y[m:]))
    return WarmStart(x=start.x, y=y, rho=start.rho)


def _working_set_attempt(
    barrier: BarrierProblem, attempt: FastAttempt, start: WarmStart | None, limits: Limits
) -> AttemptOutcome:
    """:func:`_fast_attempt` on a working set of rows, grown until no row is violated.

    The QP on a subset of the rows is a relaxation: its multipliers, zero on the other rows,
    are multipliers of the whole QP with the same dual value, so an answer of the subset that
    satisfies every row to ``tolerance`` passes the same residual and gap tests for the whole
    QP (and a polished one is its exact minimiser). An infeasible subset means an infeasible QP.
    """
    reference = barrier.clip(np.zeros(barrier.n)) if start is None else start.x
    keep = barrier.slack_ratio(reference) <= WORKING_SET_SLACK
    best: Candidate | None = None
    status = "not run"
    iterations = 0
    last: WarmStart | None = None
    for _ in range(WORKING_SET_ROUNDS):
        rows = np.flatnonzero(keep)
        if rows.size > WORKING_SET_MAX_FRACTION * barrier.m:
            break
        outcome = _fast_attempt(
            barrier.restricted(rows),
            attempt,
            _restricted_start(start, rows, barrier.m),
            attempt.max_iter - iterations,
            limits,
        )
        status = outcome.status
        iterations += outcome.iterations
        last = _lift_iterate(outcome.last, rows, barrier) or last
        for found in (outcome.best, outcome.accepted):
            if found is not None:
                lifted = _lift(found, rows, barrier)
                if lifted.residual <= limits.tolerance:
                    best = _lower_gap(best, lifted)
        if outcome.accepted is None:
            return AttemptOutcome(None, best, status, iterations, last)
        lifted = _lift(outcome.accepted, rows, barrier)
        if lifted.residual <= limits.tolerance:
            return AttemptOutcome(lifted, lifted, status, iterations)
        # Rows the answer violates or nearly reaches join; continue from the answer.
        start = WarmStart(x=lifted.x, y=lifted.y, rho=lifted.rho)
        keep |= barrier.slack_ratio(lifted.x) <= WORKING_SET_SLACK
    if iterations >= attempt.max_iter:
        return AttemptOutcome(None, best, status, iterations, last)
    outcome = _fast_attempt(barrier, attempt, start, attempt.max_iter - iterations, limits)
    return AttemptOutcome(
        outcome.accepted,
        _lower_gap(best, outcome.best),
        outcome.status,
        iterations + outcome.iterations,
        outcome.last or last,
    )


def solve_fast(
    problem: qpsolvers.Problem,
    barrier: BarrierProblem,
    *,
    tolerance: float,
    gap_tolerance: float,
    warm_start: WarmStart | None,
    row_keys: np.ndarray | None,
    overrides: Mapping[str, float | int | bool],
    max_iterations: int | None = None,
) -> QPResult:
    """Solve ``barrier`` (built from ``problem``) by :data:`FAST_ATTEMPTS` (module docstring).

    Parameters
    ----------
    problem : qpsolvers.Problem
        The QP as given: the reported residual is recomputed from it.
    barrier : BarrierProblem
        The same QP in the solver's arrays.
    tolerance, gap_tolerance : float
        Largest accepted residual and duality gap.
    warm_start : WarmStart, optional
        Previous answer; ignored when its size does not match.
    row_keys : numpy.ndarray of int64, shape (m,), optional
        Identity of this problem's rows, to carry ``warm_start``'s multipliers over.
    overrides : Mapping[str, float | int | bool]
        OSQP settings for every chunk.
    max_iterations : int, optional
        A cap on the iterations of all attempts together (each attempt keeps its own cap
        within it; attempts past the cap are not run). ``None``: the attempts' caps only.

    Returns
    -------
    QPResult
        Without an answer, ``stopped_at`` holds the last iterate of the last attempt run.
    """
    # Long for its docstring; the body is the attempt loop and the two ways to report.
    limits = Limits(tolerance=tolerance, gap_tolerance=gap_tolerance, overrides=overrides)
    warm = None
    if warm_start is not None and warm_start.x.size == barrier.n:
        duals = _warm_duals(barrier, warm_start, row_keys)
        warm = WarmStart(x=warm_start.x, y=duals, rho=warm_start.rho)
    best: Candidate | None = None
    status = "not run"
    iterations = 0
    attempts = 0
    last: WarmStart | None = None
    for attempt in FAST_ATTEMPTS:
        if max_iterations is not None:
            if iterations >= max_iterations:
                break
            attempt = replace(attempt, max_iter=min(attempt.max_iter, max_iterations - iterations))
        attempts += 1
        start = warm if attempt.warm else None
        if attempt.working_set and barrier.m >= WORKING_SET_MIN_ROWS * barrier.n:
            outcome = _working_set_attempt(barrier, attempt, start, limits)
        else:
            outcome = _fast_attempt(barrier, attempt, start, attempt.max_iter, limits)
        status = outcome.status
        iterations += outcome.iterations
        last = outcome.last or last
        best = _lower_gap(best, outcome.best)
        if outcome.accepted is not None:
            best = outcome.accepted
            break
    if best is None:
        return QPResult(
            x=None,
            ok=False,
            residual=math.inf,
            status=status,
            attempts=attempts,
            iterations=iterations,
            gap=math.inf,
            preset="fast",
            stopped_at=last,
        )
    # The reported residual is recomputed from the problem as given.
    residual = constraint_residual(problem, best.x)
    return QPResult(
        x=best.x,
        ok=residual <= tolerance,
        residual=residual,
        status=status,
        attempts=attempts,
        iterations=iterations,
        gap=best.gap,
        polished=best.polished,
        y=best.y,
        rho=best.rho,
        preset="fast",
    )
