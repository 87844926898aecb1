"""What a barrier-QP solve returns (:class:`QPResult`) and what starts the next one
(:class:`WarmStart`); the solvers are :mod:`.solver` (OSQP) and :mod:`.reference_solve`
(the reference's cvxopt)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class WarmStart:
    """A previous answer to start the next solve from.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,)
        Primal solution.
    y : numpy.ndarray or None, shape (m + n,)
        Multipliers of the ``m`` rows of ``G`` then of the ``n`` bounds (OSQP's convention:
        positive at an upper bound, negative at a lower one). ``None`` (or fewer than ``n``
        entries): no multipliers, only ``x`` and ``rho`` start the solve.
    keys : numpy.ndarray of int64, shape (m,), optional
        Identity of each row of ``G`` (as from
        :func:`~robotarium_sim.barriers.qp.build_si_barrier_qp_with_keys`). With keys of the
        new problem, multipliers are carried over row by row; without them only ``x`` and the
        bound multipliers are used.
    rho : float, optional
        OSQP's ``rho`` at the end of the previous solve (the solver's cold ``rho`` when
        ``None``).
    """

    x: np.ndarray
    y: np.ndarray | None
    keys: np.ndarray | None = None
    rho: float | None = None


@dataclass(frozen=True)
class QPResult:
    """Outcome of a barrier-QP solve (:func:`~robotarium_sim.barriers.solver.solve_barrier_qp`
    or :func:`~robotarium_sim.barriers.reference_solve.solve_like_reference`).

    Attributes
    ----------
    x : numpy.ndarray or None, shape (n,)
        The solution, ``None`` when the solver returned none.
    ok : bool
        ``residual <= tolerance`` (and, for the legacy preset, the solver reported success).
    residual : float
        Largest violation of a kept constraint or bound at ``x`` (``inf`` without ``x``).
    status : str
        The solver's status at the end of the attempt returned (for the fast preset usually
        'maximum iterations reached': the chunks are stopped by their cap and judged there);
        ``"nominal feasible"`` or ``"box only"`` when solved in closed form.
    attempts : int
        Solver runs: 0 (closed form), 1, or 2 after a retry.
    iterations : int
        Solver iterations over all attempts.
    gap : float
        Duality gap of ``x`` (:mod:`.solver`); 0 for closed forms, ``nan`` when not
        computed (legacy preset, reference solve), ``inf`` without ``x``.
    polished : bool
        ``x`` is the solution of the equality-constrained QP on the active set (exact).
    y : numpy.ndarray or None, shape (m + n,)
        Multipliers that go with ``x`` (for a :class:`WarmStart`); ``None`` if unknown.
    rho : float or None
        OSQP's ``rho`` at the end (for a :class:`WarmStart`).
    preset : str or None
        The :func:`~robotarium_sim.barriers.solver.solve_barrier_qp` preset that solved it
        (``"legacy"`` for every problem with equality constraints, whatever was asked);
        ``None`` for a closed-form answer (no solver ran) or a solve by another function.
    stopped_at : WarmStart or None
        Where the fast preset stopped when no iterate satisfied the constraints (``x`` is then
        ``None``): its last iterate, clipped to the bounds, with its multipliers and ``rho``.
        Not an answer (it violates some row); a certificate can make one of it (the
        body-safe certificate's hold) and start the next solve there.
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
    preset: str | None = None
    stopped_at: WarmStart | None = None
