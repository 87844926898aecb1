"""Target sampling and the time-to-reach metrics."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtr

from coverage_policies import (
    Domain,
    GaussianMixture,
    GridPartitioner,
    ImageDensity,
    Uniform,
    paper_density,
    response_times,
    sample_targets,
)

ARENA = Domain()


def truncated_mean(means: list[float], var: float, box: tuple[float, ...]) -> np.ndarray:
    """Mean of an equal-weight mixture of N((m, m), var I) restricted to ``box``."""
    sd = math.sqrt(var)
    total = 0.0
    moment = np.zeros(2)
    for mu in means:
        mass = 1.0
        mean = np.zeros(2)
        for axis, (lo, hi) in enumerate((box[:2], box[2:])):
            a, b = (lo - mu) / sd, (hi - mu) / sd
            z = ndtr(b) - ndtr(a)
            mass *= z
            dens = (math.exp(-0.5 * a * a) - math.exp(-0.5 * b * b)) / math.sqrt(2 * math.pi)
            mean[axis] = mu + sd * dens / z
        total += mass
        moment += mass * mean
    return moment / total


# --- targets -------------------------------------------------------------------------------


def test_targets_inside_reproducible_and_truncated_mean():
    phi = paper_density()
    q = sample_targets(phi, 200_000, ARENA, np.random.default_rng(7))
    assert q.shape == (200_000, 2)
    assert np.all(ARENA.contains(q))
    # (23) and the arena are symmetric under q -> -q: the truncated mean is 0; standard
    # error ~ 0.75 / sqrt(2e5) ~ 1.7e-3 per axis
    np.testing.assert_allclose(truncated_mean([0.8, -0.8], 0.3, ARENA.as_tuple()), 0, atol=1e-15)
    np.testing.assert_allclose(q.mean(0), 0.0, atol=6e-3)
    again = sample_targets(phi, 1000, ARENA, 11)
    np.testing.assert_array_equal(
        again, sample_targets(phi, 1000, ARENA, np.random.default_rng(11))
    )
    assert not np.array_equal(again, sample_targets(phi, 1000, ARENA, 12))


def test_redraw_rule_gives_the_truncated_mean_of_one_gaussian():
    one = GaussianMixture([1.0], [[0.8, 0.8]], [0.3 * np.eye(2)])
    q = sample_targets(one, 200_000, ARENA, np.random.default_rng(2))
    assert np.all(ARENA.contains(q))
    expect = truncated_mean([0.8], 0.3, ARENA.as_tuple())
    assert expect[1] == pytest.approx(0.4831, abs=1e-4)  # y cut at 1, 0.37 sd above 0.8
    np.testing.assert_allclose(q.mean(0), expect, atol=5e-3)


def test_targets_redraw_rule_matches_the_density_on_the_grid():
    """Fraction of targets in the upper-right quadrant equals its share of the grid mass."""
    phi = paper_density()
    q = sample_targets(phi, 100_000, None, np.random.default_rng(0))
    grid = GridPartitioner(ARENA, phi, (200, 320))
    share = grid.partition(np.array([[0.8, 0.5], [-0.8, -0.5]]), "voronoi").mass / grid.total_mass
    c = np.array([0.8, 0.5])
    owner_first = ((q - c) ** 2).sum(1) < ((q + c) ** 2).sum(1)
    assert owner_first.mean() == pytest.approx(share[0], abs=5e-3)


def test_rejection_sampling_uniform_image_and_callable():
    rng = np.random.default_rng(1)
    u = sample_targets(Uniform(3.0), 50_000, (0, 2, 0, 1), rng)
    assert np.all((u[:, 0] >= 0) & (u[:, 0] <= 2) & (u[:, 1] >= 0) & (u[:, 1] <= 1))
    np.testing.assert_allclose(u.mean(0), [1.0, 0.5], atol=0.01)
    # image: left half weight 1, right half weight 3 -> 3/4 of the targets on the right
    img = ImageDensity([[1.0, 3.0]], (0, 2, 0, 1))
    q = sample_targets(img, 40_000, (0, 2, 0, 1), rng)
    assert np.mean(q[:, 0] > 1.0) == pytest.approx(0.75, abs=0.01)
    # callable, no stated bound: density x on [0, 1]^2 -> E[x] = 2/3
    q = sample_targets(lambda x, y: x, 40_000, (0, 1, 0, 1), rng)
    assert q[:, 0].mean() == pytest.approx(2 / 3, abs=0.01)


def test_sampler_errors():
    rng = np.random.default_rng(0)
    with pytest.raises(ValueError, match="bound"):
        sample_targets(lambda x, y: 1.0 + x, 100, (0, 1, 0, 1), rng, bound=1.2)
    with pytest.raises(ValueError, match="bound"):
        sample_targets(Uniform(0.0), 10, ARENA, rng)
    with pytest.raises(ValueError, match="rng"):
        sample_targets(Uniform(), 10, ARENA, None)
    with pytest.raises(ValueError, match="n must"):
        sample_targets(Uniform(), -1, ARENA, rng)
    assert sample_targets(Uniform(), 0, ARENA, rng).shape == (0, 2)


# --- response times ------------------------------------------------------------------------


def test_owner_rule_on_mw_partition_is_the_fastest_rule():
    rng = np.random.default_rng(4)
    p = np.column_stack([rng.uniform(-1.6, 1.6, 10), rng.uniform(-1, 1, 10)])
    v = 0.05 * np.array([2, 3, 1, 1, 2, 2, 3, 2, 2, 3])
    q = sample_targets(paper_density(), 100_000, ARENA, rng)
    owner = response_times(p, v, q, rule="owner", kind="mw")
    fastest = response_times(p, v, q, rule="fastest")
    np.testing.assert_array_equal(owner.responders, fastest.responders)
    np.testing.assert_array_equal(owner.times, fastest.times)
    # brute-force check of the fastest rule
    t = np.hypot(q[:, None, 0] - p[:, 0], q[:, None, 1] - p[:, 1]) / v
    np.testing.assert_allclose(fastest.times, t.min(axis=1), rtol=1e-14)
    # Voronoi owners with unequal speeds are slower on average, never faster per target
    vor = response_times(p, v, q, rule="owner", kind="voronoi")
    assert np.all(vor.times >= fastest.times - 1e-12)
    assert vor.mean > fastest.mean


def test_hand_computed_example_voronoi_vs_fastest_vs_power():
    # slow robot 0 at the origin (0.05 m/s), fast robot 1 at (1, 0) (0.2 m/s)
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    v = np.array([0.05, 0.2])
    q = np.array([[0.4, 0.0], [0.9, 0.0]])
    vor = response_times(p, v, q, rule="owner", kind="voronoi")
    # (0.4, 0) is nearer robot 0: 0.4 / 0.05 = 8 s; (0.9, 0) goes to robot 1: 0.1 / 0.2 = 0.5 s
    np.testing.assert_allclose(vor.times, [8.0, 0.5])
    assert vor.mean == pytest.approx(4.25)
    fast = response_times(p, v, q, rule="fastest")
    # robot 1 reaches (0.4, 0) in 0.6 / 0.2 = 3 s
    np.testing.assert_allclose(fast.times, [3.0, 0.5])
    assert fast.mean == pytest.approx(1.75)
    np.testing.assert_array_equal(fast.responders, [1, 1])
    # power with w = (0, 0.8): robot 1 owns q when |q - p1|^2 - 0.64 < |q|^2; (0.4, 0): 0.36 - 0.64
    # = -0.28 < 0.16, so robot 1 again: 3 s.
    pw = response_times(p, v, q, rule="owner", kind="power", weights=[0.0, 0.8])
    np.testing.assert_allclose(pw.times, [3.0, 0.5])


def test_summary_statistics_match_numpy():
    rng = np.random.default_rng(9)
    p = np.column_stack([rng.uniform(-1.6, 1.6, 7), rng.uniform(-1, 1, 7)])
    v = rng.uniform(0.05, 0.15, 7)
    q = sample_targets(paper_density(), 5001, ARENA, rng)
    r = response_times(p, v, q, kind="voronoi")
    assert r.mean == pytest.approx(np.mean(r.times), rel=1e-14)
    assert r.median == pytest.approx(np.median(r.times), rel=1e-14)
    assert r.p95 == pytest.approx(np.percentile(r.times, 95), rel=1e-14)
    assert r.worst == np.max(r.times)
    own = np.hypot(*(q - p[r.responders]).T) / v[r.responders]
    np.testing.assert_allclose(r.times, own, rtol=1e-14)


def test_response_time_validation():
    p = np.array([[0.0, 0.0], [1.0, 0.0]])
    q = np.array([[0.5, 0.5]])
    with pytest.raises(ValueError, match="speeds"):
        response_times(p, [0.1, 0.0], q)
    with pytest.raises(ValueError, match="speeds"):
        response_times(p, [0.1], q)
    with pytest.raises(ValueError, match="targets"):
        response_times(p, [0.1, 0.1], np.zeros((0, 2)))
    with pytest.raises(ValueError, match="rule"):
        response_times(p, [0.1, 0.1], q, rule="nearest")
    with pytest.raises(ValueError, match="weights"):
        response_times(p, [0.1, 0.1], q, kind="power")
