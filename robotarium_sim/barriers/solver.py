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
    ``"fast"`` (default): OSQP run directly in chunks, every iterate judged by the two numbers
    above, our own polishing on the active set, a biased ``rho``, working sets of rows and a
    warm start carried from call to call (:mod:`.fast_solve`, which says how). Caps are on
    iterations only, never on time: same inputs (and the same warm start), same bits.

    ``"legacy"``: the previous behaviour, kept to measure against: :data:`OSQP_SETTINGS` then
    :data:`OSQP_RETRY_SETTINGS` through ``qpsolvers.solve_problem``, accepted only when OSQP
    reports success and the residual passes. It can brake in packed crowds although the
    residual is tiny, and with OSQP's polishing on it may print to stdout.

    Problems with equality constraints (``A x = b``; no barrier QP here has them) are always
    solved by the legacy preset, whatever ``preset`` asks: the fast preset's arrays
    (:class:`~.problem.BarrierProblem`) hold inequalities and bounds only.
    :func:`preset_for` makes that choice, and :attr:`QPResult.preset` records it.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import qpsolvers

from robotarium_sim.barriers.fast_solve import solve_fast
from robotarium_sim.barriers.problem import BarrierProblem, constraint_residual
from robotarium_sim.barriers.solution import QPResult, WarmStart

__all__ = [
    "GAP_TOLERANCE",
    "OSQP_RETRY_SETTINGS",
    "OSQP_SETTINGS",
    "PRESETS",
    "RESIDUAL_TOLERANCE",
    "QPResult",
    "WarmStart",
    "constraint_residual",
    "preset_for",
    "solve_barrier_qp",
]

#: Default bound on every kept constraint's violation after solving.
RESIDUAL_TOLERANCE = 1e-6

#: Default bound on the duality gap of an accepted answer (objective units, (m/s)^2 for the
#: barrier QPs here): ``||u - u*|| <= 1e-3`` m/s over all robots when ``P = 2I``.
GAP_TOLERANCE = 1e-6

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


def preset_for(problem: qpsolvers.Problem, preset: str) -> str:
    """The preset that solves ``problem`` when ``preset`` is asked for.

    ``preset`` itself, except ``"legacy"`` for a problem with equality constraints (``A`` not
    ``None``), which the fast preset does not take (module docstring).

    Raises
    ------
    ValueError
        ``preset`` is not one of :data:`PRESETS`.
    """
    if preset not in PRESETS:
        raise ValueError(f"preset must be one of {PRESETS}; got {preset!r}")
    return "legacy" if problem.A is not None else preset


def _closed_form(barrier: BarrierProblem, tolerance: float) -> QPResult | None:
    """The answer without the solver, when there is one.

    When the nominal input already satisfies every constraint it is the minimiser, returned
    exactly; with no rows and a diagonal ``P`` the bounds clip it.
    """
    x = barrier.unconstrained_minimiser()
    if barrier.residual(x) <= 0.0:
        return QPResult(
            x=x,
            ok=True,
            residual=0.0,
            status="nominal feasible",
            attempts=0,
            gap=0.0,
            y=np.zeros(barrier.m + barrier.n),
        )
    if barrier.m == 0 and barrier.diagonal is not None:
        x = barrier.clip(x)
        residual = barrier.residual(x)
        return QPResult(
            x=x, ok=residual <= tolerance, residual=residual, status="box only", attempts=0, gap=0.0
        )
    return None


def _run_osqp_legacy(
    problem: qpsolvers.Problem, settings: dict[str, float | int | bool], initvals: np.ndarray | None
) -> tuple[np.ndarray | None, bool, str, int]:
    """One ``qpsolvers`` OSQP run: (solution or None, found, status, iterations)."""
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
    result = QPResult(
        x=None, ok=False, residual=math.inf, status="not run", attempts=0, preset="legacy"
    )
    for settings in ({**OSQP_SETTINGS, **overrides}, OSQP_RETRY_SETTINGS):
        attempts += 1
        x, found, status, used = _run_osqp_legacy(problem, settings, initvals)
        iterations += used
        residual = constraint_residual(problem, x) if x is not None else math.inf
        result = QPResult(
            x=x,
            ok=found and residual <= tolerance,
            residual=residual,
            status=status,
            attempts=attempts,
            iterations=iterations,
            preset="legacy",
        )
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
    max_iterations: int | None = None,
    **osqp_settings: float | int | bool,
) -> QPResult:
    """Solve a barrier QP with OSQP and verify the answer (module docstring).

    Global solver state is never touched.

    Parameters
    ----------
    problem : qpsolvers.Problem
        With equality constraints (``A``, ``b``) it is solved by the legacy preset whatever
        ``preset`` says (:func:`preset_for`); ``warm_start`` and ``row_keys`` are then unused.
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
    max_iterations : int, optional
        Fast preset: a cap on the OSQP iterations of all attempts together (``None``: each
        attempt's own cap, :data:`~.fast_solve.FAST_ATTEMPTS`).
    **osqp_settings
        Overrides of OSQP settings (the legacy preset's first attempt, or every chunk of the
        fast preset, e.g. ``rho``).

    Returns
    -------
    QPResult
        Its ``preset`` says which preset solved it (a closed-form answer says ``None``: no
        solver ran).
    """
    chosen = preset_for(problem, preset)
    # Equality rows do not fit the fast arrays (then preset_for chose "legacy").
    barrier = None if problem.A is not None else BarrierProblem(problem)
    closed = None if barrier is None else _closed_form(barrier, tolerance)
    if closed is not None:
        return closed
    if chosen == "legacy" or barrier is None:
        return _solve_legacy(problem, tolerance, initvals, dict(osqp_settings))
    if warm_start is None and initvals is not None:
        warm_start = WarmStart(x=np.asarray(initvals, dtype=np.float64), y=None)
    return solve_fast(
        problem,
        barrier,
        tolerance=tolerance,
        gap_tolerance=gap_tolerance,
        warm_start=warm_start,
        row_keys=row_keys,
        overrides=dict(osqp_settings),
        max_iterations=max_iterations,
    )
