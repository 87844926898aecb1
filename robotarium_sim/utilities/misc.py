"""Robotarium script helpers: initial conditions, goal checks, plot sizes (``rps.utilities.misc``).

Names, arguments and return conventions follow the classic rps simulator so that scripts run
unchanged. Differences, all deliberate:

* ``generate_initial_conditions`` draws from a :class:`numpy.random.Generator` (``rng``), places
  robots on a grid centred on the origin, and succeeds for every ``N`` that fits on that grid
  (the reference needs a spare cell and cannot be seeded).
* ``at_position`` works (the reference raises ``NameError``).
* ``determine_marker_size`` / ``determine_font_size`` convert metres to points from the axes'
  actual size, limits and the figure's dpi.
* Bad arguments raise ``ValueError`` / ``TypeError`` naming the argument instead of ``assert``.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

import numpy as np

RngLike = int | np.random.Generator | None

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


def _real(name: str, value: Any, *, positive: bool = False, nonnegative: bool = False) -> float:
    """A finite real scalar argument, checked and converted to float."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{name} must be a real number; got {type(value).__name__}")
    out = float(value)
    if not math.isfinite(out):
        raise ValueError(f"{name} must be finite; got {value!r}")
    if positive and out <= 0:
        raise ValueError(f"{name} must be positive; got {value!r}")
    if nonnegative and out < 0:
        raise ValueError(f"{name} must not be negative; got {value!r}")
    return out


def _count(name: str, value: Any) -> int:
    """A non-negative integer argument (bools refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer; got {type(value).__name__}")
    if value < 0:
        raise ValueError(f"{name} must not be negative; got {value}")
    return int(value)


def _index(name: str, value: Any, size: int) -> int:
    """An integer index into ``range(size)``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral):
        raise TypeError(f"{name} must be an integer; got {type(value).__name__}")
    if not 0 <= value < size:
        raise ValueError(f"{name} must be in [0, {size - 1}]; got {value}")
    return int(value)


def _matrix(
    name: str, value: Any, rows: int | tuple[int, ...], columns: int | None = None
) -> np.ndarray:
    """A float ``(rows, N)`` array argument; ``rows`` may list several accepted row counts."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{name} must be a numeric array; got {type(value).__name__}") from exc
    allowed = (rows,) if isinstance(rows, int) else rows
    expected = " or ".join(f"({r}, N)" for r in allowed)
    if arr.ndim != 2 or arr.shape[0] not in allowed:
        raise ValueError(f"{name} must have shape {expected}; got shape {arr.shape}")
    if columns is not None and arr.shape[1] != columns:
        raise ValueError(
            f"{name} must have one column per robot ({columns}); got shape {arr.shape}"
        )
    return arr


def _wrap(angle: np.ndarray) -> np.ndarray:
    """Angles wrapped to ``[-pi, pi]``."""
    return np.arctan2(np.sin(angle), np.cos(angle))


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
    n = _count("N", N)
    step = _real("spacing", spacing, positive=True)
    w = _real("width", width, positive=True)
    h = _real("height", height, positive=True)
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


def at_pose(
    states: np.ndarray,
    poses: np.ndarray,
    position_error: float = 0.05,
    rotation_error: float = 0.2,
) -> tuple[np.ndarray]:
    """Robots within ``position_error`` of their goal position and ``rotation_error`` of its angle.

    Parameters
    ----------
    states : numpy.ndarray, shape (3, N)
        Current poses ``[x; y; theta]``.
    poses : numpy.ndarray, shape (3, N)
        Goal poses.
    position_error : float
        Distance tolerance, metres (inclusive).
    rotation_error : float
        Heading tolerance, radians (inclusive, angles wrapped).

    Returns
    -------
    tuple of one numpy.ndarray of int
        ``np.nonzero`` of the "done" mask, as the reference returns it, so that
        ``np.size(at_pose(x, goals)) == N`` means every robot is there.
    """
    x = _matrix("states", states, 3)
    goal = _matrix("poses", poses, 3, x.shape[1])
    tol_p = _real("position_error", position_error, nonnegative=True)
    tol_r = _real("rotation_error", rotation_error, nonnegative=True)
    distance = np.linalg.norm(x[:2] - goal[:2], axis=0)
    heading = np.abs(_wrap(x[2] - goal[2]))
    return np.nonzero((distance <= tol_p) & (heading <= tol_r))


def at_position(
    states: np.ndarray, points: np.ndarray, position_error: float = 0.02
) -> tuple[np.ndarray]:
    """Robots within ``position_error`` of their goal points.

    Parameters
    ----------
    states : numpy.ndarray, shape (3, N) or (2, N)
        Current poses ``[x; y; theta]`` (or positions ``[x; y]``).
    points : numpy.ndarray, shape (2, N)
        Goal positions.
    position_error : float
        Distance tolerance, metres (inclusive).

    Returns
    -------
    tuple of one numpy.ndarray of int
        ``np.nonzero`` of the "done" mask, as :func:`at_pose`.
    """
    x = _matrix("states", states, (3, 2))
    goal = _matrix("points", points, 2, x.shape[1])
    tol = _real("position_error", position_error, nonnegative=True)
    return np.nonzero(np.linalg.norm(x[:2] - goal, axis=0) <= tol)


def _points_per_meter(robotarium_instance: Any, axis: int) -> float:
    """Typographic points per metre of data along x (``axis=0``) or y (``axis=1``)."""
    axes = getattr(robotarium_instance, "axes", None)
    if axes is None or not hasattr(axes, "get_window_extent"):
        raise ValueError("robotarium_instance must have a matplotlib 'axes' attribute")
    figure = getattr(robotarium_instance, "figure", None)
    if figure is None or not hasattr(figure, "dpi"):
        figure = axes.figure
    # An equal-aspect axes only takes its final box at draw time; settle it now.
    axes.apply_aspect()
    box = axes.get_window_extent()
    low, high = axes.get_xlim() if axis == 0 else axes.get_ylim()
    span = abs(high - low)
    if span == 0:
        raise ValueError("robotarium_instance.axes has a zero-length data range")
    pixels = box.width if axis == 0 else box.height
    return pixels / span * 72.0 / figure.dpi


def determine_marker_size(robotarium_instance: Any, marker_size_meters: float) -> float:
    """Scatter marker size (area, points²) whose diameter spans ``marker_size_meters`` on the axes.

    Parameters
    ----------
    robotarium_instance : object
        Anything with matplotlib ``figure`` and ``axes`` attributes (a ``Robotarium``).
    marker_size_meters : float
        Wanted marker diameter in data units (metres).

    Returns
    -------
    float
        Value for ``Axes.scatter(..., s=...)``: the square of the diameter in points, as the
        reference returns it (marker sizes are areas).
    """
    size = _real("marker_size_meters", marker_size_meters, nonnegative=True)
    return (size * _points_per_meter(robotarium_instance, 0)) ** 2


def determine_font_size(robotarium_instance: Any, font_height_meters: float) -> float:
    """Font size (points) whose height spans ``font_height_meters`` of the axes' y range.

    Parameters
    ----------
    robotarium_instance : object
        Anything with matplotlib ``figure`` and ``axes`` attributes (a ``Robotarium``).
    font_height_meters : float
        Wanted text height in data units (metres).

    Returns
    -------
    float
        Font size in points (not squared).
    """
    height = _real("font_height_meters", font_height_meters, nonnegative=True)
    return height * _points_per_meter(robotarium_instance, 1)
