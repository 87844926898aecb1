"""Exact cost gradients (Theorem 1, Corollaries 1-3) against central finite differences."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

from coverage_policies.densities import GaussianMixture, Uniform, paper_density
from coverage_policies.exact import exact_cost, mw_cells
from coverage_policies.gradients import (
    exact_generalized_cost,
    generalized_gradient,
    generalized_gradient_terms,
    heterogeneous_gradient,
    locational_gradient,
    temporal_gradient,
)
from coverage_policies.partitions import GridPartitioner, generalized_cost

PHI = paper_density()
PAPER_SPEEDS = 0.15 * np.array([2, 3, 1, 1, 2, 2, 3, 2, 2, 3]) / 3
TOL = 1e-4
STEP = 1e-5


def finite_difference(cost: Callable[[np.ndarray], float], p: np.ndarray) -> np.ndarray:
    """Central differences ``(N, 2)`` of ``cost`` at ``p`` ``(N, 2)``."""
    g = np.zeros_like(p)
    for i in range(p.shape[0]):
        for k in range(2):
            e = np.zeros_like(p)
            e[i, k] = STEP
            g[i, k] = (cost(p + e) - cost(p - e)) / (2 * STEP)
    return g


def relative_error(approx: np.ndarray, reference: np.ndarray) -> float:
    """Largest per-robot ``|a_i - r_i| / |r_i|``, the denominator floored at 1% of the largest
    ``|r_k|`` so that a robot near equilibrium does not make the ratio meaningless."""
    norm = np.linalg.norm(reference, axis=1)
    floor = np.maximum(norm, 1e-2 * norm.max())
    return float(np.max(np.linalg.norm(approx - reference, axis=1) / floor))


def configuration(seed: int) -> tuple[np.ndarray, int, np.random.Generator]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(3, 11))
    return rng.uniform([-1.5, -0.9], [1.5, 0.9], size=(n, 2)), n, rng


def per_robot_densities(rng: np.random.Generator, n: int) -> list[object]:
    """One Gaussian per robot (random mean and axes), robot 0 uniform."""
    out: list[object] = [Uniform(0.3)]
    for _ in range(n - 1):
        mean = rng.uniform([-1.0, -0.8], [1.0, 0.8])
        out.append(GaussianMixture([1.0], [mean], [np.diag(rng.uniform(0.1, 0.5, 2))]))
    return out


# Corollary 1 ---------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_temporal_gradient_matches_finite_difference(seed: int) -> None:
    p, n, rng = configuration(seed)
    v = rng.uniform(0.05, 0.15, n)
    fd = finite_difference(lambda x: exact_cost(x, PHI, "mw", v), p)
    assert relative_error(temporal_gradient(p, v, PHI), fd) < TOL


def test_temporal_gradient_paper_speeds() -> None:
    p = np.random.default_rng(7).uniform([-1.5, -0.9], [1.5, 0.9], size=(10, 2))
    fd = finite_difference(lambda x: exact_cost(x, PHI, "mw", PAPER_SPEEDS), p)
    assert relative_error(temporal_gradient(p, PAPER_SPEEDS, PHI), fd) < TOL


def test_temporal_gradient_with_a_hole() -> None:
    # Robot 0 (slow) owns a disk inside robot 1's cell: the whole circle is a shared boundary.
    p = np.array([[0.0, 0.0], [0.5, 0.0], [-1.0, 0.6]])
    v = np.array([0.05, 0.15, 0.1])
    cell0 = mw_cells(p, v)[0]
    assert cell0.size == 1 and cell0.neighbor[0] == 1
    assert cell0.stop[0] - cell0.start[0] == pytest.approx(2 * np.pi * 0.1875)
    fd = finite_difference(lambda x: exact_cost(x, PHI, "mw", v), p)
    assert relative_error(temporal_gradient(p, v, PHI), fd) < TOL
    # The general formula on the same cells: the boundary terms cancel, robot by robot.
    terms = generalized_gradient_terms(p, 1 / v, 1 / v**2, PHI)
    assert np.abs(terms.boundary).max() < 1e-10 * np.abs(terms.interior).max()


def test_corollary_1_is_theorem_1_with_vanishing_bracket() -> None:
    p, n, rng = configuration(5)
    v = rng.uniform(0.05, 0.15, n)
    terms = generalized_gradient_terms(p, 1 / v, 1 / v**2, PHI)
    scale = np.abs(terms.interior).max()
    assert np.abs(terms.boundary).max() < 1e-10 * scale
    np.testing.assert_allclose(terms.total, temporal_gradient(p, v, PHI), atol=1e-10 * scale)
    # Any beta proportional to alpha^2 makes the bracket vanish too.
    terms = generalized_gradient_terms(p, 1 / v, 3.0 / v**2, PHI)
    assert np.abs(terms.boundary).max() < 1e-10 * np.abs(terms.interior).max()


# Theorem 1 -----------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [10, 11, 12])
def test_generalized_gradient_needs_its_boundary_terms(seed: int) -> None:
    p, n, rng = configuration(seed)
    alpha = rng.uniform(0.5, 2.0, n)
    beta = rng.uniform(0.5, 2.0, n)  # beta / alpha^2 not constant: the bracket does not vanish
    dens = per_robot_densities(rng, n)
    fd = finite_difference(lambda x: exact_generalized_cost(x, alpha, beta, dens), p)
    terms = generalized_gradient_terms(p, alpha, beta, dens)
    assert relative_error(terms.total, fd) < TOL
    np.testing.assert_array_equal(generalized_gradient(p, alpha, beta, dens), terms.total)
    # Without the boundary terms the match fails by far more than the tolerance.
    assert relative_error(terms.interior, fd) > 100 * TOL
    norm_fd = np.linalg.norm(fd, axis=1)
    assert np.max(np.linalg.norm(terms.boundary, axis=1) / norm_fd) > 100 * TOL


def test_generalized_gradient_shared_density_unequal_weights() -> None:
    p, n, rng = configuration(13)
    alpha = rng.uniform(0.5, 2.0, n)
    beta = rng.uniform(0.5, 2.0, n)
    fd = finite_difference(lambda x: exact_generalized_cost(x, alpha, beta, PHI), p)
    terms = generalized_gradient_terms(p, alpha, beta, PHI)
    assert relative_error(terms.total, fd) < TOL
    assert relative_error(terms.interior, fd) > 100 * TOL


def test_generalized_gradient_lines_huge_circle_and_custom_domain() -> None:
    # Equal alphas give straight bisectors, a nearly equal pair a circle of radius ~1e7.
    p, n, rng = configuration(60)
    alpha = np.ones(n)
    alpha[::2] = 1.5
    alpha[1] = 1 + 1e-7
    beta = rng.uniform(0.5, 2.0, n)
    dens = per_robot_densities(rng, n)
    domain = (-2.0, 1.0, -1.0, 1.5)
    fd = finite_difference(lambda x: exact_generalized_cost(x, alpha, beta, dens, domain), p)
    terms = generalized_gradient_terms(p, alpha, beta, dens, domain)
    assert relative_error(terms.total, fd) < TOL
    assert relative_error(terms.interior, fd) > 100 * TOL


# Corollaries 2 and 3 -------------------------------------------------------------------------


@pytest.mark.parametrize("seed", [20, 21])
def test_locational_gradient_matches_finite_difference(seed: int) -> None:
    p, _, _ = configuration(seed)
    fd = finite_difference(lambda x: exact_cost(x, PHI, "voronoi"), p)
    assert relative_error(locational_gradient(p, PHI), fd) < TOL
    fd_uniform = finite_difference(lambda x: exact_cost(x, 1.0, "voronoi"), p)
    assert relative_error(locational_gradient(p, 1.0), fd_uniform) < TOL


@pytest.mark.parametrize("seed", [30, 31])
def test_heterogeneous_gradient_matches_finite_difference(seed: int) -> None:
    p, n, rng = configuration(seed)
    dens = per_robot_densities(rng, n)
    fd = finite_difference(lambda x: exact_generalized_cost(x, 1.0, 1.0, dens), p)
    grad = heterogeneous_gradient(p, dens)
    assert relative_error(grad, fd) < TOL
    # Theorem 1 with alpha = beta = 1 is the same formula written differently.
    np.testing.assert_allclose(
        generalized_gradient(p, 1.0, 1.0, dens), grad, atol=1e-10 * np.abs(grad).max()
    )
    # The boundary term of Corollary 3 is not negligible here.
    interior_only = generalized_gradient_terms(p, 1.0, 1.0, dens).interior
    assert relative_error(interior_only, fd) > 100 * TOL


# The misprint in (10) ------------------------------------------------------------------------


def test_printed_bracket_fails_with_per_robot_densities() -> None:
    # MW weights with per-robot densities: the printed (10) (phi_i in both terms) makes the
    # bracket vanish on the boundary; the derivation (13) (phi_j in the j term) does not.
    p, n, rng = configuration(40)
    v = rng.uniform(0.05, 0.15, n)
    alpha, beta = 1 / v, 1 / v**2
    dens = per_robot_densities(rng, n)
    fd = finite_difference(lambda x: exact_generalized_cost(x, alpha, beta, dens), p)
    derived = generalized_gradient_terms(p, alpha, beta, dens)
    printed = generalized_gradient_terms(p, alpha, beta, dens, bracket="printed")
    assert relative_error(derived.total, fd) < TOL
    assert relative_error(printed.total, fd) > 100 * TOL
    assert np.abs(printed.boundary).max() < 1e-10 * np.abs(printed.interior).max()


def test_printed_bracket_fails_with_general_weights() -> None:
    p, n, rng = configuration(41)
    alpha = rng.uniform(0.5, 2.0, n)
    beta = rng.uniform(0.5, 2.0, n)
    dens = per_robot_densities(rng, n)
    fd = finite_difference(lambda x: exact_generalized_cost(x, alpha, beta, dens), p)
    printed = generalized_gradient_terms(p, alpha, beta, dens, bracket="printed").total
    assert relative_error(printed, fd) > 100 * TOL
    # With one shared density the two forms coincide.
    a = generalized_gradient_terms(p, alpha, beta, PHI).total
    b = generalized_gradient_terms(p, alpha, beta, PHI, bracket="printed").total
    np.testing.assert_array_equal(a, b)


# The cost itself -----------------------------------------------------------------------------


def test_generalized_cost_reduces_to_temporal_cost() -> None:
    p, n, rng = configuration(50)
    v = rng.uniform(0.05, 0.15, n)
    expected = exact_cost(p, PHI, "mw", v)
    assert exact_generalized_cost(p, 1 / v, 1 / v**2, PHI) == pytest.approx(expected, rel=1e-13)
    assert exact_generalized_cost(p, 1.0, 1.0, [PHI] * n) == pytest.approx(
        exact_cost(p, PHI, "voronoi"), rel=1e-13
    )


def test_generalized_cost_matches_the_grid() -> None:
    p, n, rng = configuration(51)
    alpha = rng.uniform(0.5, 2.0, n)
    beta = rng.uniform(0.5, 2.0, n)
    dens = per_robot_densities(rng, n)
    grid = GridPartitioner(None, 1.0, (200, 320))
    on_grid = generalized_cost(grid, p, alpha, beta, dens)
    exact = exact_generalized_cost(p, alpha, beta, dens)
    assert exact == pytest.approx(on_grid, rel=1e-3)  # measured 2.0e-4 at 200 x 320


# Arguments -----------------------------------------------------------------------------------


def test_argument_errors() -> None:
    p = np.array([[0.0, 0.0], [0.5, 0.1], [-0.5, 0.3]])
    with pytest.raises(ValueError, match=r"alpha must have shape \(3,\)"):
        exact_generalized_cost(p, [1.0, 2.0], 1.0, PHI)
    with pytest.raises(ValueError, match="beta must be finite and positive"):
        generalized_gradient(p, 1.0, [1.0, 0.0, 1.0], PHI)
    with pytest.raises(ValueError, match="densities must hold 3 densities"):
        generalized_gradient(p, 1.0, 1.0, [PHI, PHI])
    with pytest.raises(TypeError, match=r"densities\[1\]"):
        heterogeneous_gradient(p, [PHI, "dense", PHI])
    with pytest.raises(ValueError, match="bracket must be"):
        generalized_gradient_terms(p, 1.0, 1.0, PHI, bracket="paper")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="speeds must be finite and positive"):
        temporal_gradient(p, [0.1, -0.1, 0.1], PHI)
