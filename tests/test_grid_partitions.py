"""Partitions on the grid: labels, moments, costs; the block refinement against brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtr

from coverage_policies import (
    Domain,
    GridPartitioner,
    Uniform,
    generalized_cost,
    grid_partitioner,
    locational_cost,
    paper_density,
    power_cost,
    temporal_cost,
)
from coverage_policies.partitions import brute_force_labels, score_coefficients

ARENA = Domain()
RES = (400, 640)
PAPER = paper_density()  # one object, so grid_partitioner's cache is shared across tests


@pytest.fixture(scope="module")
def paper_grid() -> GridPartitioner:
    return grid_partitioner(PAPER, ARENA, RES)


@pytest.fixture(scope="module")
def uniform_grid() -> GridPartitioner:
    return GridPartitioner(ARENA, Uniform(1.0), RES)


def random_config(n: int, seed: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    p = np.column_stack([rng.uniform(-1.6, 1.6, n), rng.uniform(-1.0, 1.0, n)])
    v = 0.05 * rng.choice([1, 2, 3], n)
    w = rng.uniform(0.0, 0.4, n)
    return p, v, w


def paper_mass_on_arena() -> float:
    sd = math.sqrt(0.3)
    total = 0.0
    for mu in (0.8, -0.8):
        px = ndtr((1.6 - mu) / sd) - ndtr((-1.6 - mu) / sd)
        py = ndtr((1.0 - mu) / sd) - ndtr((-1.0 - mu) / sd)
        total += 0.5 * px * py
    return float(total)


def pixel_sum(grid: GridPartitioner, labels: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Per-cell sum of ``values * phi * dA`` over pixels, straight from a label image."""
    X, Y = grid.grid.mesh()
    w = grid.density(X, Y) * grid.grid.pixel_area
    n = int(labels.max()) + 1
    return np.bincount(labels.ravel(), weights=(values * w).ravel(), minlength=n)


# --- masses, centroids ---------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["voronoi", "power", "mw"])
def test_masses_sum_to_density_integral(paper_grid, kind):
    p, v, w = random_config(10, 0)
    weights = {"voronoi": None, "power": w, "mw": v}[kind]
    part = paper_grid.partition(p, kind, weights)
    assert part.mass.shape == (10,) and part.centroid.shape == (10, 2)
    assert part.mass.sum() == pytest.approx(paper_grid.total_mass, rel=1e-13)
    assert part.mass.sum() == pytest.approx(paper_mass_on_arena(), rel=5e-5)
    assert np.all(part.mass >= 0)


def test_two_symmetric_robots_uniform_half_rectangles(uniform_grid):
    p = np.array([[-0.4, 0.2], [0.4, 0.2]])  # bisector x = 0, no pixel centre on it
    part = uniform_grid.partition(p, "voronoi", labels=True)
    np.testing.assert_allclose(part.mass, [3.2, 3.2], rtol=1e-12)
    np.testing.assert_allclose(part.centroid, [[-0.8, 0.0], [0.8, 0.0]], atol=1e-12)
    assert np.all(part.labels[:, :320] == 0) and np.all(part.labels[:, 320:] == 1)
    # the same from the MW and power forms with equal weights
    for kind, wt in (("mw", [0.1, 0.1]), ("power", [0.3, 0.3])):
        np.testing.assert_allclose(uniform_grid.partition(p, kind, wt).centroid, part.centroid)


def test_mw_slower_robot_owns_the_lemma_1_disk(uniform_grid):
    # slow robot i at (0.3, 0), v_i = 1; fast robot j at (-0.3, 0), v_j = 2.
    # Lemma 1: centre (4 * 0.3 + 0.3) / 3 = 0.5 on the x axis, radius 1 * 2 * 0.6 / 3 = 0.4.
    p = np.array([[0.3, 0.0], [-0.3, 0.0]])
    part = uniform_grid.partition(p, "mw", [1.0, 2.0])
    disk = math.pi * 0.4**2
    assert part.mass[0] == pytest.approx(disk, rel=2e-3)
    assert part.mass[1] == pytest.approx(6.4 - disk, rel=2e-4)
    np.testing.assert_allclose(part.centroid[0], [0.5, 0.0], atol=1e-4)
    # the fast robot's cell is the rectangle minus the disk: centroid from the moments
    cx = (0.0 * 6.4 - 0.5 * disk) / (6.4 - disk)
    np.testing.assert_allclose(part.centroid[1], [cx, 0.0], atol=2e-4)


def test_lemma_1_slower_robot_pixels_inside_the_circle(paper_grid):
    p, v, _ = random_config(12, 5)
    labels = paper_grid.partition(p, "mw", v, labels=True).labels
    X, Y = paper_grid.grid.mesh()
    diag = math.hypot(paper_grid.grid.dx, paper_grid.grid.dy)
    checked = 0
    for i in range(12):
        mine = labels == i
        for j in range(12):
            if v[j] <= v[i]:
                continue
            vi, vj = v[i], v[j]
            centre = (vj**2 * p[i] - vi**2 * p[j]) / (vj**2 - vi**2)
            radius = vi * vj * np.linalg.norm(p[i] - p[j]) / (vj**2 - vi**2)
            dist = np.hypot(X[mine] - centre[0], Y[mine] - centre[1])
            assert np.all(dist <= radius + diag), (i, j)
            checked += 1
    assert checked > 20


def test_equal_speeds_and_equal_power_weights_give_the_voronoi_labels(paper_grid):
    p, _, _ = random_config(40, 1)
    vor = paper_grid.partition(p, "voronoi", labels=True).labels
    for speed in (0.05, 0.137, 3.0):
        mw = paper_grid.partition(p, "mw", np.full(40, speed), labels=True).labels
        assert np.array_equal(mw, vor)
    for w in (0.0, 0.21):
        pw = paper_grid.partition(p, "power", np.full(40, w), labels=True).labels
        assert np.array_equal(pw, vor)


# --- empty cells ---------------------------------------------------------------------------


def test_empty_cells_have_zero_mass_and_own_position(paper_grid):
    # Robot 1 sits on robot 0 (ties go to the lower index); robot 3's power cell is empty.
    p = np.array([[0.5, 0.5], [0.5, 0.5], [-0.5, -0.5], [-0.45, -0.5]])
    part = paper_grid.partition(p, "power", [0.0, 0.0, 0.5, 0.0])
    assert part.mass[1] == 0.0 and part.mass[3] == 0.0
    np.testing.assert_array_equal(part.centroid[1], p[1])
    np.testing.assert_array_equal(part.centroid[3], p[3])
    assert np.all(np.isfinite(part.centroid))
    assert part.mass.sum() == pytest.approx(paper_grid.total_mass, rel=1e-13)


def test_zero_density_cell_gets_own_position():
    grid = GridPartitioner(ARENA, lambda x, y: (x > 0).astype(float), (40, 64))
    p = np.array([[-1.0, 0.0], [1.0, 0.0]])
    part = grid.partition(p, "voronoi")
    assert part.mass[0] == 0.0
    np.testing.assert_array_equal(part.centroid[0], p[0])
    np.testing.assert_allclose(part.centroid[1], [0.8, 0.0], atol=1e-12)


# --- the refinement equals brute force -----------------------------------------------------


@pytest.mark.parametrize(("n", "res"), [(10, RES), (100, RES), (1000, RES), (1000, (97, 131))])
@pytest.mark.parametrize("kind", ["voronoi", "power", "mw"])
def test_refinement_labels_equal_brute_force(n, res, kind):
    p, v, w = random_config(n, 10 + n)
    weights = {"voronoi": None, "power": w, "mw": v}[kind]
    grid = grid_partitioner(PAPER, ARENA, res)
    got = grid.partition(p, kind, weights, labels=True)
    ref = brute_force_labels(ARENA, res, p, kind, weights)
    assert np.array_equal(got.labels, ref)
    np.testing.assert_allclose(got.mass, pixel_sum(grid, ref, 1.0)[:n], rtol=1e-9, atol=1e-15)


def test_refinement_matches_the_time_form_up_to_ties(paper_grid):
    """Labels agree with argmin ||q - p_i|| / v_i except where two times nearly tie."""
    p, v, _ = random_config(30, 3)
    got = paper_grid.partition(p, "mw", v, labels=True).labels
    X, Y = paper_grid.grid.mesh()
    t = np.hypot(X[None] - p[:, 0, None, None], Y[None] - p[:, 1, None, None]) / v[:, None, None]
    ref = t.argmin(axis=0)
    differ = got != ref
    if differ.any():
        mine = np.take_along_axis(t, got[None], 0)[0][differ]
        best = t.min(axis=0)[differ]
        assert np.all(mine - best <= 1e-12 * best)


def test_exact_ties_go_to_the_lower_index_like_argmin():
    # 63 columns: the middle column's centres lie on the bisector x = 0 of the two robots.
    grid = GridPartitioner(ARENA, Uniform(), (41, 63))
    p = np.array([[0.5, 0.25], [-0.5, 0.25]])
    got = grid.partition(p, "voronoi", labels=True).labels
    assert np.array_equal(got, brute_force_labels(ARENA, (41, 63), p, "voronoi"))


@pytest.mark.parametrize("levels", [(1,), (4, 1), (8, 2, 1), (64, 16, 4, 1)])
def test_odd_grid_other_domain_and_levels(levels):
    dom = Domain(0.0, 1.0, -2.0, 0.5)
    res = (37, 53)  # not a multiple of any block size: padded with zero-weight pixels
    p, v, _ = random_config(15, 8)
    p = np.column_stack([(p[:, 0] + 1.6) / 3.2, -2.0 + (p[:, 1] + 1.0) * 1.25])
    grid = GridPartitioner(dom, paper_density(), res, levels=levels)
    part = grid.partition(p, "mw", v, labels=True)
    assert part.labels.shape == res
    assert np.array_equal(part.labels, brute_force_labels(dom, res, p, "mw", v))
    assert part.mass.sum() == pytest.approx(grid.total_mass, rel=1e-12)


def test_bad_levels_rejected():
    with pytest.raises(ValueError, match="levels"):
        GridPartitioner(ARENA, 1.0, (10, 10), levels=(8, 3, 1))
    with pytest.raises(ValueError, match="levels"):
        GridPartitioner(ARENA, 1.0, (10, 10), levels=(4, 2))


# --- costs ---------------------------------------------------------------------------------


def test_costs_equal_direct_pixel_sums(paper_grid):
    p, v, w = random_config(10, 2)
    X, Y = paper_grid.grid.mesh()

    def d2(labels):
        return (X - p[labels, 0]) ** 2 + (Y - p[labels, 1]) ** 2

    lab = brute_force_labels(ARENA, RES, p, "voronoi")
    assert locational_cost(paper_grid, p) == pytest.approx(
        pixel_sum(paper_grid, lab, d2(lab)).sum(), rel=1e-10
    )
    lab = brute_force_labels(ARENA, RES, p, "power", w)
    direct = pixel_sum(paper_grid, lab, d2(lab) - w[lab] ** 2).sum()
    assert power_cost(paper_grid, p, w) == pytest.approx(direct, rel=1e-10)
    lab = brute_force_labels(ARENA, RES, p, "mw", v)
    direct_cells = pixel_sum(paper_grid, lab, d2(lab) / v[lab] ** 2)
    per_cell = temporal_cost(paper_grid, p, v, per_cell=True)
    np.testing.assert_allclose(per_cell, direct_cells, rtol=1e-9, atol=1e-14)


def test_generalized_cost_reduces_to_temporal_and_takes_per_robot_densities(paper_grid):
    p, v, _ = random_config(10, 4)
    h_v = temporal_cost(paper_grid, p, v)
    assert generalized_cost(paper_grid, p, 1 / v, 1 / v**2) == pytest.approx(h_v, rel=1e-12)
    same = [paper_density()] * 10
    assert generalized_cost(paper_grid, p, 1 / v, 1 / v**2, same) == pytest.approx(h_v, rel=1e-9)
    # doubling robot 0's density doubles only its term
    per = generalized_cost(paper_grid, p, 1 / v, 1 / v**2, per_cell=True)
    phi = paper_density()
    dens = [lambda x, y: 2.0 * phi(x, y), *same[1:]]
    per2 = generalized_cost(paper_grid, p, 1 / v, 1 / v**2, dens, per_cell=True)
    np.testing.assert_allclose(per2, np.r_[2 * per[0], per[1:]], rtol=1e-9)
    # Corollary 2: alpha = beta = 1 is the locational cost
    assert generalized_cost(paper_grid, p, np.ones(10), np.ones(10)) == pytest.approx(
        locational_cost(paper_grid, p), rel=1e-12
    )
    with pytest.raises(ValueError, match="beta"):
        generalized_cost(paper_grid, p, 1 / v, -np.ones(10))
    with pytest.raises(ValueError, match="densities"):
        generalized_cost(paper_grid, p, 1 / v, 1 / v**2, same[:3])


# --- validation and the cache --------------------------------------------------------------


def test_partition_validation_messages(paper_grid):
    p, v, _ = random_config(5, 0)
    with pytest.raises(ValueError, match="weights"):
        paper_grid.partition(p, "mw")
    with pytest.raises(ValueError, match="weights"):
        paper_grid.partition(p, "mw", v[:4])
    with pytest.raises(ValueError, match="weights"):
        paper_grid.partition(p, "mw", np.r_[v[:4], 0.0])
    with pytest.raises(ValueError, match="kind"):
        paper_grid.partition(p, "delaunay")
    with pytest.raises(ValueError, match=r"positions must be finite"):
        paper_grid.partition(np.r_[p[:2], [[np.nan, 0.0]], p[3:]], "voronoi")
    with pytest.raises(ValueError, match="positions"):
        paper_grid.partition(p.T, "voronoi")


def test_robots_outside_the_domain_get_the_brute_force_labels():
    # A robot outside owns the part of the domain its score gives it, possibly none.
    rng = np.random.default_rng(4)
    domain = Domain()
    grid = GridPartitioner(domain, PAPER, (80, 128))
    for _ in range(5):
        p = np.column_stack([rng.uniform(-2.5, 2.5, 6), rng.uniform(-1.8, 1.8, 6)])
        v = rng.uniform(0.05, 0.15, 6)
        for kind, w in (("voronoi", None), ("mw", v), ("power", 3.0 * v)):
            labels = grid.partition(p, kind, w, labels=True).labels
            expected = brute_force_labels(domain, (80, 128), p, kind, w)
            np.testing.assert_array_equal(labels, expected)


def test_score_coefficients_scaling():
    a, b = score_coefficients("mw", 3, [0.05, 0.1, 0.15])
    np.testing.assert_allclose(a, [1.0, 0.25, 1 / 9])
    np.testing.assert_array_equal(b, 0.0)
    a, b = score_coefficients("power", 2, [0.5, -1.0])
    np.testing.assert_allclose(b, [0.25, 1.0])


def test_grid_partitioner_cache_keys_on_density_identity():
    d1, d2 = paper_density(), paper_density()
    assert grid_partitioner(d1) is grid_partitioner(d1)
    assert grid_partitioner(d1) is not grid_partitioner(d2)
    assert grid_partitioner(d1, resolution=(40, 64)) is not grid_partitioner(d1)
