"""Exact (gridless) cells and their density integrals.

Cells (MW, power, Voronoi) on a rectangle are represented by their boundaries, oriented line
segments and circular arcs (`CellBoundary`); masses, centroids and second moments of uniform
and Gaussian-mixture densities follow from Green's theorem along them.
"""

from coverage_policies.exact.boundary import Arc, CellBoundary, Segment
from coverage_policies.exact.cells import build_cells, mw_cells, power_cells, voronoi_cells
from coverage_policies.exact.integrate import CellIntegrals, integrate_cells
from coverage_policies.exact.moments import (
    centroids,
    exact_cell_integrals,
    exact_cell_moments,
    exact_cost,
)

__all__ = [
    "Arc",
    "CellBoundary",
    "CellIntegrals",
    "Segment",
    "build_cells",
    "centroids",
    "exact_cell_integrals",
    "exact_cell_moments",
    "exact_cost",
    "integrate_cells",
    "mw_cells",
    "power_cells",
    "voronoi_cells",
]
