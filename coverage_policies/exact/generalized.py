"""Per-robot densities on exact cells, and quadrature along the boundaries robots share.

The generalized cost (9) integrates each cell against its own robot's density ``phi_i``; its
gradient (Theorem 1) adds line integrals over the boundary pieces cell ``i`` shares with each
neighbour ``j``. Both build on the cells of `coverage_policies.exact.cells` and the Green's
theorem integrator of `coverage_policies.exact.integrate`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.exact import curves
from coverage_policies.exact.boundary import CellBoundary
from coverage_policies.exact.integrate import (
    GAUSS_STEP,
    MAX_TURN,
    NODES,
    CellIntegrals,
    Mixture,
    as_mixture_or_value,
    integrate_cells,
)

_X, _W = np.polynomial.legendre.leggauss(NODES)


def check_densities(densities: object, n: int) -> list[object]:
    """One density per robot: a list/tuple of ``n`` densities, or one density shared by all.

    Each entry must be readable by `coverage_policies.exact.integrate.as_mixture_or_value`
    (a Gaussian mixture, a uniform density or a real number); a shared density is repeated
    (the same object, so it is integrated once).
    """
    if isinstance(densities, (list, tuple)):
        if len(densities) != n:
            raise ValueError(
                f"densities must hold {n} densities, one per robot, got {len(densities)}"
            )
        out = list(densities)
    else:
        out = [densities] * n
    for i, d in enumerate(out):
        try:
            as_mixture_or_value(d)
        except (TypeError, ValueError) as exc:
            raise type(exc)(f"densities[{i}]: {exc}") from None
    return out


def integrate_cells_per_density(
    cells: Sequence[CellBoundary], densities: Sequence[object], positions: ArrayLike
) -> CellIntegrals:
    """Mass, first and second moments of each cell ``i`` against its own density ``phi_i``.

    Parameters
    ----------
    cells : one `CellBoundary` per robot, in robot order (``N``).
    densities : ``N`` densities (see `check_densities`); robots sharing one density object are
        integrated in one pass.
    positions : ``(N, 2)``, the points the second moments are taken about.

    Returns
    -------
    `CellIntegrals`: ``mass`` ``(N,)`` ``int_{V_i} phi_i``, ``first_moment`` ``(N, 2)``
    ``int_{V_i} q phi_i``, ``second_moment`` ``(N,)`` ``int_{V_i} |q - p_i|^2 phi_i``.
    """
    n = len(cells)
    if len(densities) != n:
        raise ValueError(f"densities must hold {n} densities to match cells, got {len(densities)}")
    mass = np.zeros(n)
    first = np.zeros((n, 2))
    second = np.zeros(n)
    groups: dict[int, list[int]] = {}
    for i, d in enumerate(densities):
        groups.setdefault(id(d), []).append(i)
    if any(c.robot != r for r, c in enumerate(cells)):
        raise ValueError("cells must be in robot order: cells[i].robot == i")
    p = np.array(positions, dtype=float)
    if p.shape != (n, 2):
        raise ValueError(f"positions must have shape ({n}, 2) to match cells, got {p.shape}")
    for members in groups.values():
        # The integrator indexes by CellBoundary.robot: renumber the group's cells 0..k-1.
        subset = [replace(cells[r], robot=k) for k, r in enumerate(members)]
        part = integrate_cells(subset, densities[members[0]], p[members])
        mass[members] = part.mass
        first[members] = part.first_moment
        second[members] = part.second_moment
    return CellIntegrals(mass, first, second)


def density_values(density: object, q: FloatArray) -> FloatArray:
    """Pointwise values ``(...)`` of a density at points ``q`` ``(..., 2)``.

    Evaluated from the same parameters the Green's-theorem integrator reads
    (`as_mixture_or_value`), so line and area integrals see one and the same function.
    """
    dens = as_mixture_or_value(density)
    if not isinstance(dens, Mixture):
        return np.full(q.shape[:-1], dens)
    out = np.zeros(q.shape[:-1])
    for wk, mu, cov in zip(dens.weights, dens.means, dens.covariances, strict=True):
        inv = np.linalg.inv(cov)
        d = q - mu
        quad = inv[0, 0] * d[..., 0] ** 2 + 2.0 * inv[0, 1] * d[..., 0] * d[..., 1]
        quad = quad + inv[1, 1] * d[..., 1] ** 2
        out += wk / (2.0 * math.pi * math.sqrt(np.linalg.det(cov))) * np.exp(-0.5 * quad)
    return out


def density_step(densities: Sequence[object]) -> float:
    """Longest quadrature sub-interval for these densities: `GAUSS_STEP` of the smallest
    standard deviation of any mixture component (inf if all are uniform)."""
    step = math.inf
    for d in densities:
        dens = as_mixture_or_value(d)
        if isinstance(dens, Mixture):
            sd = math.sqrt(float(np.linalg.eigvalsh(dens.covariances).min()))
            step = min(step, GAUSS_STEP * sd)
    return step


class BoundaryNodes(NamedTuple):
    """Gauss-Legendre nodes on the boundary pieces between two robots' cells.

    Attributes
    ----------
    owner : ``(Q,)`` robot ``i`` whose cell the piece bounds.
    neighbor : ``(Q,)`` robot ``j`` on the other side.
    points : ``(Q, 2)`` nodes ``q``.
    weights : ``(Q,)`` arclength weights: ``sum f(q) w ~ int f ds`` along the pieces.
    """

    owner: IntArray
    neighbor: IntArray
    points: FloatArray
    weights: FloatArray


def shared_boundary_nodes(
    cells: Sequence[CellBoundary], max_step: float = math.inf
) -> BoundaryNodes:
    """Quadrature nodes on every piece with a robot (not a domain edge) on its other side.

    Each piece is cut into sub-intervals no longer than ``max_step`` (and, on arcs, turning
    at most `MAX_TURN`), with `NODES` Gauss-Legendre nodes each. A boundary shared by ``i``
    and ``j`` appears twice, once in each cell (with owner and neighbour swapped).
    """
    if not max_step > 0:
        raise ValueError(f"max_step must be positive, got {max_step!r}")
    own, nbr, anchor, tangent, kappa, start, stop = [], [], [], [], [], [], []
    for c in cells:
        inner = c.neighbor >= 0
        own.append(np.full(int(inner.sum()), c.robot, dtype=np.intp))
        nbr.append(c.neighbor[inner].astype(np.intp))
        anchor.append(c.anchor[inner])
        tangent.append(c.tangent[inner])
        kappa.append(c.curvature[inner])
        start.append(c.start[inner])
        stop.append(c.stop[inner])
    if not own:
        z = np.zeros(0, dtype=np.intp)
        return BoundaryNodes(z, z.copy(), np.zeros((0, 2)), np.zeros(0))
    own_a, nbr_a = np.concatenate(own), np.concatenate(nbr)
    anchor_a, tangent_a = np.concatenate(anchor), np.concatenate(tangent)
    kappa_a, start_a, stop_a = np.concatenate(kappa), np.concatenate(start), np.concatenate(stop)
    length = stop_a - start_a
    with np.errstate(divide="ignore"):
        step = np.minimum(max_step, MAX_TURN / np.abs(kappa_a))
    count = np.maximum(1, np.ceil(length / step)).astype(np.intp)
    rep = np.repeat(np.arange(own_a.size), count)
    sub = np.arange(rep.size) - (np.cumsum(count) - count)[rep]
    h = (length / count)[rep]
    left = start_a[rep] + sub * h
    s = (left[:, None] + 0.5 * h[:, None] * (1.0 + _X[None, :])).ravel()
    w = (0.5 * h[:, None] * _W[None, :]).ravel()
    idx = np.repeat(rep, NODES)
    q = curves.points(anchor_a[idx], tangent_a[idx], kappa_a[idx], s)
    return BoundaryNodes(own_a[idx], nbr_a[idx], q, w)
