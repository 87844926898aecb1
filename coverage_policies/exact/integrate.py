"""Integrals of a density over exact cells by Green's theorem along their boundaries.

For a region with positively oriented boundary, ``int f dA = contour F dy`` for any ``F`` with
``dF/dx = f``. With ``F`` closed form, the contour integral is a smooth one-dimensional
integral on each piece, done by Gauss-Legendre in the arclength.

- Uniform ``phi = u``: ``F`` is a polynomial in x (exact on segments; arcs are cut to at most
  pi/4 of turn, where 16 nodes leave ~1e-16).
- Gaussian ``N(mu, Sigma)``: factor ``phi(x, y) = N(y; mu_y, s_y^2) N(x; m(y), s_c^2)`` with
  ``m(y) = mu_x + Sigma_xy / Sigma_yy (y - mu_y)`` and ``s_c^2 = Sigma_xx - Sigma_xy^2 /
  Sigma_yy``. With ``z = (x - m) / s_c``, ``Phi``/``varphi`` the standard normal cdf/pdf, the
  x-antiderivatives from ``-inf`` are ``g Phi`` (mass), ``g (m Phi - s_c varphi)`` (x phi) and
  ``g ((m'^2 + s_c^2) Phi - s_c varphi (m' + x'))`` for ``(x - p_x)^2 phi`` (primes: shifted by
  ``p_x``). Pieces are cut to at most `GAUSS_STEP` standard deviations.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import erfc

from coverage_policies.array_types import FloatArray
from coverage_policies.exact import curves
from coverage_policies.exact.boundary import CellBoundary

#: Gauss-Legendre nodes per sub-interval.
NODES = 16
#: Longest sub-interval on a Gaussian, in units of the smallest standard deviation.
GAUSS_STEP = 0.75
#: Largest turn of an arc per sub-interval, radians.
MAX_TURN = math.pi / 4

_X, _W = np.polynomial.legendre.leggauss(NODES)
_SQRT2 = math.sqrt(2.0)
_INV_SQRT2PI = 1.0 / math.sqrt(2.0 * math.pi)


class CellIntegrals(NamedTuple):
    """Integrals over each robot's cell.

    Attributes
    ----------
    mass : ``(N,)`` ``int_{V_i} phi``.
    first_moment : ``(N, 2)`` ``int_{V_i} q phi``.
    second_moment : ``(N,)`` ``int_{V_i} |q - p_i|^2 phi``.
    """

    mass: FloatArray
    first_moment: FloatArray
    second_moment: FloatArray


class Mixture(NamedTuple):
    """Gaussian mixture arrays: weights ``(K,)``, means ``(K, 2)``, covariances ``(K, 2, 2)``."""

    weights: FloatArray
    means: FloatArray
    covariances: FloatArray


def as_mixture_or_value(density: object) -> Mixture | float:
    """Read a density: an object with ``weights``/``means``/``covariances`` (a Gaussian
    mixture ``sum_k w_k N(mu_k, Sigma_k)``), an object with ``uniform_value`` or ``value``
    (uniform), or a real number (uniform)."""
    if all(hasattr(density, a) for a in ("weights", "means", "covariances")):
        return check_mixture(density.weights, density.means, density.covariances)  # type: ignore[attr-defined]
    for attr in ("uniform_value", "value"):
        value = getattr(density, attr, None)
        if isinstance(value, (int, float, np.floating)) and not isinstance(value, bool):
            return _check_value(float(value))
    if isinstance(density, (int, float, np.floating)) and not isinstance(density, bool):
        return _check_value(float(density))
    raise TypeError(
        "density must have weights/means/covariances (Gaussian mixture), a uniform_value, "
        f"or be a real number; got {density!r}"
    )


def _check_value(value: float) -> float:
    if not math.isfinite(value):
        raise ValueError(f"uniform density value must be finite, got {value!r}")
    return value


def check_mixture(weights: ArrayLike, means: ArrayLike, covariances: ArrayLike) -> Mixture:
    """Validate mixture arrays (shapes, finite, covariances symmetric positive definite)."""
    w = np.array(weights, dtype=float, ndmin=1)
    mu = np.array(means, dtype=float)
    cov = np.array(covariances, dtype=float)
    k = w.size
    if w.ndim != 1 or mu.shape != (k, 2) or cov.shape != (k, 2, 2):
        raise ValueError(
            "density must have weights (K,), means (K, 2), covariances (K, 2, 2); got "
            f"{w.shape}, {mu.shape}, {cov.shape}"
        )
    if not (np.all(np.isfinite(w)) and np.all(np.isfinite(mu)) and np.all(np.isfinite(cov))):
        raise ValueError("density weights, means and covariances must be finite")
    det = cov[:, 0, 0] * cov[:, 1, 1] - cov[:, 0, 1] * cov[:, 1, 0]
    if np.any(np.abs(cov[:, 0, 1] - cov[:, 1, 0]) > 1e-12 * np.abs(cov).max(axis=(1, 2))):
        raise ValueError("density covariances must be symmetric")
    if np.any(cov[:, 1, 1] <= 0) or np.any(det <= 0):
        raise ValueError("density covariances must be positive definite")
    return Mixture(w, mu, cov)


def _concat(cells: Sequence[CellBoundary]) -> tuple[FloatArray, ...]:
    own = np.concatenate([np.full(c.size, c.robot, dtype=np.intp) for c in cells])
    return (
        own,
        np.concatenate([c.anchor for c in cells]),
        np.concatenate([c.tangent for c in cells]),
        np.concatenate([c.curvature for c in cells]),
        np.concatenate([c.start for c in cells]),
        np.concatenate([c.stop for c in cells]),
    )


def _nodes(
    cells: Sequence[CellBoundary], max_step: float
) -> tuple[NDArray[np.intp], FloatArray, FloatArray]:
    """Quadrature nodes on all pieces: owner robot (Q,), points (Q, 2), weights * dy/ds (Q,)."""
    own, anchor, tangent, kappa, start, stop = _concat(cells)
    length = stop - start
    with np.errstate(divide="ignore"):
        step = np.minimum(max_step, MAX_TURN / np.abs(kappa))
    pieces = np.maximum(1, np.ceil(length / step)).astype(np.intp)
    rep = np.repeat(np.arange(own.size), pieces)
    first = np.cumsum(pieces) - pieces
    sub = np.arange(rep.size) - first[rep]
    h = (length / pieces)[rep]
    left = start[rep] + sub * h
    s = (left[:, None] + 0.5 * h[:, None] * (1.0 + _X[None, :])).ravel()
    wt = (0.5 * h[:, None] * _W[None, :]).ravel()
    idx = np.repeat(rep, NODES)
    q = curves.points(anchor[idx], tangent[idx], kappa[idx], s)
    dy = curves.tangents(tangent[idx], kappa[idx], s)[:, 1]
    return own[idx], q, wt * dy


def integrate_cells(
    cells: Sequence[CellBoundary],
    density: object,
    positions: ArrayLike,
) -> CellIntegrals:
    """Mass, first moments and second moments about the robots over given cells.

    Parameters
    ----------
    cells : one `CellBoundary` per robot, in robot order.
    density : see `as_mixture_or_value`.
    positions : ``(N, 2)``, the points the second moments are taken about.
    """
    p = np.array(positions, dtype=float)
    n = len(cells)
    if p.shape != (n, 2):
        raise ValueError(f"positions must have shape ({n}, 2) to match cells, got {p.shape}")
    dens = as_mixture_or_value(density)
    if isinstance(dens, Mixture):
        sd = np.sqrt(np.linalg.eigvalsh(dens.covariances).min())
        max_step = GAUSS_STEP * float(sd)
    else:
        max_step = math.inf
    own, q, wdy = _nodes(cells, max_step)
    x, y = q[:, 0], q[:, 1]
    px, py = p[own, 0], p[own, 1]
    if isinstance(dens, Mixture):
        f0, fx, f2 = _gaussian_fields(dens, x, y, px, py)
    else:
        u = dens
        dx = x - px
        f0 = u * x
        fx = 0.5 * u * x * x
        f2 = u * (dx**3 / 3.0 + (y - py) ** 2 * dx)
    fy = y * f0
    mass = np.bincount(own, f0 * wdy, minlength=n)
    mx = np.bincount(own, fx * wdy, minlength=n)
    my = np.bincount(own, fy * wdy, minlength=n)
    second = np.bincount(own, f2 * wdy, minlength=n)
    return CellIntegrals(mass, np.stack([mx, my], axis=-1), second)


def _gaussian_fields(
    mix: Mixture, x: FloatArray, y: FloatArray, px: FloatArray, py: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """x-antiderivatives of phi, x phi and |q - p|^2 phi at the nodes."""
    f0 = np.zeros_like(x)
    fx = np.zeros_like(x)
    f2 = np.zeros_like(x)
    for wk, (mux, muy), cov in zip(mix.weights, mix.means, mix.covariances, strict=True):
        syy = cov[1, 1]
        beta = cov[0, 1] / syy
        sc = math.sqrt(cov[0, 0] - cov[0, 1] * beta)
        sy = math.sqrt(syy)
        ry = (y - muy) / sy
        g = wk * _INV_SQRT2PI / sy * np.exp(-0.5 * ry * ry)
        m = mux + beta * (y - muy)
        z = (x - m) / sc
        cdf = 0.5 * erfc(-z / _SQRT2)
        pdf = _INV_SQRT2PI * np.exp(-0.5 * z * z)
        base = g * cdf
        f0 += base
        fx += g * (m * cdf - sc * pdf)
        ms = m - px
        f2 += g * ((ms * ms + sc * sc) * cdf - sc * pdf * (ms + x - px)) + (y - py) ** 2 * base
    return f0, fx, f2
