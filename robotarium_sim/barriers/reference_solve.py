"""The reference's own QP solve: cvxopt's interior point, stopped where rps stops it.

Every release of rps (classic 5f4b290, v1.0.0 8f00bdc, V2.0.0 b23069e) sets cvxopt's global
options when its barrier module is imported: ``reltol = feastol = 1e-2`` and at most 50
iterations (``abstol`` keeps cvxopt's 1e-7). An interior-point iterate stopped that early lies
strictly inside the feasible set, off the constraints the exact optimum touches: robots brake
earlier and pass farther apart than at the optimum, and a script's collision verdict can
depend on it (V2's formation_control example: none on the reference, hundreds at the exact
optimum from the same start). So the rps names solve this way by default.

:func:`solve_like_reference` gives that solve per call (the options go to
``cvxopt.solvers.qp``'s ``options`` argument; cvxopt's global options are never changed), on
the complete QP (every pair and wall, as the reference builds it; bounds become rows, as
the reference writes them). Rows are not rescaled: cvxopt's stopping tests see the
reference's own numbers.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
import scipy.sparse as sp

from robotarium_sim.barriers.problem import constraint_residual
from robotarium_sim.barriers.solution import QPResult

#: cvxopt's options as every rps release sets them at import.
REFERENCE_CVXOPT_OPTIONS: dict[str, float | int | bool] = {
    "show_progress": False,
    "reltol": 1e-2,
    "feastol": 1e-2,
    "maxiters": 50,
}

#: The solver choices of the rps certificate names that the reference solves with cvxopt.
QP_SOLVERS = ("cvxopt", "osqp")


def checked_qp_solver(solver: object) -> str:
    """``solver`` if it is one of :data:`QP_SOLVERS`, else ``ValueError`` naming it."""
    if not isinstance(solver, str) or solver not in QP_SOLVERS:
        raise ValueError(f"solver must be one of {QP_SOLVERS}; got {solver!r}")
    return solver


def _dense(matrix: object) -> np.ndarray:
    return matrix.toarray() if sp.issparse(matrix) else np.asarray(matrix, dtype=np.float64)


def reference_rows(problem: qpsolvers.Problem) -> tuple[np.ndarray, np.ndarray]:
    """``G u <= h`` with the finite bounds appended as rows ``u_k <= ub_k``, ``-u_k <= -lb_k``
    (how the reference writes its speed limits), dense."""
    n = problem.q.size
    blocks = [np.zeros((0, n))] if problem.G is None else [_dense(problem.G)]
    rhs = [np.zeros(0)] if problem.h is None else [np.asarray(problem.h, dtype=np.float64)]
    eye = np.eye(n)
    for bound, sign in ((problem.ub, 1.0), (problem.lb, -1.0)):
        if bound is None:
            continue
        bound = np.asarray(bound, dtype=np.float64)
        finite = np.isfinite(bound)
        blocks.append(sign * eye[finite])
        rhs.append(sign * bound[finite])
    return np.vstack(blocks), np.concatenate(rhs)


def solve_like_reference(problem: qpsolvers.Problem, *, accept_unconverged: bool) -> QPResult:
    """Solve ``problem`` as rps does: cvxopt with :data:`REFERENCE_CVXOPT_OPTIONS`.

    Parameters
    ----------
    problem : qpsolvers.Problem
        The complete barrier QP (no equality constraints).
    accept_unconverged : bool
        ``True`` (classic and v1.0.0 rps, which read ``qp(...)['x']`` whatever the status):
        cvxopt's last iterate is the answer even when its status is not 'optimal'. ``False``
        (V2.0.0 rps): only an 'optimal' status gives an answer.

    Returns
    -------
    QPResult
        ``ok`` when there is an answer by that rule; ``residual`` is the answer's largest
        constraint violation (the loose solve may violate rows by up to about ``feastol``
        relative to their scale), ``status`` cvxopt's, or the error it raised (a singular
        KKT system, which makes the reference raise).
    """
    import cvxopt  # a dependency; imported here so that OSQP-only users never load it
    import cvxopt.solvers

    G, h = reference_rows(problem)
    P = cvxopt.matrix(_dense(problem.P))
    q = cvxopt.matrix(np.asarray(problem.q, dtype=np.float64))
    try:
        if G.shape[0]:
            answer = cvxopt.solvers.qp(
                P, q, cvxopt.matrix(G), cvxopt.matrix(h), options=dict(REFERENCE_CVXOPT_OPTIONS)
            )
        else:
            answer = cvxopt.solvers.qp(P, q, options=dict(REFERENCE_CVXOPT_OPTIONS))
    except (ValueError, ArithmeticError) as error:
        return QPResult(
            x=None, ok=False, residual=float("inf"), status=f"cvxopt raised: {error}", attempts=1
        )
    status = str(answer["status"])
    x = np.array(answer["x"], dtype=np.float64).reshape(-1)
    ok = status == "optimal" or accept_unconverged
    residual = constraint_residual(problem, x)
    return QPResult(
        x=x if ok else None,
        ok=ok,
        residual=residual,
        status=status,
        attempts=1,
        iterations=int(answer["iterations"]),
    )
