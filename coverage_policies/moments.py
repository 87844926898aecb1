"""Public entry point: mass and centroid of every robot's cell."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coverage_policies.densities import Density, as_density
from coverage_policies.domain import PAPER_RESOLUTION, Domain
from coverage_policies.kinds import CELL_KINDS, CellKind, check_kind, check_positions
from coverage_policies.partitions import grid_partitioner, score_coefficients


def cell_moments(
    positions: ArrayLike,
    density: Density | object,
    *,
    kind: CellKind,
    weights: ArrayLike | None = None,
    domain: Domain | Sequence[float] | None = None,
    resolution: Sequence[int] = PAPER_RESOLUTION,
    method: Literal["grid", "exact"] = "grid",
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Mass ``m_i = int_{V_i} phi`` and centroid ``c_i`` of each robot's cell.

    Parameters
    ----------
    positions : (N, 2) robot positions, inside ``domain``.
    density : a density object of this package or any vectorised callable ``phi(x, y)``.
    kind : "voronoi" (standard cells, (1)), "power" (||q - p_i||^2 - w_i^2) or "mw"
        (multiplicatively weighted, ||q - p_i|| / v_i, (3)).
    weights : (N,) the power weights w_i for "power", the maximum speeds v_i > 0 for "mw";
        ignored for "voronoi".
    domain : `Domain` or (xmin, xmax, ymin, ymax); the arena by default.
    resolution : (rows, cols) of the grid for method "grid"; the paper's (400, 640).
    method : "grid" labels pixel centres (midpoint rule; at 400 x 640 cell masses differ
        from the exact ones by about 1e-3 relative, up to 9e-3 on small cells, mostly from
        pixels cut by a cell boundary); "exact" integrates over the exact cell geometry.

    Returns
    -------
    mass : (N,)
    centroid : (N, 2); a cell without mass (empty, or zero density) gets the robot's own
        position, so the controllers' ``p_i - c_i`` is 0 there.

    The grid and the density's pixel values are cached per (domain, resolution, density
    object), so repeated calls with the same density object only repartition.
    """
    dom = Domain.from_any(domain)
    p = check_positions(positions, dom)
    check_kind(kind, CELL_KINDS)
    a, b = score_coefficients(kind, p.shape[0], weights)
    if method == "grid":
        part = grid_partitioner(density, dom, resolution).partition_scores(p, a, b)
        return part.mass, part.centroid
    if method == "exact":
        # Imported here: the exact geometry is loaded only by those who ask for it.
        from coverage_policies.exact import exact_cell_moments

        w = None if weights is None or kind == "voronoi" else np.asarray(weights, dtype=float)
        mass, centroid = exact_cell_moments(p, as_density(density), kind, w, dom)
        return np.asarray(mass, dtype=float), np.asarray(centroid, dtype=float)
    raise ValueError(f"method must be 'grid' or 'exact', got {method!r}")
