"""The public entry point cell_moments."""

from __future__ import annotations

import math

import numpy as np
import pytest

from coverage_policies import (
    Domain,
    GridPartitioner,
    Uniform,
    cell_moments,
    grid_partitioner,
    paper_density,
)

PAPER = paper_density()
V = 0.05 * np.array([2, 3, 1, 1, 2, 2, 3, 2, 2, 3])


def positions(n: int = 10, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-1.5, 1.5, n), rng.uniform(-0.9, 0.9, n)])


@pytest.mark.parametrize(("kind", "weights"), [("voronoi", None), ("power", V), ("mw", V)])
def test_shapes_and_agreement_with_the_partitioner(kind, weights):
    p = positions()
    mass, centroid = cell_moments(p, PAPER, kind=kind, weights=weights)
    assert mass.shape == (10,) and centroid.shape == (10, 2)
    part = GridPartitioner(Domain(), PAPER, (400, 640)).partition(p, kind, weights)
    np.testing.assert_allclose(mass, part.mass, rtol=1e-12)
    np.testing.assert_allclose(centroid, part.centroid, rtol=1e-12)
    assert mass.sum() == pytest.approx(0.595725, abs=2e-6)


def test_two_robots_uniform_density_known_centroids():
    p = np.array([[-0.4, -0.3], [0.4, -0.3]])
    mass, centroid = cell_moments(p, Uniform(), kind="voronoi")
    np.testing.assert_allclose(mass, [3.2, 3.2], rtol=1e-12)
    np.testing.assert_allclose(centroid, [[-0.8, 0.0], [0.8, 0.0]], atol=1e-12)
    # MW, speed ratio 1:2 -> the slow robot owns a disk of radius 0.4 about (0.5, 0)
    p = np.array([[0.3, 0.0], [-0.3, 0.0]])
    mass, centroid = cell_moments(p, 1.0, kind="mw", weights=[1.0, 2.0])
    assert mass[0] == pytest.approx(math.pi * 0.16, rel=2e-3)
    np.testing.assert_allclose(centroid[0], [0.5, 0.0], atol=1e-4)


def test_callable_density_and_domain_tuple_and_resolution():
    p = np.array([[0.25, 0.5], [0.75, 0.5]])
    mass, centroid = cell_moments(
        p, lambda x, y: x, kind="voronoi", domain=(0, 1, 0, 1), resolution=(50, 80)
    )
    # density x on [0, 1]^2 split at x = 0.5: masses 1/8 and 3/8; centroid x of the left
    # half: int_0^.5 x^2 / int_0^.5 x = (1/24) / (1/8) = 1/3; of the right: (7/24)/(3/8) = 7/9
    np.testing.assert_allclose(mass, [0.125, 0.375], rtol=1e-4)
    np.testing.assert_allclose(centroid, [[1 / 3, 0.5], [7 / 9, 0.5]], atol=1e-4)
    same = cell_moments(p, PAPER, kind="voronoi", domain=(0, 1, 0, 1), resolution=(50, 80))
    vectorised = cell_moments(
        p, PAPER.pdf, kind="voronoi", domain=(0, 1, 0, 1), resolution=(50, 80)
    )
    np.testing.assert_allclose(same[0], vectorised[0], rtol=1e-14)


def test_empty_cell_no_nan():
    p = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.5]])
    mass, centroid = cell_moments(p, PAPER, kind="voronoi")
    assert mass[1] == 0.0
    np.testing.assert_array_equal(centroid[1], p[1])
    assert np.all(np.isfinite(centroid))


@pytest.mark.parametrize(
    ("kind", "weights", "match"),
    [
        ("mw", None, "weights are required"),
        ("mw", V[:9], r"weights must have shape \(10,\)"),
        ("mw", np.r_[V[:9], -0.1], "weights must be positive for kind .mw. \\(the speeds\\)"),
        ("mw", np.r_[V[:9], np.nan], "weights must be finite"),
        ("power", None, "weights are required"),
        ("power", np.ones(3), "weights must have shape"),
        ("lloyd", None, "kind"),
        ("general", V, "kind"),
    ],
)
def test_bad_kind_and_weights(kind, weights, match):
    with pytest.raises(ValueError, match=match):
        cell_moments(positions(), PAPER, kind=kind, weights=weights)


def test_positions_outside_or_malformed():
    p = positions()
    p[3] = [1.7, 0.0]
    with pytest.raises(ValueError, match=r"positions\[3\] .* outside the domain"):
        cell_moments(p, PAPER, kind="voronoi")
    with pytest.raises(ValueError, match="positions must have shape"):
        cell_moments(positions().T, PAPER, kind="voronoi")
    with pytest.raises(ValueError, match="positions must be finite"):
        cell_moments(np.array([[0.0, np.nan]]), PAPER, kind="voronoi")
    # on the boundary is inside
    mass, _ = cell_moments(np.array([[-1.6, -1.0], [1.6, 1.0]]), PAPER, kind="voronoi")
    assert mass.sum() == pytest.approx(0.595725, abs=2e-6)


def test_bad_method_density_resolution():
    p = positions()
    with pytest.raises(ValueError, match="method"):
        cell_moments(p, PAPER, kind="voronoi", method="quadtree")
    with pytest.raises(TypeError, match="density"):
        cell_moments(p, "phi", kind="voronoi")
    with pytest.raises(ValueError, match="resolution"):
        cell_moments(p, PAPER, kind="voronoi", resolution=(0, 10))


def test_repeated_calls_reuse_the_cached_partitioner():
    phi = paper_density()
    p = positions()
    cell_moments(p, phi, kind="mw", weights=V)
    first = grid_partitioner(phi)
    cell_moments(p + 0.01, phi, kind="voronoi")
    assert grid_partitioner(phi) is first


def test_exact_and_a_4000_by_2560_grid_agree_to_grid_accuracy():
    # 4000 columns x 2560 rows: 0.8 mm x 0.78 mm pixels, ten times finer than the paper's.
    p = positions()
    for kind, w in (("voronoi", None), ("power", V), ("mw", V)):
        m_fine, c_fine = cell_moments(p, PAPER, kind=kind, weights=w, resolution=(2560, 4000))
        m_exact, c_exact = cell_moments(p, PAPER, kind=kind, weights=w, method="exact")
        np.testing.assert_allclose(m_fine, m_exact, rtol=2e-4, atol=1e-7)
        np.testing.assert_allclose(c_fine, c_exact, atol=2e-4)


def test_exact_method_agrees_with_the_paper_grid():
    p = positions()
    for kind, w in (("voronoi", None), ("power", V), ("mw", V)):
        m_grid, c_grid = cell_moments(p, PAPER, kind=kind, weights=w)
        m_exact, c_exact = cell_moments(p, PAPER, kind=kind, weights=w, method="exact")
        # 400 x 640 pixels: about 1e-3 relative error per cell mass (cut boundary pixels)
        np.testing.assert_allclose(m_grid, m_exact, rtol=2e-3, atol=1e-6)
        np.testing.assert_allclose(c_grid, c_exact, atol=2e-3)
