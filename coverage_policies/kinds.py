"""The partition kinds, and the checks of what every partition takes: grid and exact alike.

============  =========================  ===========================================
kind          owner of q                 weights (``(N,)``, one per robot)
============  =========================  ===========================================
``voronoi``   min ||q - p_i||            none (ignored)
``power``     min ||q - p_i||^2 - w_i^2  power weights w_i, m, any sign
``mw``        min ||q - p_i|| / v_i      maximum speeds v_i > 0, m/s
``general``   min alpha_i ||q - p_i||    alpha_i > 0 of (9) (the grid only)
============  =========================  ===========================================

`CELL_KINDS` are the kinds with cells of their own in every method (grid and exact geometry,
the policies, the figures); ``general`` is the grid's form of (9) (the exact form is
`coverage_policies.gradients`).

The contract of the checks, the same for the grid (`coverage_policies.partitions`) and the
exact geometry (`coverage_policies.exact`):

- `check_positions`: a float ``(N, 2)`` array, N >= 1, finite. The partitions themselves
  (`GridPartitioner.partition`, the grid costs, `coverage_policies.exact.build_cells` and the
  exact moments) take robots anywhere in the plane: a robot outside the domain owns the part
  of the domain its score gives it, possibly none (a mirror image across an edge is the usual
  use). Entry points that promise robots inside the domain check it by passing the domain
  (`coverage_policies.cell_moments`, for both methods: inside up to 1e-9 of the domain's
  size, so a point on the boundary up to rounding counts as inside); the policies clip
  robots a little outside into it first (`coverage_policies.policies.clip_to_domain`).
- `check_weights`: an ``(N,)`` array, finite, positive for ``mw`` and ``general``; never
  broadcast from a scalar (equal weights give the Voronoi partition, and a lone number is
  more likely a missing per-robot array than a wish); ignored for ``voronoi`` (zeros).

The errors are ValueErrors that name the argument, with one wording on both paths.
"""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.domain import Domain

#: Every partition kind (the grid's).
PartitionKind = Literal["voronoi", "power", "mw", "general"]
KINDS: tuple[str, ...] = ("voronoi", "power", "mw", "general")

#: The kinds with cells of their own in every method: exact geometry, policies, figures.
CellKind = Literal["voronoi", "power", "mw"]
CELL_KINDS: tuple[str, ...] = ("voronoi", "power", "mw")

#: What each kind's weights are, for messages.
WEIGHT_MEANINGS: dict[str, str] = {"power": "power weights", "mw": "speeds", "general": "alpha"}

#: Kinds whose weights must be positive.
POSITIVE_WEIGHTS: tuple[str, ...] = ("mw", "general")


def check_kind(kind: object, kinds: tuple[str, ...] = KINDS) -> str:
    """``kind`` if it is one of ``kinds``, else ValueError naming them."""
    if not isinstance(kind, str) or kind not in kinds:
        raise ValueError(f"kind must be one of {kinds}, got {kind!r}")
    return kind


def check_positions(
    positions: ArrayLike, domain: Domain | None = None, *, name: str = "positions"
) -> FloatArray:
    """Robot positions as a float ``(N, 2)`` array (module docstring: the contract).

    Parameters
    ----------
    positions : array_like, shape (N, 2)
    domain : Domain, optional
        When given, every position must lie in it (tolerance 1e-9 of its size).
    name : str
        The argument named in errors.

    Returns
    -------
    numpy.ndarray, shape (N, 2)
        A new array (the caller may write into it).
    """
    p = np.array(positions, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or p.shape[0] < 1:
        raise ValueError(f"{name} must have shape (N, 2) with N >= 1, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be finite")
    if domain is not None:
        tol = 1e-9 * max(domain.width, domain.height)
        outside = ~domain.contains(p, tol=tol)
        if np.any(outside):
            i = int(np.flatnonzero(outside)[0])
            raise ValueError(
                f"{name}[{i}] = {p[i].tolist()} lies outside the domain "
                f"{domain.as_tuple()} ({int(outside.sum())} of {p.shape[0]} outside)"
            )
    return p


def check_weights(
    kind: str,
    weights: ArrayLike | None,
    n: int,
    *,
    name: str = "weights",
    kinds: tuple[str, ...] = KINDS,
) -> FloatArray:
    """The weights of ``n`` robots for ``kind`` (module docstring: the contract).

    Parameters
    ----------
    kind : str
        One of ``kinds``.
    weights : array_like, shape (n,), or None
        Required for every kind but ``voronoi``, which ignores them.
    n : int
        Number of robots.
    name : str
        The argument named in errors.
    kinds : tuple of str
        The kinds the caller takes (`KINDS` or `CELL_KINDS`).

    Returns
    -------
    numpy.ndarray, shape (n,)
        A new float array; zeros for ``voronoi``.
    """
    check_kind(kind, kinds)
    if kind == "voronoi":
        return np.zeros(n)
    what = f"the {WEIGHT_MEANINGS[kind]}"
    if weights is None:
        raise ValueError(f"{name} are required for kind {kind!r} ({what}, shape ({n},))")
    w = np.array(weights, dtype=float)
    if w.shape != (n,):
        raise ValueError(
            f"{name} must have shape ({n},) to match the {n} positions, got shape {w.shape}"
        )
    if not np.all(np.isfinite(w)):
        raise ValueError(f"{name} must be finite, got {w.tolist()}")
    if kind in POSITIVE_WEIGHTS and np.any(w <= 0):
        raise ValueError(f"{name} must be positive for kind {kind!r} ({what}), got {w.tolist()}")
    return w
