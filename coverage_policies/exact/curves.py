"""Lines and circles in one arclength form, with their half-planes/disks and intersections.

A curve is given by an anchor point ``D`` on it, the unit tangent ``tau`` at ``D`` and a signed
curvature ``kappa`` (0 for a line, ``+1/R`` for a circle that turns left, ``-1/R`` for one that
turns right). The point at arclength ``s`` from ``D`` is

    q(s) = D + tau sin(kappa s) / kappa + nu (1 - cos(kappa s)) / kappa,   nu = rot90(tau),

which tends to ``D + s tau`` as ``kappa -> 0``. Nothing in it is large when the circle is huge
(nearly equal speeds), unlike a centre-radius form whose centre runs off to infinity.

Every curve bounds a region, the side on its left: ``H(q) >= 0`` with

    H(q) = nu . (q - D) - kappa / 2 |q - D|^2,

which is the signed distance to the curve to first order (gradient ``nu`` on the curve). For a
circle it is ``-kappa/2 (|q - c|^2 - R^2)``: the inside for ``kappa > 0``, the outside for
``kappa < 0``. Orienting a cell's boundary pieces by increasing ``s`` therefore puts the cell on
their left, as Green's theorem wants.
"""

from __future__ import annotations

import numpy as np

from coverage_policies.array_types import FloatArray

#: Relative size of a quadratic's discriminant under which two curves count as tangent: the
#: two crossings merge into one, so that both curves are split at the same point. The sliver
#: this can misplace has a width ~ sqrt(1e-13) R and an area ~ 1e-20 R^2.
TANGENT_TOL = 1e-13


def rot90(v: FloatArray) -> FloatArray:
    """Rotate vectors ``(..., 2)`` by +90 degrees."""
    return np.stack([-v[..., 1], v[..., 0]], axis=-1)


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    return a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1]


def _sinc(x: FloatArray) -> FloatArray:
    """``sin(x) / x`` with the limit 1 at 0."""
    return np.sinc(x / np.pi)


def points(anchor: FloatArray, tangent: FloatArray, kappa: FloatArray, s: FloatArray) -> FloatArray:
    """Points at arclength ``s`` (shape ``(...)``) of curves broadcast with it; ``(..., 2)``."""
    x = kappa * s
    along = s * _sinc(x)  # sin(kappa s) / kappa
    across = s * np.sin(0.5 * x) * _sinc(0.5 * x)  # (1 - cos(kappa s)) / kappa
    return anchor + tangent * along[..., None] + rot90(tangent) * across[..., None]


def tangents(tangent: FloatArray, kappa: FloatArray, s: FloatArray) -> FloatArray:
    """Unit tangents at arclength ``s``; ``(..., 2)``."""
    x = (kappa * s)[..., None]
    return tangent * np.cos(x) + rot90(tangent) * np.sin(x)


def side(anchor: FloatArray, tangent: FloatArray, kappa: FloatArray, q: FloatArray) -> FloatArray:
    """``H(q)``: positive on the left of the curve (its region), ``(...)``."""
    d = q - anchor
    return _dot(rot90(tangent), d) - 0.5 * kappa * _dot(d, d)


def side_gradient(
    anchor: FloatArray, tangent: FloatArray, kappa: FloatArray, q: FloatArray
) -> FloatArray:
    """Gradient of `side` at ``q``; ``(..., 2)``."""
    return rot90(tangent) - kappa[..., None] * (q - anchor)


def arclength_of(
    anchor: FloatArray, tangent: FloatArray, kappa: FloatArray, q: FloatArray
) -> FloatArray:
    """Arclength parameter of points ``q`` on the curves, in ``[-pi/|kappa|, pi/|kappa|]``."""
    d = q - anchor
    x = _dot(d, tangent)
    y = _dot(d, rot90(tangent))
    phi = np.arctan2(kappa * x, 1.0 - kappa * y)
    flat = kappa == 0
    return np.where(flat, x, phi / np.where(flat, 1.0, kappa))


def period(kappa: FloatArray) -> FloatArray:
    """Length of a closed curve, ``2 pi / |kappa|``; inf for lines."""
    with np.errstate(divide="ignore"):
        return np.where(kappa == 0, np.inf, 2.0 * np.pi / np.abs(kappa))


def intersect(
    anchor_a: FloatArray,
    tangent_a: FloatArray,
    kappa_a: FloatArray,
    anchor_b: FloatArray,
    tangent_b: FloatArray,
    kappa_b: FloatArray,
) -> tuple[FloatArray, FloatArray]:
    """Crossings of curves A and B (broadcast against each other).

    The crossings are solved on A (a quadratic in the half-angle arclength, well conditioned
    for any curvature) and mapped onto B from the crossing points, so that both curves are
    split at the same points.

    Returns
    -------
    s_a, s_b : ``(..., 2)`` arclengths on A and on B of up to two crossings, NaN where none.
    """
    nu_a = rot90(tangent_a)
    nu_b = rot90(tangent_b)
    e = anchor_a - anchor_b
    a0 = _dot(nu_b, e) - 0.5 * kappa_b * _dot(e, e)  # H_B(D_A)
    a1 = _dot(nu_b, tangent_a) - kappa_b * _dot(e, tangent_a)
    y = kappa_a * (_dot(nu_b, nu_a) - kappa_b * _dot(e, nu_a)) - kappa_b
    a2 = 0.25 * a0 * kappa_a**2 + 0.5 * y
    # a2 w^2 + a1 w + a0 = 0 with w = 2 tan(kappa_a s / 2) / kappa_a (w = s on a line).
    disc = a1 * a1 - 4.0 * a2 * a0
    scale = a1 * a1 + 4.0 * np.abs(a2 * a0)
    coincident = (a0 == 0) & (a1 == 0) & (a2 == 0)
    # A double root also covers scale == 0: touching at D_A (a0 = a1 = 0) or, for a circle A,
    # at its antipode (a1 = a2 = 0, w = inf).
    tangent = (np.abs(disc) <= TANGENT_TOL * scale) & ~coincident
    none = (disc < -TANGENT_TOL * scale) | coincident
    with np.errstate(divide="ignore", invalid="ignore"):
        root = np.sqrt(np.where(tangent | none, 0.0, disc))
        half = -0.5 * (a1 + np.copysign(root, a1))
        w_double = np.where(a2 != 0, -0.5 * a1 / a2, np.inf)
        w1 = np.where(tangent, w_double, half / a2)
        w2 = np.where(tangent, np.nan, a0 / half)
        w = np.stack([w1, w2], axis=-1)
        w = np.where(none[..., None], np.nan, w)
        ka = np.broadcast_to(kappa_a, w.shape[:-1])[..., None]
        flat = ka == 0
        s_a = np.where(flat, w, 2.0 * np.arctan(0.5 * ka * w) / np.where(flat, 1.0, ka))
    s_a = np.where(np.isfinite(s_a), s_a, np.nan)
    q = points(anchor_a[..., None, :], tangent_a[..., None, :], ka, s_a)
    s_b = arclength_of(anchor_b[..., None, :], tangent_b[..., None, :], kappa_b[..., None], q)
    s_b = np.where(np.isfinite(s_a), s_b, np.nan)
    return s_a, s_b
