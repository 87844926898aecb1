"""Random initial poses of Robotarium scripts: the classic grid draw and V2.0.0's rejection
sampler and charger slots (re-exported by :mod:`robotarium_sim.utilities.misc`).

``generate_initial_conditions`` draws from a :class:`numpy.random.Generator` (``rng``); the
V2.0.0 helpers draw from numpy's global random state (Python's :mod:`random` for the charger
slots) in the reference's order by default, ``rng=`` (seed or Generator) being the opt-in.
"""

from __future__ import annotations

import math
import numbers
import random

import numpy as np

from robotarium_sim import validation
from robotarium_sim.utilities.random_draws import RandomLike, RandomSource, random_source

RngLike = int | np.random.Generator | None

#: Attempts of the rejection sampler of :func:`generate_random_poses`, as in the reference.
RANDOM_POSE_ATTEMPTS = 10000

# Relative slack when counting how many grid steps fit in a length: 1.2 / 0.4 is 2.9999999999999996
# in floating point, and 4 points 0.4 m apart do fit in 1.2 m.
_GRID_SLACK = 1e-9


def as_generator(rng: RngLike, name: str = "rng") -> np.random.Generator:
    """Turn ``None``, an integer seed or a Generator into a :class:`numpy.random.Generator`.

    ``None`` gives a generator seeded from fresh OS entropy (not reproducible); an integer seed
    or an existing generator makes the caller's draws reproducible.
    """
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None:
        return np.random.default_rng()
    if isinstance(rng, numbers.Integral) and not isinstance(rng, bool):
        if rng < 0:
            raise ValueError(f"{name} seed must be non-negative; got {rng}")
        return np.random.default_rng(int(rng))
    raise TypeError(
        f"{name} must be None, a non-negative int seed or a numpy.random.Generator; "
        f"got {type(rng).__name__}"
    )


def generate_initial_conditions(
    N: int,
    spacing: float = 0.3,
    width: float = 3,
    height: float = 1.8,
    *,
    rng: RngLike = None,
) -> np.ndarray:
    """Random, well-separated poses on a grid centred on the arena.

    The candidate positions are a grid of pitch ``spacing`` centred on the origin with as many
    points as fit in ``width x height`` (``floor(width / spacing) + 1`` columns, likewise rows);
    ``N`` distinct grid points are drawn without replacement and each gets a heading drawn
    uniformly from ``[-pi, pi)``.

    Parameters
    ----------
    N : int
        Number of robots (0 gives an empty ``(3, 0)`` array).
    spacing : float
        Minimum distance between any two positions, metres.
    width, height : float
        Size of the area, metres, centred on ``(0, 0)``.
    rng : None, int or numpy.random.Generator, keyword-only
        Source of randomness; the same seed gives the same poses.

    Returns
    -------
    numpy.ndarray, shape (3, N)
        Rows ``[x; y; theta]``.

    Raises
    ------
    ValueError
        If ``N`` points at ``spacing`` do not fit on the grid, or an argument is out of range.
    """
    n = validation.count("N", N)
    step = validation.real("spacing", spacing, positive=True)
    w = validation.real("width", width, positive=True)
    h = validation.real("height", height, positive=True)
    gen = as_generator(rng)

    nx = math.floor(w / step * (1 + _GRID_SLACK)) + 1
    ny = math.floor(h / step * (1 + _GRID_SLACK)) + 1
    capacity = nx * ny
    if n > capacity:
        raise ValueError(
            f"cannot place N={n} robots at spacing={step} m in a {w} x {h} m area: "
            f"a grid at that spacing holds at most {capacity} ({nx} x {ny})"
        )

    cells = gen.choice(capacity, size=n, replace=False)
    column, row = np.divmod(cells, ny)
    poses = np.empty((3, n))
    poses[0] = (column - 0.5 * (nx - 1)) * step
    poses[1] = (row - 0.5 * (ny - 1)) * step
    poses[2] = gen.uniform(-np.pi, np.pi, size=n)
    return poses


def generate_random_positions(
    N: int,
    spacing: float = 0.5,
    width: float = 3.0,
    height: float = 1.8,
    *,
    rng: RandomLike | RandomSource = None,
    max_attempts: int = RANDOM_POSE_ATTEMPTS,
) -> np.ndarray:
    """Random positions at least ``spacing`` apart in a ``width x height`` rectangle (V2.0.0).

    Rejection sampling, as the reference: each attempt draws a candidate uniformly in the
    rectangle centred on the origin (x first, then y) and keeps it if it is at least ``spacing``
    from every kept one, until ``N`` are kept or ``max_attempts`` candidates were drawn.

    Parameters
    ----------
    N : int
        Number of positions, positive.
    spacing : float
        Minimum centre-to-centre distance, metres (inclusive).
    width, height : float
        Size of the rectangle, metres.
    rng : None, int, numpy.random.Generator or numpy.random.RandomState, keyword-only
        ``None`` (default) draws from numpy's global state exactly as the reference does, so
        ``np.random.seed(s)`` gives the reference's positions; a seed or Generator is the opt-in.
    max_attempts : int, keyword-only
        Candidates drawn before giving up (the reference's 10000).

    Returns
    -------
    numpy.ndarray, shape (2, N)
        Rows ``[x; y]``.

    Raises
    ------
    ValueError
        If ``N`` exceeds ``floor(width * height / spacing**2)`` (the reference's feasibility
        bound) or an argument is out of range.
    RuntimeError
        If ``N`` positions were not found within ``max_attempts`` candidates.
    """
    n = validation.count("N", N, positive=True)
    step = validation.real("spacing", spacing, positive=True)
    w = validation.real("width", width, positive=True)
    h = validation.real("height", height, positive=True)
    attempts = validation.count("max_attempts", max_attempts, positive=True)
    draws = random_source(rng)
    capacity = math.floor(w * h / step**2)
    if n > capacity:
        raise ValueError(
            f"N={n} positions at spacing={step} m do not fit in a {w} x {h} m area "
            f"(at most about {capacity})"
        )
    kept = np.empty((n, 2))
    count = 0
    half = np.array([w, h])
    for _ in range(attempts):
        if count == n:
            break
        # Two draws per candidate, x then y, as the reference's two scalar draws.
        candidate = (draws.random_sample(2) - 0.5) * half
        if count == 0 or np.all(np.linalg.norm(kept[:count] - candidate, axis=1) >= step):
            kept[count] = candidate
            count += 1
    if count < n:
        raise RuntimeError(
            f"placed only {count} of N={n} positions at spacing={step} m in a {w} x {h} m area "
            f"after {attempts} attempts; reduce N or spacing"
        )
    return kept.T.copy()


def generate_random_poses(
    N: int,
    spacing: float = 0.5,
    width: float = 3.0,
    height: float = 1.8,
    *,
    rng: RandomLike = None,
    max_attempts: int = RANDOM_POSE_ATTEMPTS,
) -> np.ndarray:
    """Random poses: positions as :func:`generate_random_positions`, headings in ``[-pi, pi)``.

    The headings are drawn after all the positions (``N`` more uniform draws), as the
    reference does. Parameters, defaults and errors are those of
    :func:`generate_random_positions`.

    Returns
    -------
    numpy.ndarray, shape (3, N)
        Rows ``[x; y; theta]``.
    """
    # One source for the positions and the headings (a seed is turned into one Generator).
    draws = random_source(rng)
    positions = generate_random_positions(
        N, spacing, width, height, rng=draws, max_attempts=max_attempts
    )
    poses = np.empty((3, positions.shape[1]))
    poses[:2] = positions
    poses[2] = draws.random_sample(positions.shape[1]) * 2 * np.pi - np.pi
    return poses


def generate_initial_poses(
    N: int, width: float = 3.0, height: float = 1.0, *, rng: RandomLike = None
) -> np.ndarray:
    """Charger poses (V2.0.0): ``N`` distinct slots of two rows of 11 facing the arena's middle.

    The slots are ``x`` in ``linspace(-width / 2, width / 2, 11)`` and ``y = -height / 2``
    (heading ``pi / 2``) or ``y = height / 2`` (heading ``-pi / 2``).

    Parameters
    ----------
    N : int
        Number of robots, at most 22.
    width, height : float
        Extent of the slots, metres.
    rng : None, int, numpy.random.Generator or numpy.random.RandomState, keyword-only
        ``None`` (default) samples with Python's global :mod:`random` as the reference does
        (``random.seed`` reproduces it); a seed or numpy generator is the opt-in.

    Returns
    -------
    numpy.ndarray, shape (3, N)
        Rows ``[x; y; theta]``, the slots in the order drawn.
    """
    n = validation.count("N", N)
    w = validation.real("width", width, nonnegative=True)
    h = validation.real("height", height, nonnegative=True)
    xs = np.linspace(-w / 2, w / 2, 11)
    slots = [(x, y, np.pi / 2 if y < 0 else -np.pi / 2) for x in xs for y in (-h / 2, h / 2)]
    if n > len(slots):
        raise ValueError(f"N must be at most {len(slots)} (the charger slots); got {n}")
    if rng is None:
        chosen = random.sample(range(len(slots)), n)
    else:
        chosen = list(random_source(rng).choice(len(slots), size=n, replace=False))
    return np.array([slots[i] for i in chosen], dtype=float).reshape(n, 3).T.copy()
