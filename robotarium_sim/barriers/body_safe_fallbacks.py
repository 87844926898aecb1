"""When the body-safe certificate's strict QP gets no answer: a QP that relaxes the violated
rows (:func:`relaxed_problem`), and an answer made of an unfinished iterate by holding robots
(:func:`hold_until_feasible`). Why either is safe:
:mod:`~robotarium_sim.barriers.body_safe_certificate`.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
import scipy.sparse as sp

from robotarium_sim.barriers.body_safe import BodySafeQP

__all__ = ["hold_until_feasible", "relaxed_problem"]


def hold_until_feasible(
    problem: qpsolvers.Problem, u: np.ndarray, tolerance: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """A feasible answer made of an unfinished iterate ``u`` ``(2N,)``: hold robots in place.

    Every robot with a variable in a row that ``u`` violates by more than ``tolerance`` is
    held (its rim speeds set to 0), again until no row is violated. When every row's right
    side is at least ``-tolerance`` (no pair or wall deeper than the dead zone: the strict QP
    of a safe crowd) this ends with a feasible answer, at worst ``u = 0``: a row whose robots
    are all held asks ``0 <= h``. The box holds for ``u`` clipped to it and for 0.

    Returns
    -------
    (u, held) or None
        The answer ``(2N,)`` and the held robots (bool ``(N,)``); ``None`` when some row
        has ``h < -tolerance`` (holding cannot satisfy it).
    """
    G, h = problem.G, problem.h
    n = u.size // 2
    held = np.zeros(n, dtype=bool)
    answer = np.clip(u, problem.lb, problem.ub)
    if G is None or h is None:
        return answer, held
    if np.any(h < -tolerance):
        return None
    rows = sp.csr_matrix(G)
    while True:
        broken = np.flatnonzero(rows @ answer - h > tolerance)
        if broken.size == 0:
            return answer, held
        robots = np.unique(rows[broken].indices // 2)
        held[robots] = True
        answer.reshape((n, 2))[robots] = 0.0


def relaxed_problem(built: BodySafeQP, rows: np.ndarray, penalty: float) -> qpsolvers.Problem:
    """``built``'s QP with a slack on each of ``rows`` (the violated pair and wall rows).

    Row ``k`` of ``rows`` becomes ``G_k u - sigma_k <= h_k`` with ``0 <= sigma_k <= 1`` m/s and
    ``penalty sigma_k + sigma_k^2`` in the objective (variables ``[u; sigma]``).

    * Always feasible: ``u = 0`` with ``sigma_k = max(0, -h_k)`` satisfies every row (the others
      have ``h >= 0`` or are the turn rows), so safe pairs and walls stay certified and the
      violated ones separate as fast as the jam allows.
    * Exact: the linear term is an exact penalty. At the answer ``sigma_k > 0`` only where the
      row's multiplier exceeds ``penalty``; when the strict QP is feasible with multipliers
      below it (they are of the order of the change of the command over the row's coefficient
      norm, about 1 here, against a penalty of 100), every slack is 0 and the answer is the
      strict QP's. So this QP is solved instead of first proving the strict one infeasible.
    """
    problem = built.problem
    if problem.G is None or problem.h is None:
        raise ValueError("built has no rows to relax")
    m = problem.G.shape[0]
    extra = rows.size
    slack = sp.csc_matrix(
        (-np.ones(extra), (rows, np.arange(extra))), shape=(m, extra), dtype=np.float64
    )
    G = sp.hstack((problem.G, slack), format="csc")
    P = sp.diags(np.concatenate((problem.P.diagonal(), np.full(extra, 2.0))), format="csc")
    q = np.concatenate((problem.q, np.full(extra, penalty)))
    lb = np.concatenate((problem.lb, np.zeros(extra)))
    ub = np.concatenate((problem.ub, np.ones(extra)))
    return qpsolvers.Problem(P, q, G, problem.h, lb=lb, ub=ub)
