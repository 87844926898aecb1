"""The generic minimal-change QP ``min ||v - vhat||^2 s.t. A v <= b`` (V2 rps ``_solve_qp``).

V2 rps exposes its QP helper, and its examples build their own barrier constraints on it
(``from rps.utilities.barrier_certificates import _solve_qp``): :func:`solve_min_change_qp`
has that call form and return value, solved by default as the reference solves it (cvxopt
stopped at rps's tolerances, :mod:`robotarium_sim.barriers.reference_solve`) or, opt-in, on
this package's solver (sparse, OSQP, verified to
:data:`~robotarium_sim.barriers.solver.RESIDUAL_TOLERANCE`), with no global solver options.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
import scipy.sparse as sp

from robotarium_sim.barriers.reference_solve import checked_qp_solver, solve_like_reference
from robotarium_sim.barriers.solver import solve_barrier_qp


def build_min_change_qp(vhat: object, A: object, b: object) -> qpsolvers.Problem:
    """``min ||v - vhat||^2`` subject to ``A v <= b`` as a :class:`qpsolvers.Problem`.

    Parameters
    ----------
    vhat : array_like, shape (2, N) (or any shape with ``2 N`` entries)
        Nominal velocities; flattened column by column (Fortran order), as the reference does.
    A : array_like, shape (K, 2 N)
        Constraint rows on ``[v_0x, v_0y, v_1x, ...]``.
    b : array_like, shape (K,) or (K, 1)

    Returns
    -------
    qpsolvers.Problem
        ``P = 2 I`` and ``G = A`` sparse CSC, no bounds.

    Raises
    ------
    ValueError
        Naming ``vhat``, ``A`` or ``b`` when a shape or value is wrong.
    """
    try:
        nominal = np.asarray(vhat, dtype=np.float64).reshape(-1, order="F")
        rows = np.asarray(A, dtype=np.float64)
        rhs = np.asarray(b, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"vhat, A and b must be numeric arrays ({error})") from error
    n_var = nominal.size
    if rows.ndim == 1 and rows.size == 0:
        rows = rows.reshape(0, n_var)
    if rows.ndim != 2 or rows.shape[1] != n_var:
        raise ValueError(
            f"A must have shape (K, {n_var}) for vhat's {n_var} entries; got {rows.shape}"
        )
    if rhs.size != rows.shape[0] or rhs.ndim > 2:
        raise ValueError(f"b must have {rows.shape[0]} entries, one per row of A; got {rhs.shape}")
    rhs = rhs.reshape(-1)
    for name, value in (("vhat", nominal), ("A", rows), ("b", rhs)):
        if not np.all(np.isfinite(value)):
            raise ValueError(f"{name} contains NaN/inf")
    P = sp.identity(n_var, format="csc", dtype=np.float64) * 2.0
    G = sp.csc_matrix(rows) if rows.shape[0] else None
    return qpsolvers.Problem(P, -2.0 * nominal, G, rhs if rows.shape[0] else None)


# The reference's argument names (N, vhat, A, b), so that keyword calls work too.
def solve_min_change_qp(
    N: int, vhat: object, A: object, b: object, *, solver: str = "cvxopt"
) -> np.ndarray | None:
    """Solve :func:`build_min_change_qp`; the answer ``(2, N)``, or ``None`` when it fails.

    The call form and return value of V2 rps ``_solve_qp(N, vhat, A, b)``. ``solver``
    (keyword-only): ``"cvxopt"`` (default), the reference's solve, ``None`` when cvxopt's
    status is not 'optimal'; opt-in ``"osqp"``, ``None`` when the QP is infeasible or not
    solved to the residual tolerance. Nothing is warned or counted here; callers decide.

    Raises
    ------
    ValueError
        When ``vhat`` does not have ``2 N`` entries, or ``A`` / ``b`` are misshaped.
    """
    if isinstance(N, bool) or not isinstance(N, (int, np.integer)) or N < 0:
        raise ValueError(f"N must be a non-negative integer (robots); got {N!r}")
    problem = build_min_change_qp(vhat, A, b)
    if problem.q.size != 2 * N:
        raise ValueError(f"vhat must have 2 N = {2 * N} entries; got {problem.q.size}")
    if checked_qp_solver(solver) == "cvxopt":
        result = solve_like_reference(problem, accept_unconverged=False)
    else:
        result = solve_barrier_qp(problem)
    if not result.ok or result.x is None:
        return None
    return result.x.reshape((2, N), order="F")
