"""The reference's noise models, applied to true values.

The distributions are the reference's. The source is a :class:`NoiseSource`: a numpy
Generator of the simulator's seed, or :class:`GlobalNumpyNoise`, numpy's global legacy state,
which V2 draws from. V2's readings (:func:`two_draw_distance_readings`) are drawn one reading
at a time in the reference's order (robot by robot, sensor by sensor, a draw only where the
reading needs it), so that from the global state they are the reference's own numbers; the
other models draw every element at once, in the order of the reference's array calls.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy as np


class NoiseSource(Protocol):
    """The draws the noise models use (:class:`numpy.random.Generator`'s names)."""

    def random(self, size: Any = None) -> Any: ...

    def standard_normal(self, size: Any = None) -> Any: ...

    def uniform(self, low: float = 0.0, high: float = 1.0, size: Any = None) -> Any: ...


class GlobalNumpyNoise:
    """numpy's global legacy state (``np.random.seed``) behind :class:`NoiseSource`'s names.

    V2 rps draws all its sensor noise from it at every step, so with this source a script's
    own ``np.random`` draws see the stream they see on the reference, and ``np.random.seed``
    reproduces the sensors' readings.
    """

    def random(self, size: Any = None) -> Any:
        return np.random.random_sample(size)  # noqa: NPY002 - the reference's global state

    def standard_normal(self, size: Any = None) -> Any:
        return np.random.standard_normal(size)  # noqa: NPY002 - the reference's global state

    def uniform(self, low: float = 0.0, high: float = 1.0, size: Any = None) -> Any:
        return np.random.uniform(low, high, size)  # noqa: NPY002 - the reference's global state


def two_draw_distance_readings(
    true_distance: np.ndarray,
    *,
    distance_range: float,
    error: float,
    dropout_prob: float,
    outlier_prob: float,
    rng: NoiseSource,
) -> np.ndarray:
    """V2.0.0's readings of true distances (m) ``(7, N)``, same shape; ``-1``: no reading.

    Where something lies closer than ``distance_range``: with probability ``dropout_prob`` the
    reading is lost (-1); otherwise with probability ``outlier_prob`` it is uniform over
    ``[0, distance_range)``; otherwise it is ``d (1 + error z)``, z standard normal, clipped
    to ``[0, distance_range]``. Nothing in range: -1, with no draw. Drawn as the reference
    draws: robot by robot, sensor by sensor, each draw only when the reading needs it.
    """
    distance = np.asarray(true_distance, dtype=float)
    readings = np.full(distance.shape, -1.0)
    # Column-major: a (7, N) array robot by robot, each robot's sensors in turn.
    for index in np.ndindex(distance.shape[::-1]):
        at = index[::-1]
        d = float(distance[at])
        if not d < distance_range or rng.random() < dropout_prob:
            continue
        if rng.random() < outlier_prob:
            readings[at] = rng.uniform(0.0, distance_range)
        else:
            noisy = d + error * d * rng.standard_normal()
            readings[at] = min(max(noisy, 0.0), distance_range)
    return readings


def single_draw_distance_readings(
    true_distance: np.ndarray,
    *,
    distance_range: float,
    unit: float,
    error: float,
    dropout_prob: float,
    outlier_prob: float,
    rng: NoiseSource,
) -> np.ndarray:
    """v1.0.0's readings of true distances (m), in units of ``unit`` m; NaN means no reading.

    One uniform draw u per reading: ``u < dropout_prob`` loses it; the next ``outlier_prob``
    makes it uniform over ``[0, distance_range)`` (in reading units, as the reference);
    the rest read ``t + clip(error t z, -3 error t, 3 error t)`` with ``t = d / unit``.
    Readings are then clipped to ``[0, distance_range]``. Nothing within ``distance_range``
    metres: NaN. (The caller turns NaN into -1 after placing the end points, as v1 does.)
    """
    distance = np.asarray(true_distance, dtype=float)
    shape = distance.shape
    u = rng.random(shape)
    outlier = distance_range * rng.random(shape)
    seen = distance <= distance_range
    t = np.where(seen, distance, 0.0) / unit
    sigma = error * t
    noise = np.clip(sigma * rng.standard_normal(shape), -3.0 * sigma, 3.0 * sigma)
    nominal = u >= dropout_prob + outlier_prob
    outlying = (u >= dropout_prob) & ~nominal
    readings = np.where(nominal, t + noise, np.where(outlying, outlier, np.nan))
    readings = np.where(seen, readings, np.nan)
    return np.clip(readings, 0.0, distance_range)


def encoder_increments(counts: np.ndarray, noise_std: float, rng: NoiseSource) -> np.ndarray:
    """One step's encoder increments from the true counts turned, same shape, whole numbers.

    Gaussian error of standard deviation ``noise_std * sqrt(max(|counts|, 1))``, then rounded,
    as the reference.
    """
    spread = noise_std * np.sqrt(np.maximum(np.abs(counts), 1.0))
    return np.round(counts + spread * rng.standard_normal(counts.shape))


def axis_noise(stds: np.ndarray, number_of_robots: int, rng: NoiseSource) -> np.ndarray:
    """Gaussian noise ``(3, N)`` with standard deviation ``stds[k]`` on axis k."""
    return np.asarray(stds, dtype=float)[:, None] * rng.standard_normal((3, number_of_robots))
