"""V2.0.0's ``rps.utilities.graph``: Laplacians of fixed and random graphs, neighbour queries.

Exactly the reference module's public functions (and its ``np``). ``random_connectedGL``,
``delta_disk_neighbors`` and ``topological_neighbors`` are the shared ones of
:mod:`robotarium_sim.utilities.graph` (same draws from numpy's global state as V2.0.0); the
functions whose V2.0.0 form differs are defined here: ``completeGL``, ``cycleGL`` and ``lineGL``
take ``n`` and refuse the sizes V2.0.0 refuses (``cycleGL`` needs ``n >= 3``, ``lineGL``
``n >= 2``), and ``randomGL`` draws nothing when no edge is asked for.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robotarium_sim.utilities import graph as _shared
from robotarium_sim.utilities.graph import (
    delta_disk_neighbors,
    random_connectedGL,
    topological_neighbors,
)
from robotarium_sim.utilities.random_draws import RandomLike

__all__ = [
    "completeGL",
    "cycleGL",
    "delta_disk_neighbors",
    "lineGL",
    "np",
    "randomGL",
    "random_connectedGL",
    "topological_neighbors",
]


def _size(n: Any, smallest: int) -> int:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise TypeError(f"n must be an integer; got {type(n).__name__}")
    if n < smallest:
        raise ValueError(f"n must be at least {smallest}; got {n}")
    return int(n)


def completeGL(n: int) -> np.ndarray:
    """Laplacian ``n I - 1 1^T`` of the complete graph on ``n >= 1`` nodes, shape ``(n, n)``."""
    return _shared.completeGL(_size(n, 1))


def cycleGL(n: int) -> np.ndarray:
    """Laplacian of the cycle ``0 - 1 - ... - (n-1) - 0`` on ``n >= 3`` nodes, shape ``(n, n)``."""
    return _shared.cycle_GL(_size(n, 3))


def lineGL(n: int) -> np.ndarray:
    """Laplacian of the path ``0 - 1 - ... - (n-1)`` on ``n >= 2`` nodes, shape ``(n, n)``."""
    return _shared.lineGL(_size(n, 2))


def randomGL(v: int, e: int, *, rng: RandomLike = None) -> np.ndarray:
    """Laplacian of a random graph with ``v`` nodes and ``min(e, v (v - 1) / 2)`` edges.

    As :func:`robotarium_sim.utilities.graph.randomGL`, except that, as V2.0.0, nothing is
    drawn when no edge is asked for (``e = 0`` or ``v = 1``).

    Returns
    -------
    numpy.ndarray, shape (v, v)
    """
    no_edges = (isinstance(e, (int, np.integer)) and e == 0) or (
        isinstance(v, (int, np.integer)) and v == 1
    )
    if no_edges:
        # The graph is empty whatever is drawn: draw from a throwaway source, not the caller's.
        return _shared.randomGL(v, e, rng=np.random.default_rng(0))
    return _shared.randomGL(v, e, rng=rng)
