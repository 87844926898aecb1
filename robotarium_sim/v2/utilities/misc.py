"""V2.0.0's ``rps.utilities.misc``: initial poses, goal checks, rotations, file names, font size.

Exactly the reference module's public functions, with its signatures and defaults, plus what its
star import gives scripts (``np``, ``NDArray``, ``datetime``, ``random``). The functions shared
with the classic API are re-exported from :mod:`robotarium_sim.utilities.misc`; the two whose
V2.0.0 form differs are defined here: :func:`rotation_matrix` (``(3, 3, N)``, v1.0.0 gave
``(N, 3, 3)``) and :func:`determine_font_size` (the figure's height, not the axes').

Randomness: :func:`generate_random_poses` and :func:`generate_random_positions` draw from numpy's
global state in the reference's order, :func:`generate_initial_poses` from Python's
:mod:`random`, so seeding those reproduces the reference; each takes ``rng=`` (a seed or a
:class:`numpy.random.Generator`) as the opt-in.
"""

from __future__ import annotations

import random
from datetime import datetime
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robotarium_sim.constants import ARENA
from robotarium_sim.utilities.misc import (
    create_at_pose,
    create_at_position,
    generate_initial_poses,
    generate_random_poses,
    generate_random_positions,
    unique_filename,
)
from robotarium_sim.utilities.misc import rotation_matrix as _rotations_first
from robotarium_sim.utilities.plot_sizes import figure_of

__all__ = [
    "NDArray",
    "create_at_pose",
    "create_at_position",
    "datetime",
    "determine_font_size",
    "generate_initial_poses",
    "generate_random_poses",
    "generate_random_positions",
    "np",
    "random",
    "rotation_matrix",
    "unique_filename",
]


def determine_font_size(robotarium_instance: Any, font_height_meters: float) -> float:
    """Font size whose height is ``font_height_meters`` of the arena, by V2.0.0's rule.

    ``figure height in pixels * font_height_meters / arena height``, the arena height taken
    from the instance's ``BOUNDARIES`` ``[x_min, x_max, y_min, y_max]`` (V2.0.0) or classic
    ``boundaries`` ``[x, y, width, height]`` (2 m when it has neither). The figure is drawn
    first, as the reference does, so that its size is final.

    Parameters
    ----------
    robotarium_instance : object
        Has a matplotlib figure as ``_fig`` (V2.0.0) or ``figure`` (classic), or axes as
        ``_axes_handle`` / ``axes``.
    font_height_meters : float
        Wanted text height in metres.

    Returns
    -------
    float
        Font size (the reference's number: pixels of figure height, used as points).
    """
    if isinstance(font_height_meters, bool) or not isinstance(font_height_meters, (int, float)):
        raise TypeError(
            f"font_height_meters must be a real number; got {type(font_height_meters).__name__}"
        )
    figure = figure_of(robotarium_instance)
    figure.canvas.draw()
    height_px = figure.get_size_inches()[1] * figure.dpi
    return float(height_px * font_height_meters / _arena_height(robotarium_instance))


def _arena_height(robotarium_instance: Any) -> float:
    bounds = getattr(robotarium_instance, "BOUNDARIES", None)
    if bounds is not None and len(bounds) == 4:
        return float(bounds[3] - bounds[2])
    bounds = getattr(robotarium_instance, "boundaries", None)
    if bounds is not None and len(bounds) == 4:
        return float(bounds[3])
    return ARENA[3] - ARENA[2]


def rotation_matrix(theta: Any) -> np.ndarray:
    """Planar rotations embedded in 3 x 3, V2.0.0's layout: the angle index last.

    Parameters
    ----------
    theta : float or array_like
        ``N`` angles, radians (a scalar gives ``N = 1``; arrays are flattened).

    Returns
    -------
    numpy.ndarray, shape (3, 3, N)
        ``R[:, :, i] = [[c, -s, 0], [s, c, 0], [0, 0, 1]]`` for angle ``i``.
    """
    return np.moveaxis(_rotations_first(np.atleast_1d(theta)), 0, -1).copy()
