"""Robotarium script helpers: initial conditions, goal checks, plot sizes (``rps.utilities.misc``).

Names, arguments and return conventions follow the classic rps simulator (and its v1.0.0
additions ``rotation_matrix`` and ``calculate_global_distance_points``) so that scripts run
unchanged; the V2.0.0 helpers whose names do not clash (``generate_random_poses``,
``generate_random_positions``, ``generate_initial_poses``, ``create_at_pose``,
``create_at_position``, ``unique_filename``) live here too and are re-exported by
:mod:`robotarium_sim.v2.utilities.misc`. ``from ... import *`` also gives ``np`` and ``plt``, as
the reference module's star import does (scripts use ``plt`` after it); ``plt`` is imported on
first use so that importing this module does not load pyplot.

The V2.0.0 helpers draw from numpy's global random state in the reference's order by default
(``np.random.seed`` reproduces the reference's poses); ``rng=`` (seed or Generator) is the opt-in.

Differences from the classic reference, all deliberate:

* ``generate_initial_conditions`` draws from a :class:`numpy.random.Generator` (``rng``), places
  robots on a grid centred on the origin, and succeeds for every ``N`` that fits on that grid
  (the classic reference needs a spare cell and cannot be seeded; v1.0.0 replaced the grid by
  rejection sampling at ``spacing``).
* ``at_position`` works (the classic reference raises ``NameError``; v1.0.0 fixed it).
* ``determine_marker_size`` / ``determine_font_size`` convert metres to points from the axes'
  actual size, limits and the figure's dpi, and read the axes as ``axes`` (classic) or
  ``_axes_handle`` (V2.0.0).
* ``rotation_matrix`` accepts any array-like or scalar (the reference needs an array).
* Bad arguments raise ``ValueError`` / ``TypeError`` naming the argument instead of ``assert``.
"""

from __future__ import annotations

import math
import numbers
import random
from collections.abc import Callable
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robotarium_sim import validation
from robotarium_sim.utilities.random_draws import RandomLike, RandomSource, random_source

__all__ = [
    "NDArray",
    "at_pose",
    "at_position",
    "calculate_global_distance_points",
    "create_at_pose",
    "create_at_position",
    "determine_font_size",
    "determine_marker_size",
    "generate_initial_conditions",
    "generate_initial_poses",
    "generate_random_poses",
    "generate_random_positions",
    "np",
    "plt",  # noqa: F822 (provided lazily by __getattr__)
    "rotation_matrix",
    "unique_filename",
]

RngLike = int | np.random.Generator | None

#: ``check(states, goals) -> (done, idxs)`` of :func:`create_at_pose` / :func:`create_at_position`.
GoalCheck = Callable[[np.ndarray, np.ndarray], tuple[bool, np.ndarray]]

#: Distance-sensor mounting ``(x, y, heading)`` in the robot frame, one column per sensor, shape
#: ``(3, 7)``; used by :func:`calculate_global_distance_points` when the instance has none.
DISTANCE_SENSOR_MOUNTS = np.array(
    [
        [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
        [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
        [np.pi, np.pi / 2, np.pi / 4, 0.0, -np.pi / 4, -np.pi / 2, -np.pi],
    ]
)

#: Attempts of the rejection sampler of :func:`generate_random_poses`, as in the reference.
RANDOM_POSE_ATTEMPTS = 10000


def __getattr__(name: str) -> Any:
    # ``plt`` on demand: the reference's star import exposes it, but loading pyplot (and picking
    # a backend) at import time would slow down and constrain every user of this module.
    if name == "plt":
        import matplotlib.pyplot as plt

        return plt
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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


def wrap_to_pi(angle: np.ndarray) -> np.ndarray:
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
    x = validation.real_matrix("states", states, 3, finite=False)
    goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
    tol_p = validation.real("position_error", position_error, nonnegative=True)
    tol_r = validation.real("rotation_error", rotation_error, nonnegative=True)
    distance = np.linalg.norm(x[:2] - goal[:2], axis=0)
    heading = np.abs(wrap_to_pi(x[2] - goal[2]))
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
    x = validation.real_matrix("states", states, (3, 2), finite=False)
    goal = validation.real_matrix("points", points, 2, x.shape[1], finite=False)
    tol = validation.real("position_error", position_error, nonnegative=True)
    return np.nonzero(np.linalg.norm(x[:2] - goal, axis=0) <= tol)


def _attribute(instance: Any, names: tuple[str, ...], needs: str) -> Any:
    """The first of ``instance``'s attributes ``names`` that has an attribute ``needs``."""
    for name in names:
        value = getattr(instance, name, None)
        if value is not None and hasattr(value, needs):
            return value
    return None


def figure_of(robotarium_instance: Any) -> Any:
    """The matplotlib figure of a Robotarium: V2.0.0's ``_fig``, the classic ``figure``, or the
    figure of its axes (``_axes_handle`` or ``axes``); ``ValueError`` if it has none."""
    figure = _attribute(robotarium_instance, ("_fig", "figure"), "dpi")
    if figure is None:
        axes = _attribute(robotarium_instance, ("_axes_handle", "axes"), "get_window_extent")
        figure = getattr(axes, "figure", None)
    if figure is None:
        raise ValueError(
            "robotarium_instance must have a matplotlib figure as '_fig' or 'figure' "
            "(or axes as '_axes_handle' or 'axes')"
        )
    return figure


def _points_per_meter(robotarium_instance: Any, axis: int) -> float:
    """Typographic points per metre of data along x (``axis=0``) or y (``axis=1``)."""
    # The classic Robotarium keeps its axes in ``axes``, the V2.0.0 one in ``_axes_handle``.
    axes = _attribute(robotarium_instance, ("axes", "_axes_handle"), "get_window_extent")
    if axes is None:
        raise ValueError(
            "robotarium_instance must have a matplotlib axes as 'axes' or '_axes_handle'"
        )
    figure = _attribute(robotarium_instance, ("figure", "_fig"), "dpi") or axes.figure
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
        Anything with a matplotlib axes as ``axes`` (classic) or ``_axes_handle`` (V2.0.0), and
        optionally its figure as ``figure`` or ``_fig`` (a ``Robotarium``).
    marker_size_meters : float
        Wanted marker diameter in data units (metres).

    Returns
    -------
    float
        Value for ``Axes.scatter(..., s=...)``: the square of the diameter in points, as the
        reference returns it (marker sizes are areas).
    """
    size = validation.real("marker_size_meters", marker_size_meters, nonnegative=True)
    return (size * _points_per_meter(robotarium_instance, 0)) ** 2


def determine_font_size(robotarium_instance: Any, font_height_meters: float) -> float:
    """Font size (points) whose height spans ``font_height_meters`` of the axes' y range.

    Parameters
    ----------
    robotarium_instance : object
        Anything with a matplotlib axes as ``axes`` (classic) or ``_axes_handle`` (V2.0.0), and
        optionally its figure as ``figure`` or ``_fig`` (a ``Robotarium``).
    font_height_meters : float
        Wanted text height in data units (metres).

    Returns
    -------
    float
        Font size in points (not squared).
    """
    height = validation.real("font_height_meters", font_height_meters, nonnegative=True)
    return height * _points_per_meter(robotarium_instance, 1)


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


def create_at_pose(position_error: float = 0.05, rotation_error: float = 0.2) -> GoalCheck:
    """A check of which robots are at their goal poses (V2.0.0).

    Parameters
    ----------
    position_error : float
        Distance tolerance, metres (inclusive).
    rotation_error : float
        Heading tolerance, radians (inclusive, the difference wrapped to ``[-pi, pi]``).

    Returns
    -------
    callable
        ``check_at_pose(states (3, N), poses (3, N)) -> (done, idxs)``: ``idxs`` the boolean
        mask ``(N,)`` of robots within both tolerances, ``done`` the Python bool ``all(idxs)``.
    """
    tol_p = validation.real("position_error", position_error, nonnegative=True)
    tol_r = validation.real("rotation_error", rotation_error, nonnegative=True)

    def check_at_pose(states: np.ndarray, poses: np.ndarray) -> tuple[bool, np.ndarray]:
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
        near = np.linalg.norm(x[:2] - goal[:2], axis=0) <= tol_p
        aligned = np.abs(wrap_to_pi(x[2] - goal[2])) <= tol_r
        idxs = near & aligned
        return bool(np.all(idxs)), idxs

    return check_at_pose


def create_at_position(position_error: float = 0.05) -> GoalCheck:
    """A check of which robots are at their goal positions, heading ignored (V2.0.0).

    Parameters
    ----------
    position_error : float
        Distance tolerance, metres (inclusive).

    Returns
    -------
    callable
        ``check_at_position(states (M, N), positions (2, N)) -> (done, idxs)`` with ``M >= 2``
        (only the first two rows are used): ``idxs`` the boolean mask ``(N,)``, ``done`` the
        Python bool ``all(idxs)``.
    """
    tol = validation.real("position_error", position_error, nonnegative=True)

    def check_at_position(states: np.ndarray, positions: np.ndarray) -> tuple[bool, np.ndarray]:
        x = np.asarray(states, dtype=float)
        if x.ndim != 2 or x.shape[0] < 2:
            raise ValueError(f"states must have shape (M, N) with M >= 2; got shape {x.shape}")
        goal = validation.real_matrix("positions", positions, 2, x.shape[1], finite=False)
        idxs = np.linalg.norm(x[:2] - goal, axis=0) <= tol
        return bool(np.all(idxs)), idxs

    return check_at_position


def rotation_matrix(theta: Any) -> np.ndarray:
    """Planar rotations embedded in 3 x 3 (v1.0.0 layout: one matrix per angle first).

    Parameters
    ----------
    theta : array_like
        ``N`` angles, radians (any shape; flattened).

    Returns
    -------
    numpy.ndarray, shape (N, 3, 3)
        ``[[c, -s, 0], [s, c, 0], [0, 0, 1]]`` per angle. V2.0.0's function of the same name
        returns ``(3, 3, N)``: :func:`robotarium_sim.v2.utilities.misc.rotation_matrix`.
    """
    angles = np.asarray(theta, dtype=float).ravel()
    c, s = np.cos(angles), np.sin(angles)
    out = np.zeros((angles.size, 3, 3))
    out[:, 0, 0] = c
    out[:, 0, 1] = -s
    out[:, 1, 0] = s
    out[:, 1, 1] = c
    out[:, 2, 2] = 1.0
    return out


def calculate_global_distance_points(
    robotarium_instance: Any, poses: np.ndarray, distances: np.ndarray
) -> np.ndarray:
    """World coordinates of the points the distance sensors hit (v1.0.0).

    Parameters
    ----------
    robotarium_instance : object
        Its ``distance_sensors_orientation`` ``(3, S)`` gives each sensor's ``(x, y, heading)``
        in the robot frame; without it the Robotarium's seven sensors
        (:data:`DISTANCE_SENSOR_MOUNTS`) are used.
    poses : numpy.ndarray, shape (3, N)
        Robot poses.
    distances : numpy.ndarray, shape (S, N)
        Readings, metres; negative readings (no detection) give NaN points.

    Returns
    -------
    numpy.ndarray, shape (2, S, N)
        ``[x; y]`` of each sensor's hit point.
    """
    x = validation.real_matrix("poses", poses, 3, finite=False)
    mounts = np.asarray(
        getattr(robotarium_instance, "distance_sensors_orientation", DISTANCE_SENSOR_MOUNTS),
        dtype=float,
    )
    if mounts.ndim != 2 or mounts.shape[0] != 3:
        raise ValueError(
            f"distance_sensors_orientation must have shape (3, S); got shape {mounts.shape}"
        )
    reading = validation.real_matrix(
        "distances", distances, mounts.shape[1], x.shape[1], finite=False
    ).copy()
    reading[reading < 0] = np.nan
    c, s = np.cos(x[2]), np.sin(x[2])  # (N,)
    mx, my, mh = (row[:, None] for row in mounts)  # (S, 1) each, broadcast over robots
    origin_x = x[0] + c * mx - s * my
    origin_y = x[1] + s * mx + c * my
    heading = x[2] + mh
    return np.stack((origin_x + reading * np.cos(heading), origin_y + reading * np.sin(heading)))


def unique_filename(file_name: str) -> str:
    """``file_name`` with the local time appended and ``.npy``: ``name_YYYY_MM_DD_HH_MM_SS.npy``."""
    if not isinstance(file_name, str):
        raise TypeError(f"file_name must be a str; got {type(file_name).__name__}")
    return f"{file_name}_{datetime.now().strftime('%Y_%m_%d_%H_%M_%S')}.npy"
