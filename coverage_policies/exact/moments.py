"""Exact cell masses, centroids and coverage costs: cells by `build_cells`, integrals by
Green's theorem (`integrate_cells`)."""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.exact.cells import build_cells
from coverage_policies.exact.integrate import CellIntegrals, integrate_cells
from coverage_policies.kinds import CELL_KINDS, CellKind, check_positions, check_weights

#: A cell whose mass is below this fraction of the total counts as empty for its centroid.
EMPTY_MASS = 1e-13


def exact_cell_integrals(
    positions: ArrayLike,
    density: object,
    kind: CellKind,
    weights: ArrayLike | None = None,
    domain: Iterable[float] | None = None,
) -> CellIntegrals:
    """Mass, first moments and second moments about the robots of every exact cell.

    Parameters
    ----------
    positions : ``(N, 2)`` robot positions.
    density : a Gaussian mixture (an object with ``weights`` ``(K,)``, ``means`` ``(K, 2)``,
        ``covariances`` ``(K, 2, 2)``: ``phi = sum_k w_k N(mu_k, Sigma_k)``), an object with
        ``uniform_value`` (or ``value``), or a real number (uniform).
    kind : ``"voronoi"``, ``"power"`` (``weights`` = ``w_i``) or ``"mw"`` (``weights`` =
        speeds ``v_i``).
    domain : ``(xmin, xmax, ymin, ymax)`` or a ``Domain``; the arena if None.

    Returns
    -------
    `CellIntegrals` with ``mass`` ``(N,)``, ``first_moment`` ``(N, 2)`` and
    ``second_moment`` ``(N,)`` = ``int_{V_i} |q - p_i|^2 phi``.
    """
    p = check_positions(positions)
    cells = build_cells(p, kind, weights, domain)
    return integrate_cells(cells, density, p)


def centroids(integrals: CellIntegrals, positions: ArrayLike) -> FloatArray:
    """Centroids ``(N, 2)``; an empty cell (mass ~ 0) gets its robot's position."""
    p = np.array(positions, dtype=float)
    mass = integrals.mass
    total = float(np.abs(mass).sum())
    full = mass > EMPTY_MASS * total
    safe = np.where(full, mass, 1.0)[:, None]
    return np.where(full[:, None], integrals.first_moment / safe, p)


def exact_cell_moments(
    positions: ArrayLike,
    density: object,
    kind: CellKind,
    weights: ArrayLike | None = None,
    domain: Iterable[float] | None = None,
) -> tuple[FloatArray, FloatArray]:
    """Mass ``(N,)`` and centroid ``(N, 2)`` of every exact cell (arguments as
    `exact_cell_integrals`). Empty cells have mass 0 and their robot's position as centroid."""
    p = check_positions(positions)
    integrals = exact_cell_integrals(p, density, kind, weights, domain)
    mass = np.where(integrals.mass > 0, integrals.mass, 0.0)
    return mass, centroids(integrals, p)


def exact_cost(
    positions: ArrayLike,
    density: object,
    kind: CellKind,
    weights: ArrayLike | None = None,
    domain: Iterable[float] | None = None,
) -> float:
    """The coverage cost of the partition ``kind``, exactly.

    - ``"voronoi"``: locational cost (7), ``sum_i int_{V_i} |q - p_i|^2 phi``;
    - ``"power"``: ``H_p = sum_i int_{V_i} (|q - p_i|^2 - w_i^2) phi``;
    - ``"mw"``: temporal cost (8), ``H_v = sum_i int_{V_i} |q - p_i|^2 / v_i^2 phi``.
    """
    p = check_positions(positions)
    w = check_weights(kind, weights, p.shape[0], kinds=CELL_KINDS)
    integrals = exact_cell_integrals(p, density, kind, w, domain)
    if kind == "mw":
        return float(np.sum(integrals.second_moment / w**2))
    return float(np.sum(integrals.second_moment - w**2 * integrals.mass))
