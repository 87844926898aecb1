"""The reference's noise models, applied to true values with a numpy Generator.

Each function draws its random numbers for every element at once (the reference draws them
one by one with the global ``numpy.random``); the distributions are the reference's.
"""

from __future__ import annotations

import numpy as np


def two_draw_distance_readings(
    true_distance: np.ndarray,
    *,
    distance_range: float,
    error: float,
    dropout_prob: float,
    outlier_prob: float,
    rng: np.random.Generator,
) -> np.ndarray:
    """V2.0.0's readings of true distances (m), same shape; ``-1`` means no reading.

    Where something lies closer than ``distance_range``: with probability ``dropout_prob`` the
    reading is lost (-1); otherwise with probability ``outlier_prob`` it is uniform over
    ``[0, distance_range)``; otherwise it is ``d (1 + error z)``, z standard normal, clipped
    to ``[0, distance_range]``. Nothing in range: -1, with no draw.
    """
    distance = np.asarray(true_distance, dtype=float)
    shape = distance.shape
    dropped = rng.random(shape) < dropout_prob
    outlying = rng.random(shape) < outlier_prob
    outlier = rng.uniform(0.0, distance_range, shape)
    seen = distance < distance_range
    finite = np.where(seen, distance, 0.0)
    nominal = np.clip(finite + error * finite * rng.standard_normal(shape), 0.0, distance_range)
    readings = np.where(outlying, outlier, nominal)
    return np.where(seen & ~dropped, readings, -1.0)


def single_draw_distance_readings(
    true_distance: np.ndarray,
    *,
    distance_range: float,
    unit: float,
    error: float,
    dropout_prob: float,
    outlier_prob: float,
    rng: np.random.Generator,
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


def encoder_increments(
    counts: np.ndarray, noise_std: float, rng: np.random.Generator
) -> np.ndarray:
    """One step's encoder increments from the true counts turned, same shape, whole numbers.

    Gaussian error of standard deviation ``noise_std * sqrt(max(|counts|, 1))``, then rounded,
    as the reference.
    """
    spread = noise_std * np.sqrt(np.maximum(np.abs(counts), 1.0))
    return np.round(counts + spread * rng.standard_normal(counts.shape))


def axis_noise(stds: np.ndarray, number_of_robots: int, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise ``(3, N)`` with standard deviation ``stds[k]`` on axis k."""
    return np.asarray(stds, dtype=float)[:, None] * rng.standard_normal((3, number_of_robots))
