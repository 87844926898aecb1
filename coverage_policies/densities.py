"""Density functions phi(x, y) >= 0 over the coverage domain.

A density is any callable ``phi(x, y)`` that takes two broadcastable float arrays and returns
their broadcast shape of nonnegative values (`Density`). The classes here add validation and
what the samplers and the exact geometry need (mixture parameters, an upper bound).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Callable
from typing import Literal, Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.domain import Domain
from robotarium_sim.validation import count


@runtime_checkable
class Density(Protocol):
    """A vectorised density: ``phi(x, y)`` with broadcastable ``x``, ``y``."""

    def __call__(self, x: ArrayLike, y: ArrayLike) -> FloatArray: ...


def _readonly(a: FloatArray) -> FloatArray:
    a.setflags(write=False)
    return a


class GaussianMixture:
    """``phi(q) = sum_k w_k N(q; mu_k, Sigma_k)``, not renormalised to the domain.

    Parameters
    ----------
    weights : (K,) nonnegative, not all zero (the mixture integrates to ``sum(weights)`` over
        the plane).
    means : (K, 2)
    covariances : (K, 2, 2) symmetric positive definite.

    The parameters are exposed as read-only float arrays of those shapes.
    """

    __slots__ = ("_chol", "_inv", "_norm", "covariances", "means", "weights")

    def __init__(self, weights: ArrayLike, means: ArrayLike, covariances: ArrayLike) -> None:
        w = np.array(weights, dtype=float, ndmin=1)
        mu = np.array(means, dtype=float)
        cov = np.array(covariances, dtype=float)
        if w.ndim != 1 or w.size == 0:
            raise ValueError(f"weights must have shape (K,) with K >= 1, got shape {w.shape}")
        k = w.size
        if mu.shape != (k, 2):
            raise ValueError(f"means must have shape ({k}, 2) to match weights, got {mu.shape}")
        if cov.shape != (k, 2, 2):
            raise ValueError(
                f"covariances must have shape ({k}, 2, 2) to match weights, got {cov.shape}"
            )
        for name, arr in (("weights", w), ("means", mu), ("covariances", cov)):
            if not np.all(np.isfinite(arr)):
                raise ValueError(f"{name} must be finite, got {arr.tolist()}")
        if np.any(w < 0):
            raise ValueError(f"weights must be nonnegative, got {w.tolist()}")
        if not w.sum() > 0:
            raise ValueError("weights must not all be zero")
        asym = np.abs(cov[:, 0, 1] - cov[:, 1, 0])
        scale = np.abs(cov).max(axis=(1, 2))
        for i in range(k):
            if asym[i] > 1e-12 * scale[i]:
                raise ValueError(f"covariances[{i}] must be symmetric, got {cov[i].tolist()}")
        cov = 0.5 * (cov + cov.transpose(0, 2, 1))
        det = cov[:, 0, 0] * cov[:, 1, 1] - cov[:, 0, 1] ** 2
        for i in range(k):
            if not (cov[i, 0, 0] > 0 and det[i] > 0):
                raise ValueError(
                    f"covariances[{i}] must be positive definite, got {cov[i].tolist()}"
                )
        self.weights = _readonly(w)
        self.means = _readonly(mu)
        self.covariances = _readonly(cov)
        self._inv = np.linalg.inv(cov)
        self._chol = np.linalg.cholesky(cov)
        self._norm = w / (2.0 * math.pi * np.sqrt(det))

    def __repr__(self) -> str:
        return (
            f"GaussianMixture(weights={self.weights.tolist()}, means={self.means.tolist()}, "
            f"covariances={self.covariances.tolist()})"
        )

    def __call__(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        return self.pdf(x, y)

    def pdf(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        """Density at ``(x, y)``; output has the broadcast shape of ``x`` and ``y``."""
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        out = np.zeros(np.broadcast_shapes(x.shape, y.shape))
        for (mx, my), inv, c in zip(self.means, self._inv, self._norm, strict=True):
            dx = x - mx
            dy = y - my
            quad = inv[0, 0] * dx * dx + 2.0 * inv[0, 1] * dx * dy + inv[1, 1] * dy * dy
            out += c * np.exp(-0.5 * quad)
        return out

    def sample(self, n: int, rng: np.random.Generator) -> FloatArray:
        """``n`` draws from the (untruncated) mixture, shape ``(n, 2)``."""
        n = count("n", n)
        comp = rng.choice(self.weights.size, size=n, p=self.weights / self.weights.sum())
        z = rng.standard_normal((n, 2))
        return self.means[comp] + np.einsum("nij,nj->ni", self._chol[comp], z)

    def upper_bound(self, domain: Domain | None = None) -> float:
        """A bound on phi over the plane: the sum of the component peaks."""
        return float(self._norm.sum())


#: How the paper's "Sigma = 0.3 I" in (23) is read (DESIGN.md 4(d)): as printed, a covariance;
#: or as a standard deviation of 0.3 m (Sigma = 0.09 I), as when targets are drawn with
#: ``normal(mu, 0.3)``.
SIGMA_READINGS = ("covariance", "standard_deviation")

#: The number printed in (23).
PAPER_SIGMA = 0.3


def paper_density(sigma_reading: str = "covariance") -> GaussianMixture:
    """Density (23) of the paper.

    ``phi(q) = 1/(4 pi sqrt|Sigma|) sum_{i=1,2} exp(-(q - mu_i)^T Sigma^-1 (q - mu_i) / 2)`` with
    mu = (0.8, 0.8), (-0.8, -0.8) and Sigma = 0.3 I. The prefactor is half that of a normalised
    Gaussian, so (23) is the equal-weight mixture (weights 0.5, 0.5) and integrates to 1 over
    the plane (a little less over the arena).

    Parameters
    ----------
    sigma_reading : {"covariance", "standard_deviation"}
        ``"covariance"``: Sigma = 0.3 I as printed; ``"standard_deviation"``: 0.3 m is the
        standard deviation of each coordinate, Sigma = 0.09 I.
    """
    if sigma_reading not in SIGMA_READINGS:
        raise ValueError(
            f"sigma_reading must be one of {', '.join(SIGMA_READINGS)}, got {sigma_reading!r}"
        )
    variance = PAPER_SIGMA if sigma_reading == "covariance" else PAPER_SIGMA**2
    cov = variance * np.eye(2)
    return GaussianMixture([0.5, 0.5], [[0.8, 0.8], [-0.8, -0.8]], [cov, cov])


class Uniform:
    """Constant density ``phi = value`` (default 1)."""

    __slots__ = ("value",)

    def __init__(self, value: float = 1.0) -> None:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"value must be a real number, got {value!r}")
        if not (math.isfinite(value) and value >= 0):
            raise ValueError(f"value must be finite and nonnegative, got {value!r}")
        self.value = float(value)

    def __repr__(self) -> str:
        return f"Uniform(value={self.value})"

    def __call__(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        shape = np.broadcast_shapes(np.shape(x), np.shape(y))
        return np.full(shape, self.value)

    def upper_bound(self, domain: Domain | None = None) -> float:
        return self.value


class CallableDensity:
    """Wrap a vectorised ``fn(x, y)``; each call checks the values are finite and >= 0."""

    __slots__ = ("fn",)

    def __init__(self, fn: Callable[[FloatArray, FloatArray], ArrayLike]) -> None:
        if not callable(fn):
            raise TypeError(f"fn must be callable, got {fn!r}")
        self.fn = fn

    def __repr__(self) -> str:
        return f"CallableDensity({self.fn!r})"

    def __call__(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        shape = np.broadcast_shapes(x.shape, y.shape)
        values = np.asarray(self.fn(x, y), dtype=float)
        try:
            values = np.broadcast_to(values, shape)
        except ValueError:
            raise ValueError(
                f"density function returned shape {values.shape}, expected {shape}"
            ) from None
        if not np.all(np.isfinite(values)):
            raise ValueError("density function returned non-finite values")
        if values.size and values.min() < 0:
            raise ValueError(f"density function returned a negative value {values.min():g}")
        return values

    def upper_bound(self, domain: Domain | None = None) -> float | None:
        """Not known for an arbitrary function."""
        return None


class ImageDensity:
    """A density given as a 2-D array of values over a domain.

    Parameters
    ----------
    values : (rows, cols) finite, nonnegative. Entry ``[r, c]`` is the value at the centre of
        pixel (r, c) of the rows x cols cell-centred grid over ``domain``.
    domain : the rectangle the image spans; the arena by default.
    origin : ``"lower"`` (default): row 0 is at ``ymin``, the order of `Domain.grid`;
        ``"upper"``: row 0 is at ``ymax`` (image order).
    interpolation : ``"nearest"`` (default; piecewise constant on pixels) or ``"bilinear"``
        (between pixel centres, constant beyond the outer centres).

    Points outside the closed domain get 0.
    """

    __slots__ = ("domain", "interpolation", "origin", "values")

    def __init__(
        self,
        values: ArrayLike,
        domain: Domain | tuple[float, float, float, float] | None = None,
        *,
        origin: Literal["lower", "upper"] = "lower",
        interpolation: Literal["nearest", "bilinear"] = "nearest",
    ) -> None:
        arr = np.array(values, dtype=float)
        if arr.ndim != 2 or 0 in arr.shape:
            raise ValueError(f"values must be a non-empty 2-D array, got shape {arr.shape}")
        if not np.all(np.isfinite(arr)):
            raise ValueError("values must be finite")
        if arr.min() < 0:
            raise ValueError(f"values must be nonnegative, got minimum {arr.min():g}")
        if origin not in ("lower", "upper"):
            raise ValueError(f"origin must be 'lower' or 'upper', got {origin!r}")
        if interpolation not in ("nearest", "bilinear"):
            raise ValueError(
                f"interpolation must be 'nearest' or 'bilinear', got {interpolation!r}"
            )
        if origin == "upper":
            arr = arr[::-1].copy()
        self.values = _readonly(arr)  # stored with row 0 at ymin
        self.domain = Domain.from_any(domain)
        self.origin = origin
        self.interpolation = interpolation

    def __repr__(self) -> str:
        return (
            f"ImageDensity(<{self.values.shape[0]}x{self.values.shape[1]}>, {self.domain}, "
            f"origin={self.origin!r}, interpolation={self.interpolation!r})"
        )

    def __call__(self, x: ArrayLike, y: ArrayLike) -> FloatArray:
        x, y = np.broadcast_arrays(np.asarray(x, dtype=float), np.asarray(y, dtype=float))
        d = self.domain
        rows, cols = self.values.shape
        u = (x - d.xmin) / d.width * cols  # continuous column coordinate, pixel edges at ints
        v = (y - d.ymin) / d.height * rows
        inside = (x >= d.xmin) & (x <= d.xmax) & (y >= d.ymin) & (y <= d.ymax)
        if self.interpolation == "nearest":
            c = np.clip(np.floor(u), 0, cols - 1).astype(np.intp)
            r = np.clip(np.floor(v), 0, rows - 1).astype(np.intp)
            out = self.values[r, c]
        else:
            uc = np.clip(u - 0.5, 0.0, cols - 1.0)
            vc = np.clip(v - 0.5, 0.0, rows - 1.0)
            c0 = np.minimum(np.floor(uc).astype(np.intp), max(cols - 2, 0))
            r0 = np.minimum(np.floor(vc).astype(np.intp), max(rows - 2, 0))
            c1 = np.minimum(c0 + 1, cols - 1)
            r1 = np.minimum(r0 + 1, rows - 1)
            fu = uc - c0
            fv = vc - r0
            z = self.values
            out = (1 - fv) * ((1 - fu) * z[r0, c0] + fu * z[r0, c1]) + fv * (
                (1 - fu) * z[r1, c0] + fu * z[r1, c1]
            )
        return np.where(inside, out, 0.0)

    def upper_bound(self, domain: Domain | None = None) -> float:
        return float(self.values.max())


def as_density(obj: object) -> Density:
    """Return ``obj`` as a density.

    The package's density classes pass through; a real number becomes `Uniform`; any other
    callable is wrapped in `CallableDensity`.
    """
    if isinstance(obj, (GaussianMixture, Uniform, CallableDensity, ImageDensity)):
        return obj
    if isinstance(obj, numbers.Real) and not isinstance(obj, bool):
        return Uniform(float(obj))
    if callable(obj):
        return CallableDensity(obj)  # type: ignore[arg-type]
    raise TypeError(f"density must be a density object or a callable phi(x, y), got {obj!r}")


def density_upper_bound(density: Density, domain: Domain) -> float | None:
    """The density's own bound on ``domain`` if it states one, else None."""
    fn = getattr(density, "upper_bound", None)
    return None if fn is None else fn(domain)
