"""Exact gradients of the coverage costs: Theorem 1 and Corollaries 1-3 of the paper.

The generalized cost (9) is

    H_g(p) = sum_i int_{V_i} beta_i |q - p_i|^2 phi_i(q) dq,
    V_i = {q in D : alpha_i |q - p_i| <= alpha_j |q - p_j| for all j},

so ``V_i`` is the MW cell with "speeds" ``v_i = 1 / alpha_i``. Cells come from
`coverage_policies.exact.build_cells`, area integrals from its Green's-theorem integrator (each
cell against its own robot's density), and the boundary integrals of Theorem 1 from
Gauss-Legendre quadrature along the exact segments and arcs that two cells share. Pieces on the
domain's edges contribute nothing: the domain does not move with ``p_i``.

Special cases (the bracket of Theorem 1 vanishes on every boundary when ``phi_i = phi_j`` and
``beta_i / alpha_i^2`` is the same for all robots):

- Corollary 1, temporal cost (8): ``alpha_i = 1 / v_i``, ``beta_i = 1 / v_i^2``;
  ``dH_v/dp_i = (2 / v_i^2) m_i (p_i - c_i)`` (`temporal_gradient`).
- Corollary 2, locational cost (7): ``alpha = beta = 1``; ``2 m_i (p_i - c_i)``
  (`locational_gradient`).
- Corollary 3: ``alpha = beta = 1`` with per-robot densities; the boundary term stays
  (`heterogeneous_gradient`).

Gradients are returned as ``(N, 2)`` arrays, row ``i`` being ``dH/dp_i``. Names carry an
``exact_`` prefix or a ``_gradient`` suffix so as not to clash with the grid costs of
`coverage_policies.partitions` (``generalized_cost`` there is the pixel-grid version of (9)).
The gradients hold where the cost is differentiable: robots at distinct positions.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Literal, NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coverage_policies.array_types import FloatArray
from coverage_policies.exact.boundary import CellBoundary
from coverage_policies.exact.cells import build_cells
from coverage_policies.exact.generalized import (
    BoundaryNodes,
    check_densities,
    density_step,
    density_values,
    integrate_cells_per_density,
    shared_boundary_nodes,
)
from coverage_policies.exact.integrate import CellIntegrals, integrate_cells
from coverage_policies.kinds import check_positions

Bracket = Literal["derivation", "printed"]


class GradientTerms(NamedTuple):
    """The two parts of Theorem 1's gradient, each ``(N, 2)``.

    Attributes
    ----------
    interior : ``2 beta_i m_i (p_i - c_i)``, from differentiating the integrand.
    boundary : the sum over neighbours ``j`` of the line integrals over ``dV_ij``, from the
        motion of the cell boundaries.
    """

    interior: FloatArray
    boundary: FloatArray

    @property
    def total(self) -> FloatArray:
        """``interior + boundary``, ``(N, 2)``."""
        return self.interior + self.boundary


def _positive_vector(values: ArrayLike, n: int, name: str) -> FloatArray:
    a = np.array(values, dtype=float)
    if a.ndim == 0:
        a = np.full(n, float(a))
    if a.shape != (n,):
        raise ValueError(f"{name} must have shape ({n},) to match positions, got {a.shape}")
    if not (np.all(np.isfinite(a)) and np.all(a > 0)):
        raise ValueError(f"{name} must be finite and positive, got {a.tolist()}")
    return a


def _interior(
    integrals: CellIntegrals, positions: FloatArray, beta: FloatArray | float
) -> FloatArray:
    """``2 beta_i (m_i p_i - int_{V_i} q phi_i) = 2 beta_i m_i (p_i - c_i)``; ``(N, 2)``.
    Written with the first moment, so that an empty cell gives 0 without a division."""
    b = np.broadcast_to(np.asarray(beta, dtype=float), (positions.shape[0],))
    m = integrals.mass[:, None]
    return 2.0 * b[:, None] * (m * positions - integrals.first_moment)


def _mw_cells(
    p: FloatArray, alpha: FloatArray, domain: Iterable[float] | None
) -> list[CellBoundary]:
    # alpha_i |q - p_i| <= alpha_j |q - p_j|  <=>  |q - p_i| / v_i <= |q - p_j| / v_j, v = 1/alpha.
    return build_cells(p, "mw", 1.0 / alpha, domain)


def _sum_by_owner(nodes: BoundaryNodes, values: FloatArray, n: int) -> FloatArray:
    """``sum`` of ``values`` ``(Q, 2)`` times the weights, per owner robot; ``(N, 2)``."""
    wv = values * nodes.weights[:, None]
    return np.stack([np.bincount(nodes.owner, wv[:, k], minlength=n) for k in range(2)], axis=-1)


def _values_by_robot(
    densities: list[object], robots: NDArray[np.intp], q: FloatArray
) -> FloatArray:
    """``phi_{robots[k]}(q[k])`` ``(Q,)``, one evaluation per distinct density object."""
    out = np.zeros(q.shape[0])
    groups: dict[int, list[int]] = {}
    for r, d in enumerate(densities):
        groups.setdefault(id(d), []).append(r)
    for members in groups.values():
        at = np.isin(robots, members)
        if at.any():
            out[at] = density_values(densities[members[0]], q[at])
    return out


def exact_generalized_cost(
    positions: ArrayLike,
    alpha: ArrayLike,
    beta: ArrayLike,
    densities: object,
    domain: Iterable[float] | None = None,
) -> float:
    """The generalized cost (9), ``H_g = sum_i int_{V_i(alpha)} beta_i |q - p_i|^2 phi_i``,
    on exact cells.

    Parameters
    ----------
    positions : ``(N, 2)`` robot positions.
    alpha : ``(N,)`` (or a scalar) partition weights ``> 0``: ``q`` belongs to the robot with
        the least ``alpha_i |q - p_i|``. The MW cell of speeds ``v`` is ``alpha = 1 / v``.
    beta : ``(N,)`` (or a scalar) cost weights ``> 0``.
    densities : one density shared by all robots, or a list/tuple of ``N`` (``phi_i``): Gaussian
        mixtures (``weights`` ``(K,)``, ``means`` ``(K, 2)``, ``covariances`` ``(K, 2, 2)``),
        uniform densities (``value``) or real numbers.
    domain : ``(xmin, xmax, ymin, ymax)`` or a ``Domain``; the arena if None.
    """
    p = check_positions(positions)
    n = p.shape[0]
    a = _positive_vector(alpha, n, "alpha")
    b = _positive_vector(beta, n, "beta")
    dens = check_densities(densities, n)
    integrals = integrate_cells_per_density(_mw_cells(p, a, domain), dens, p)
    return float(np.sum(b * integrals.second_moment))


def generalized_gradient_terms(
    positions: ArrayLike,
    alpha: ArrayLike,
    beta: ArrayLike,
    densities: object,
    domain: Iterable[float] | None = None,
    *,
    bracket: Bracket = "derivation",
) -> GradientTerms:
    """Theorem 1's gradient of (9), split into its interior and boundary parts.

    For each neighbour ``j`` of ``i`` the boundary part integrates, along ``dV_ij``,

        alpha_i^2 (q - p_i) / |alpha_i^2 (q - p_i) - alpha_j^2 (q - p_j)|
            * (beta_i |q - p_i|^2 phi_i(q) - beta_j |q - p_j|^2 phi_j(q)).

    The first factor is ``n_i . dq/dp_i`` (17)-(19), the normal speed of the boundary. The
    bracket follows the derivation (13), where the ``j`` term carries ``phi_j``: the cell of
    ``j`` is integrated against ``phi_j``. The printed (10) has ``phi_i`` in both terms, a
    misprint that only matters for per-robot densities; ``bracket="printed"`` reproduces it
    (for comparison only; it is not the gradient).

    Parameters
    ----------
    positions, alpha, beta, densities, domain : as `exact_generalized_cost`.
    bracket : ``"derivation"`` (13), the gradient; or ``"printed"`` (10) as printed.

    Returns
    -------
    `GradientTerms` with ``interior`` and ``boundary``, each ``(N, 2)``.
    """
    if bracket not in ("derivation", "printed"):
        raise ValueError(f"bracket must be 'derivation' or 'printed', got {bracket!r}")
    p = check_positions(positions)
    n = p.shape[0]
    a = _positive_vector(alpha, n, "alpha")
    b = _positive_vector(beta, n, "beta")
    dens = check_densities(densities, n)
    cells = _mw_cells(p, a, domain)
    integrals = integrate_cells_per_density(cells, dens, p)
    interior = _interior(integrals, p, b)

    nodes = shared_boundary_nodes(cells, density_step(dens))
    i, j, q = nodes.owner, nodes.neighbor, nodes.points
    di, dj = q - p[i], q - p[j]
    ai2, aj2 = a[i] ** 2, a[j] ** 2
    # alpha_i^2 (q - p_i) - alpha_j^2 (q - p_j), arranged so that it does not cancel when
    # alpha_i ~ alpha_j (a huge circle, q far from the robots).
    normal = (ai2 - aj2)[:, None] * di + aj2[:, None] * (p[j] - p[i])
    speed = ai2[:, None] * di / np.hypot(normal[:, 0], normal[:, 1])[:, None]
    phi_i = _values_by_robot(dens, i, q)
    phi_j = phi_i if bracket == "printed" else _values_by_robot(dens, j, q)
    # (13): the j term carries phi_j (the printed (10) has phi_i there, a misprint).
    cost_i = b[i] * np.einsum("qk,qk->q", di, di) * phi_i
    cost_j = b[j] * np.einsum("qk,qk->q", dj, dj) * phi_j
    gap = cost_i - cost_j
    boundary = _sum_by_owner(nodes, speed * gap[:, None], n)
    return GradientTerms(interior, boundary)


def generalized_gradient(
    positions: ArrayLike,
    alpha: ArrayLike,
    beta: ArrayLike,
    densities: object,
    domain: Iterable[float] | None = None,
) -> FloatArray:
    """``dH_g/dp_i`` of (9) by Theorem 1 (10), boundary terms included; ``(N, 2)``.

    ``2 beta_i m_i (p_i - c_i)`` with ``m_i``, ``c_i`` the mass and centroid of ``V_i`` under
    ``phi_i``, plus the boundary integrals of `generalized_gradient_terms` (with ``phi_j`` in
    the ``j`` term, as derived in (13)). Arguments as `exact_generalized_cost`.
    """
    return generalized_gradient_terms(positions, alpha, beta, densities, domain).total


def temporal_gradient(
    positions: ArrayLike,
    speeds: ArrayLike,
    density: object,
    domain: Iterable[float] | None = None,
) -> FloatArray:
    """Corollary 1: ``dH_v/dp_i = (2 / v_i^2) m_i (p_i - c_i)`` for the temporal cost (8).

    (8) is (9) with ``alpha_i = 1 / v_i`` and ``beta_i = 1 / v_i^2`` and one density; on the
    boundary ``|q - p_i| / v_i = |q - p_j| / v_j``, so the bracket of Theorem 1 vanishes. The
    paper states the condition as ``alpha_i^2 = 1 / beta_i = v_i^2`` with ``v`` its vector of
    inverse speeds, which would read ``beta_i = v_i^2``; the cost (8) and the vanishing bracket
    need ``beta_i = alpha_i^2 = 1 / v_i^2``.

    Parameters
    ----------
    positions : ``(N, 2)``.
    speeds : ``(N,)`` maximum speeds ``v_i > 0``.
    density : one shared density (see `exact_generalized_cost`).
    domain : as `exact_generalized_cost`.

    Returns
    -------
    ``(N, 2)``, m_i and c_i over the MW cells.
    """
    p = check_positions(positions)
    v = _positive_vector(speeds, p.shape[0], "speeds")
    cells = build_cells(p, "mw", v, domain)
    return _interior(integrate_cells(cells, density, p), p, 1.0 / v**2)


def locational_gradient(
    positions: ArrayLike, density: object, domain: Iterable[float] | None = None
) -> FloatArray:
    """Corollary 2: ``dH/dp_i = 2 m_i (p_i - c_i)`` for the locational cost (7) over standard
    Voronoi cells with one density; ``(N, 2)``. Arguments as `temporal_gradient`."""
    p = check_positions(positions)
    cells = build_cells(p, "voronoi", None, domain)
    return _interior(integrate_cells(cells, density, p), p, 1.0)


def heterogeneous_gradient(
    positions: ArrayLike, densities: object, domain: Iterable[float] | None = None
) -> FloatArray:
    """Corollary 3: (9) with ``alpha = beta = 1`` and per-robot densities; ``(N, 2)``.

    ``2 m_i (p_i - c_i) + sum_j int_{dV_ij} (q - p_i) |q - p_i|^2 / |p_j - p_i|
    (phi_i(q) - phi_j(q)) dq`` over standard Voronoi cells, ``m_i``, ``c_i`` under ``phi_i``.

    Parameters
    ----------
    positions : ``(N, 2)``.
    densities : a list/tuple of ``N`` densities, or one shared (then the boundary term is 0
        and this is Corollary 2).
    domain : as `exact_generalized_cost`.
    """
    p = check_positions(positions)
    n = p.shape[0]
    dens = check_densities(densities, n)
    cells = build_cells(p, "voronoi", None, domain)
    interior = _interior(integrate_cells_per_density(cells, dens, p), p, 1.0)
    nodes = shared_boundary_nodes(cells, density_step(dens))
    i, j, q = nodes.owner, nodes.neighbor, nodes.points
    di = q - p[i]
    phi_gap = _values_by_robot(dens, i, q) - _values_by_robot(dens, j, q)
    dist = np.hypot(*(p[j] - p[i]).T)
    scale = np.einsum("qk,qk->q", di, di) / dist * phi_gap
    return interior + _sum_by_owner(nodes, di * scale[:, None], n)
