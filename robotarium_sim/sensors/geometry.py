"""Exact 2-D ray geometry: where straight rays first meet line segments and discs.

Shared by the kinematic backend's ray casts, the PyBullet backend's wall correction and the
V2 utility functions (:mod:`robotarium_sim.utilities.sensors`). A ray is an origin ``o`` and a
vector ``r`` (its full length): the points ``o + t r`` for ``t`` in ``[0, 1]``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

#: Rays and segments whose cross product (in m^2) is below this count as parallel and never
#: meet; the V2 reference uses the same tolerance.
PARALLEL_TOLERANCE = 1e-10

#: How a disc counts as seen: ``"entry"`` where the ray enters the disc within its length;
#: ``"centre_in_range"`` only if, besides, the disc's centre projects onto the ray within its
#: length (the V2 reference's rule, which misses discs whose centre lies just past the end).
CircleRule = Literal["entry", "centre_in_range"]


def _cross(ax: np.ndarray, ay: np.ndarray, bx: np.ndarray, by: np.ndarray) -> np.ndarray:
    return ax * by - ay * bx


def segment_crossings(
    origins: np.ndarray, rays: np.ndarray, starts: np.ndarray, ends: np.ndarray
) -> np.ndarray:
    """Ray parameter ``t`` where each ray crosses each segment, ``inf`` where it does not.

    All arguments broadcast against each other along their leading axes; the last axis holds
    ``(x, y)``.

    Parameters
    ----------
    origins, rays : numpy.ndarray, shape (..., 2)
        Ray origins and full-length ray vectors.
    starts, ends : numpy.ndarray, shape (..., 2)
        Segment end points.

    Returns
    -------
    numpy.ndarray, shape (...)
        ``t`` in ``[0, 1]`` where the ray crosses the segment (both parameters within their
        closed ranges), ``inf`` elsewhere and for parallel pairs.
    """
    rx, ry = rays[..., 0], rays[..., 1]
    sx, sy = ends[..., 0] - starts[..., 0], ends[..., 1] - starts[..., 1]
    qx, qy = starts[..., 0] - origins[..., 0], starts[..., 1] - origins[..., 1]
    denominator = _cross(rx, ry, sx, sy)
    parallel = np.abs(denominator) < PARALLEL_TOLERANCE
    safe = np.where(parallel, 1.0, denominator)
    t = _cross(qx, qy, sx, sy) / safe
    u = _cross(qx, qy, rx, ry) / safe
    inside = ~parallel & (t >= 0.0) & (t <= 1.0) & (u >= 0.0) & (u <= 1.0)
    return np.where(inside, t, np.inf)


def ray_segment_distances(
    origins: np.ndarray, rays: np.ndarray, segments: np.ndarray
) -> np.ndarray:
    """Distance along each of K rays to each of M segments, ``(K, M)``; ``inf`` if missed.

    Parameters
    ----------
    origins, rays : numpy.ndarray, shape (K, 2)
    segments : numpy.ndarray, shape (M, 2, 2)
        ``segments[m, e]`` is the ``(x, y)`` of end ``e`` of segment ``m``.
    """
    t = segment_crossings(
        origins[:, None, :], rays[:, None, :], segments[None, :, 0, :], segments[None, :, 1, :]
    )
    return t * np.hypot(rays[:, 0], rays[:, 1])[:, None]


def ray_circle_distances(
    origins: np.ndarray,
    rays: np.ndarray,
    centres: np.ndarray,
    radius: float,
    rule: CircleRule = "entry",
) -> np.ndarray:
    """Distance along each of K rays to where it enters each of C discs, ``(K, C)``.

    A ray that starts inside a disc does not see it; ``inf`` where the disc is not seen.

    Parameters
    ----------
    origins, rays : numpy.ndarray, shape (K, 2)
    centres : numpy.ndarray, shape (C, 2)
    radius : float
    rule : {"entry", "centre_in_range"}
        See :data:`CircleRule`.
    """
    length = np.hypot(rays[:, 0], rays[:, 1])[:, None]
    unit = rays / np.where(length > 0.0, length, 1.0)
    to_centre = centres[None, :, :] - origins[:, None, :]  # (K, C, 2)
    projection = np.einsum("kcj,kj->kc", to_centre, unit)
    perpendicular2 = np.einsum("kcj,kcj->kc", to_centre, to_centre) - projection**2
    half_chord2 = radius * radius - perpendicular2
    met = half_chord2 >= 0.0
    entry = projection - np.sqrt(np.where(met, half_chord2, 0.0))
    seen = met & (entry >= 0.0) & (entry <= length)
    if rule == "centre_in_range":
        seen &= (projection >= 0.0) & (projection <= length)
    elif rule != "entry":
        raise ValueError(f"rule must be 'entry' or 'centre_in_range', got {rule!r}")
    return np.where(seen, entry, np.inf)


def segment_point_distances(points: np.ndarray, segments: np.ndarray) -> np.ndarray:
    """Distance from each of N points to each of M segments, ``(N, M)``.

    Parameters
    ----------
    points : numpy.ndarray, shape (N, 2)
    segments : numpy.ndarray, shape (M, 2, 2)
    """
    a = segments[None, :, 0, :]  # (1, M, 2)
    ab = segments[None, :, 1, :] - a
    ap = points[:, None, :] - a  # (N, M, 2)
    length2 = np.sum(ab * ab, axis=-1)
    t = np.sum(ap * ab, axis=-1) / np.where(length2 > 0.0, length2, 1.0)
    offset = ap - np.clip(t, 0.0, 1.0)[..., None] * ab
    return np.hypot(offset[..., 0], offset[..., 1])
