"""Robotarium script helpers: initial conditions, goal checks, plot sizes (``rps.utilities.misc``).

Names, arguments and return conventions follow the classic rps simulator (and its v1.0.0
additions ``rotation_matrix`` and ``calculate_global_distance_points``) so that scripts run
unchanged; the V2.0.0 helpers whose names do not clash (``generate_random_poses``,
``generate_random_positions``, ``generate_initial_poses``, ``create_at_pose``,
``create_at_position``, ``unique_filename``) live here too and are re-exported by
:mod:`robotarium_sim.v2.utilities.misc`. ``from ... import *`` also gives ``np`` and ``plt``, as
the reference module's star import does (scripts use ``plt`` after it); ``plt`` is imported on
first use so that importing this module does not load pyplot.

The functions live by what they do and are re-exported here: the draws of initial poses in
:mod:`~robotarium_sim.utilities.pose_draws`, the goal checks in
:mod:`~robotarium_sim.utilities.goal_checks`, marker and font sizes in
:mod:`~robotarium_sim.utilities.plot_sizes`; the rotations, sensor points and file names are
defined here.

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

from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robotarium_sim import validation

# The ``x as x`` imports: the project's helpers that were defined here stay importable from here.
from robotarium_sim.utilities.goal_checks import GoalCheck as GoalCheck
from robotarium_sim.utilities.goal_checks import (
    at_pose,
    at_position,
    create_at_pose,
    create_at_position,
)
from robotarium_sim.utilities.plot_sizes import (
    determine_font_size,
    determine_marker_size,
)
from robotarium_sim.utilities.plot_sizes import figure_of as figure_of
from robotarium_sim.utilities.pose_draws import RANDOM_POSE_ATTEMPTS as RANDOM_POSE_ATTEMPTS
from robotarium_sim.utilities.pose_draws import RngLike as RngLike
from robotarium_sim.utilities.pose_draws import as_generator as as_generator
from robotarium_sim.utilities.pose_draws import (
    generate_initial_conditions,
    generate_initial_poses,
    generate_random_poses,
    generate_random_positions,
)
from robotarium_sim.utilities.transformations import wrap_to_pi as wrap_to_pi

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

#: Distance-sensor mounting ``(x, y, heading)`` in the robot frame, one column per sensor, shape
#: ``(3, 7)``; used by :func:`calculate_global_distance_points` when the instance has none.
DISTANCE_SENSOR_MOUNTS = np.array(
    [
        [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
        [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
        [np.pi, np.pi / 2, np.pi / 4, 0.0, -np.pi / 4, -np.pi / 2, -np.pi],
    ]
)


def __getattr__(name: str) -> Any:
    # ``plt`` on demand: the reference's star import exposes it, but loading pyplot (and picking
    # a backend) at import time would slow down and constrain every user of this module.
    if name == "plt":
        import matplotlib.pyplot as plt

        return plt
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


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
