"""Densities and the domain grid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.special import ndtr

from coverage_policies import (
    CallableDensity,
    Domain,
    GaussianMixture,
    ImageDensity,
    Uniform,
    as_density,
    paper_density,
)
from coverage_policies.partitions import GridPartitioner


def paper_mass_on_box(xmin: float, xmax: float, ymin: float, ymax: float) -> float:
    """Integral of (23) over a box: 0.5 * product of normal-cdf differences per component."""
    sd = math.sqrt(0.3)
    total = 0.0
    for mu in (0.8, -0.8):
        px = ndtr((xmax - mu) / sd) - ndtr((xmin - mu) / sd)
        py = ndtr((ymax - mu) / sd) - ndtr((ymin - mu) / sd)
        total += 0.5 * px * py
    return float(total)


# --- Domain -----------------------------------------------------------------------------------


def test_domain_defaults_to_arena_and_area():
    d = Domain()
    assert d.as_tuple() == (-1.6, 1.6, -1.0, 1.0)
    assert d.area == pytest.approx(6.4)
    xmin, xmax, ymin, ymax = d
    assert (xmin, xmax, ymin, ymax) == (-1.6, 1.6, -1.0, 1.0)
    assert Domain.from_any((0, 2, 0, 1)).area == pytest.approx(2.0)
    assert Domain.from_any(None) == d
    assert Domain(np.int64(0), np.float32(2.0), 0, 1).area == 2.0
    with pytest.raises(TypeError, match="xmin"):
        Domain("0", 1, 0, 1)


@pytest.mark.parametrize(
    ("args", "field"),
    [
        ((1.0, 1.0, 0.0, 1.0), "xmin < xmax"),
        ((0, 1, 2, 1), "ymin < ymax"),
        ((0, math.inf, 0, 1), "xmax"),
        ((math.nan, 1, 0, 1), "xmin"),
    ],
)
def test_domain_validation_names_the_field(args, field):
    with pytest.raises(ValueError, match=field):
        Domain(*args)


def test_domain_from_any_rejects_wrong_length():
    with pytest.raises(ValueError, match="xmin, xmax, ymin, ymax"):
        Domain.from_any((0, 1, 2))


def test_grid_pixel_centres_and_area():
    g = Domain().grid((400, 640))
    assert g.shape == (400, 640)
    assert g.pixel_area == pytest.approx(0.005 * 0.005)
    assert g.x[0] == pytest.approx(-1.6 + 0.0025)
    assert g.x[-1] == pytest.approx(1.6 - 0.0025)
    assert g.y[0] == pytest.approx(-1.0 + 0.0025)  # row 0 at ymin
    X, Y = g.mesh()
    assert X.shape == Y.shape == (400, 640)
    assert Y[399, 0] == pytest.approx(1.0 - 0.0025)


@pytest.mark.parametrize("res", [(0, 10), (10,), (2.5, 3), "ab"])
def test_grid_rejects_bad_resolution(res):
    with pytest.raises(ValueError, match="resolution"):
        Domain().grid(res)


# --- Gaussian mixture ------------------------------------------------------------------------


def test_paper_density_parameters_and_formula_23():
    phi = paper_density()
    np.testing.assert_allclose(phi.weights, [0.5, 0.5])
    np.testing.assert_allclose(phi.means, [[0.8, 0.8], [-0.8, -0.8]])
    np.testing.assert_allclose(phi.covariances, [0.3 * np.eye(2)] * 2)
    q = np.array([[0.1, -0.3], [0.8, 0.8], [-1.5, 0.9]])
    det = 0.3**2
    expect = sum(
        np.exp(-0.5 * ((q - mu) ** 2).sum(1) / 0.3) for mu in (np.array([0.8, 0.8]), -0.8)
    ) / (4 * math.pi * math.sqrt(det))
    np.testing.assert_allclose(phi(q[:, 0], q[:, 1]), expect, rtol=1e-14)
    assert phi(0.8, 0.8).shape == ()


def test_paper_density_grid_mass_matches_erf_product():
    exact = paper_mass_on_box(-1.6, 1.6, -1.0, 1.0)
    assert exact == pytest.approx(0.59572, abs=1e-5)
    grid_mass = GridPartitioner(Domain(), paper_density(), (400, 640)).total_mass
    # Midpoint rule, h = 5 mm: relative error of order h^2 * phi'' / phi ~ 1e-5.
    assert grid_mass == pytest.approx(exact, rel=5e-5)


def test_mixture_general_covariance_pdf_and_sampling():
    cov = np.array([[[0.2, 0.05], [0.05, 0.1]], [[0.05, -0.02], [-0.02, 0.3]]])
    mix = GaussianMixture([1.0, 3.0], [[0.0, 0.0], [1.0, -1.0]], cov)
    # pdf against the textbook formula at one point
    x, y = 0.3, -0.4
    expect = 0.0
    for w, mu, c in zip([1.0, 3.0], [[0.0, 0.0], [1.0, -1.0]], cov, strict=True):
        d = np.array([x, y]) - mu
        expect += (
            w
            * math.exp(-0.5 * d @ np.linalg.solve(c, d))
            / (2 * math.pi * math.sqrt(np.linalg.det(c)))
        )
    assert mix.pdf(x, y) == pytest.approx(expect, rel=1e-13)
    pts = mix.sample(200_000, np.random.default_rng(3))
    assert pts.shape == (200_000, 2)
    mean = 0.25 * np.array([0.0, 0.0]) + 0.75 * np.array([1.0, -1.0])
    np.testing.assert_allclose(pts.mean(0), mean, atol=0.01)
    # P(x > 0.5): component 1 ~ N(0, 0.2), component 2 ~ N(1, 0.05) in x, shares 1/4, 3/4
    p_right = 0.25 * ndtr(-0.5 / math.sqrt(0.2)) + 0.75 * ndtr(0.5 / math.sqrt(0.05))
    assert np.mean(pts[:, 0] > 0.5) == pytest.approx(p_right, abs=0.005)


def test_mixture_parameters_are_read_only_copies():
    w = np.array([1.0])
    mix = GaussianMixture(w, [[0, 0]], [np.eye(2)])
    w[0] = 5.0
    assert mix.weights[0] == 1.0
    with pytest.raises(ValueError):
        mix.weights[0] = 2.0


@pytest.mark.parametrize(
    ("weights", "means", "covs", "field"),
    [
        ([-0.1, 1.0], [[0, 0], [1, 1]], [np.eye(2)] * 2, "weights"),
        ([0.0, 0.0], [[0, 0], [1, 1]], [np.eye(2)] * 2, "weights"),
        ([1.0, 1.0], [[0, np.nan], [1, 1]], [np.eye(2)] * 2, "means"),
        ([1.0, 1.0], [[0, 0], [1, 1]], [np.eye(2), [[1, 2], [2, 1]]], r"covariances\[1\]"),
        ([1.0, 1.0], [[0, 0], [1, 1]], [np.eye(2), [[1, 0.5], [0, 1]]], "symmetric"),
        ([1.0, 1.0], [[0, 0], [1, 1]], [np.eye(2), np.zeros((2, 2))], "positive definite"),
        ([1.0, 1.0], [[0, 0]], [np.eye(2)] * 2, "means"),
        ([1.0], [[0, 0]], [np.eye(2)] * 2, "covariances"),
        ([[1.0]], [[0, 0]], [np.eye(2)], "weights"),
    ],
)
def test_mixture_validation_names_the_field(weights, means, covs, field):
    with pytest.raises(ValueError, match=field):
        GaussianMixture(weights, means, covs)


def test_mixture_upper_bound_bounds_the_pdf():
    phi = paper_density()
    X, Y = Domain().grid((200, 320)).mesh()
    assert phi(X, Y).max() <= phi.upper_bound()
    assert phi.upper_bound() == pytest.approx(2 * 0.5 / (2 * math.pi * 0.3))


# --- Uniform, callable, image ----------------------------------------------------------------


def test_uniform_value_and_shape():
    u = Uniform(2.5)
    out = u(np.zeros((3, 4)), 0.0)
    assert out.shape == (3, 4)
    assert np.all(out == 2.5)
    with pytest.raises(ValueError, match="value"):
        Uniform(-1.0)
    with pytest.raises(ValueError, match="value"):
        Uniform(math.nan)


def test_callable_density_checks_values():
    phi = CallableDensity(lambda x, y: 1.0)  # scalar broadcast to the inputs' shape
    assert phi(np.zeros(5), np.zeros(5)).shape == (5,)
    with pytest.raises(ValueError, match="negative"):
        CallableDensity(lambda x, y: x)(np.array([-1.0, 1.0]), np.zeros(2))
    with pytest.raises(ValueError, match="non-finite"):
        CallableDensity(lambda x, y: np.full_like(x, np.inf))(np.ones(2), np.zeros(2))
    with pytest.raises(ValueError, match="shape"):
        CallableDensity(lambda x, y: np.ones(3))(np.ones(2), np.zeros(2))
    with pytest.raises(TypeError, match="callable"):
        CallableDensity(3.0)


def test_image_density_orientation_and_lookup():
    img = np.array([[1.0, 2.0], [3.0, 4.0]])  # 2 x 2 over [0, 2] x [0, 2]
    lower = ImageDensity(img, (0, 2, 0, 2))
    upper = ImageDensity(img, (0, 2, 0, 2), origin="upper")
    # pixel centres (0.5, 0.5) and (1.5, 1.5)
    assert lower(0.5, 0.5) == 1.0 and lower(1.5, 1.5) == 4.0
    assert upper(0.5, 0.5) == 3.0 and upper(1.5, 1.5) == 2.0
    assert lower(3.0, 0.5) == 0.0  # outside the domain
    bil = ImageDensity(img, (0, 2, 0, 2), interpolation="bilinear")
    assert bil(1.0, 0.5) == pytest.approx(1.5)  # halfway between centres of row 0
    assert bil(1.0, 1.0) == pytest.approx(2.5)
    assert bil(0.1, 0.1) == pytest.approx(1.0)  # constant beyond the outer centres
    assert lower.upper_bound() == 4.0


def test_image_density_grid_round_trip():
    dom = Domain(0, 3, 0, 2)
    X, Y = dom.grid((20, 30)).mesh()
    values = 1.0 + X + 2.0 * Y
    for interp in ("nearest", "bilinear"):
        np.testing.assert_allclose(
            ImageDensity(values, dom, interpolation=interp)(X, Y), values, rtol=1e-12
        )


@pytest.mark.parametrize(
    ("values", "kwargs", "field"),
    [
        ([[1.0, -1.0]], {}, "nonnegative"),
        ([[1.0, np.nan]], {}, "finite"),
        ([1.0, 2.0], {}, "2-D"),
        ([[1.0]], {"origin": "left"}, "origin"),
        ([[1.0]], {"interpolation": "cubic"}, "interpolation"),
    ],
)
def test_image_density_validation(values, kwargs, field):
    with pytest.raises(ValueError, match=field):
        ImageDensity(values, None, **kwargs)


def test_as_density_conversions():
    phi = paper_density()
    assert as_density(phi) is phi
    assert isinstance(as_density(2.0), Uniform)
    wrapped = as_density(lambda x, y: x * 0 + 1)
    assert isinstance(wrapped, CallableDensity)
    with pytest.raises(TypeError, match="density"):
        as_density("not a density")
