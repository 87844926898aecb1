"""Graph Laplacians and neighbour queries of Robotarium scripts (``rps.utilities.graph``).

Every Laplacian is ``L = D - A`` of a simple undirected graph: symmetric, integer-valued floats,
rows summing to zero. The random graphs draw from numpy's global state in the classic
reference's order by default (``np.random.seed`` reproduces the reference's graphs); the keyword
``rng`` (seed or Generator) is the opt-in. V2.0.0's names ``completeGL``, ``cycleGL``,
``lineGL`` are here too; the V2.0.0 module is :mod:`robotarium_sim.v2.utilities.graph`.

Unlike the reference, ``topological_neighbors`` does not overwrite the diagonal of ``L`` (the
classic one does; V2.0.0 copies the row, as here), agent indices are range-checked exactly, and
the degenerate sizes (``N < 3`` for a cycle, ``N = 1`` for a line) give the Laplacian of the
simple graph they reduce to (the classic reference returns matrices whose rows do not sum to
zero there, e.g. ``cycle_GL(2) = [[2, -1], [-1, 2]]``; V2.0.0 refuses them).
"""

from __future__ import annotations

import numpy as np

from robotarium_sim import validation
from robotarium_sim.utilities.random_draws import RandomLike, RandomSource, random_source

__all__ = [
    "completeGL",
    "cycleGL",
    "cycle_GL",
    "delta_disk_neighbors",
    "lineGL",
    "np",
    "randomGL",
    "random_connectedGL",
    "topological_neighbors",
]


def _laplacian_from_edges(n: int, rows: np.ndarray, cols: np.ndarray) -> np.ndarray:
    """Laplacian of the simple graph on ``n`` nodes with undirected edges ``(rows[k], cols[k])``."""
    adjacency = np.zeros((n, n))
    adjacency[rows, cols] = 1.0
    adjacency[cols, rows] = 1.0
    return np.diag(adjacency.sum(axis=1)) - adjacency


def cycle_GL(N: int) -> np.ndarray:
    """Laplacian of the cycle ``0 - 1 - ... - (N-1) - 0``.

    Returns
    -------
    numpy.ndarray, shape (N, N)
        Every node has degree 2 for ``N >= 3``; ``N = 2`` gives the single edge and ``N = 1``
        the isolated node.
    """
    n = validation.count("N", N, positive=True)
    nodes = np.arange(n)
    following = (nodes + 1) % n
    keep = nodes != following  # N = 1: no self-loop
    return _laplacian_from_edges(n, nodes[keep], following[keep])


#: The V2 simulator's name for :func:`cycle_GL`.
cycleGL = cycle_GL


def lineGL(N: int) -> np.ndarray:
    """Laplacian of the path ``0 - 1 - ... - (N-1)``.

    Returns
    -------
    numpy.ndarray, shape (N, N)
        End nodes have degree 1, interior nodes 2 (``N = 1``: a zero matrix).
    """
    n = validation.count("N", N, positive=True)
    nodes = np.arange(n - 1)
    return _laplacian_from_edges(n, nodes, nodes + 1)


def completeGL(N: int) -> np.ndarray:
    """Laplacian ``N I - 1 1^T`` of the complete graph on ``N`` nodes, shape ``(N, N)``."""
    n = validation.count("N", N, positive=True)
    return n * np.eye(n) - np.ones((n, n))


def _random_extra_edges(
    draws: RandomSource, laplacian: np.ndarray, count: int
) -> tuple[np.ndarray, np.ndarray]:
    """Up to ``count`` distinct non-edges of ``laplacian`` drawn uniformly, as index arrays.

    The candidates are the strict upper triangle's zeros in row-major order and the chosen ones
    the first of one permutation of them, the reference's draw.
    """
    rows, cols = np.nonzero(np.triu(laplacian == 0, k=1))
    take = min(count, rows.size)
    chosen = draws.permutation(rows.size)[:take]
    return rows[chosen], cols[chosen]


def random_connectedGL(v: int, e: int, *, rng: RandomLike = None) -> np.ndarray:
    """Laplacian of a random connected graph with ``v`` nodes and ``(v - 1) + e`` edges.

    A random spanning tree (node ``i`` joins a uniformly drawn node ``j < i``) is extended by
    ``e`` further edges drawn uniformly from the missing ones (fewer if the graph fills up).

    Parameters
    ----------
    v : int
        Number of nodes, positive.
    e : int
        Number of edges beyond the spanning tree, non-negative.
    rng : None, int, numpy.random.Generator or numpy.random.RandomState, keyword-only
        ``None`` (default) draws from numpy's global state as the reference does (one integer
        per node, then one permutation if ``e > 0``); a seed or Generator is the opt-in.

    Returns
    -------
    numpy.ndarray, shape (v, v)
    """
    n = validation.count("v", v, positive=True)
    extra = validation.count("e", e)
    draws = random_source(rng)
    children = np.arange(1, n)
    # One scalar draw per node, in order, as the reference (a vectorised draw may differ).
    parents = np.array([int(draws.randint(0, i)) for i in children], dtype=int)
    tree = _laplacian_from_edges(n, children, parents)
    if extra == 0 or n < 3:
        return tree  # no permutation drawn, as the reference (nothing is missing below 3)
    rows, cols = _random_extra_edges(draws, tree, extra)
    return tree + _laplacian_from_edges(n, rows, cols)


def randomGL(v: int, e: int, *, rng: RandomLike = None) -> np.ndarray:
    """Laplacian of a random graph with ``v`` nodes and ``min(e, v (v - 1) / 2)`` edges.

    The edges are drawn uniformly without replacement; the graph may be disconnected.

    Parameters
    ----------
    v : int
        Number of nodes, positive.
    e : int
        Number of edges, non-negative.
    rng : None, int, numpy.random.Generator or numpy.random.RandomState, keyword-only
        ``None`` (default) draws from numpy's global state as the classic reference does (one
        permutation of the ``v (v - 1) / 2`` pairs, even for ``e = 0``); a seed or Generator is
        the opt-in.

    Returns
    -------
    numpy.ndarray, shape (v, v)
    """
    n = validation.count("v", v, positive=True)
    count = validation.count("e", e)
    draws = random_source(rng)
    rows, cols = _random_extra_edges(draws, np.zeros((n, n)), count)
    return _laplacian_from_edges(n, rows, cols)


def topological_neighbors(L: np.ndarray, agent: int) -> np.ndarray:
    """Neighbours of ``agent`` in the graph of Laplacian ``L`` (nonzero off-diagonal entries).

    Parameters
    ----------
    L : numpy.ndarray, shape (N, N)
        Graph Laplacian; not modified.
    agent : int
        Node index in ``[0, N - 1]``.

    Returns
    -------
    numpy.ndarray of int, shape (M,)
        Indices of the neighbours, ascending.
    """
    lap = np.asarray(L)
    if lap.ndim != 2 or lap.shape[0] != lap.shape[1]:
        raise ValueError(f"L must be a square (N, N) array; got shape {lap.shape}")
    i = validation.index("agent", agent, lap.shape[0])
    row = lap[i] != 0
    row[i] = False
    return np.flatnonzero(row)


def delta_disk_neighbors(poses: np.ndarray, agent: int, delta: float) -> np.ndarray:
    """Robots within distance ``delta`` (inclusive) of ``agent``, the agent itself excluded.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N) or (2, N)
        Robot poses ``[x; y; theta]`` or positions ``[x; y]``.
    agent : int
        Robot index in ``[0, N - 1]``.
    delta : float
        Radius, metres, non-negative.

    Returns
    -------
    numpy.ndarray of int, shape (M,)
        Indices of the robots in the disk, ascending.
    """
    x = validation.real_matrix("poses", poses, (3, 2), finite=False)
    i = validation.index("agent", agent, x.shape[1])
    radius = validation.real("delta", delta, nonnegative=True)
    near = np.linalg.norm(x[:2] - x[:2, i : i + 1], axis=0) <= radius
    near[i] = False
    return np.flatnonzero(near)
