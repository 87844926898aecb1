"""Exact (gridless) MW, power and Voronoi cells, and their Green's-theorem integrals."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy import integrate

from coverage_policies.exact import (
    Arc,
    Segment,
    build_cells,
    exact_cell_integrals,
    exact_cell_moments,
    exact_cost,
    integrate_cells,
    mw_cells,
    voronoi_cells,
)

DOMAIN = (-1.6, 1.6, -1.0, 1.0)
AREA = 6.4
PAPER_SPEEDS = 0.15 * np.array([2, 3, 1, 1, 2, 2, 3, 2, 2, 3]) / 3


class PaperDensity:
    """Density (23): two Gaussians at (0.8, 0.8) and (-0.8, -0.8), Sigma = 0.3 I, weights 0.5."""

    weights = np.array([0.5, 0.5])
    means = np.array([[0.8, 0.8], [-0.8, -0.8]])
    covariances = np.array([0.3 * np.eye(2), 0.3 * np.eye(2)])

    def __call__(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = np.zeros(np.broadcast_shapes(np.shape(x), np.shape(y)))
        for (mx, my), w in zip(self.means, self.weights, strict=True):
            out += w * np.exp(-((x - mx) ** 2 + (y - my) ** 2) / 0.6) / (2 * math.pi * 0.3)
        return out


PAPER = PaperDensity()


@dataclass
class Mixture:
    """Any object with these three arrays is read as a Gaussian mixture."""

    weights: np.ndarray
    means: np.ndarray
    covariances: np.ndarray


def paper_mass_in_domain() -> float:
    """Integral of (23) over the arena: a product of erf differences per Gaussian."""
    s = math.sqrt(2 * 0.3)
    total = 0.0
    for mx, my in PAPER.means:
        fx = math.erf((1.6 - mx) / s) - math.erf((-1.6 - mx) / s)
        fy = math.erf((1.0 - my) / s) - math.erf((-1.0 - my) / s)
        total += 0.5 * 0.25 * fx * fy
    return total


def random_positions(rng: np.random.Generator, n: int) -> np.ndarray:
    return rng.uniform([-1.55, -0.95], [1.55, 0.95], size=(n, 2))


def closure_gap(cells: list) -> float:
    """Largest distance from a piece's end to the nearest piece start of the same cell."""
    gap = 0.0
    for cell in cells:
        if cell.is_empty:
            continue
        first, last = cell.endpoints()
        d = np.linalg.norm(last[:, None, :] - first[None, :, :], axis=-1).min(axis=1)
        gap = max(gap, float(d.max()))
    return gap


def areas(positions: np.ndarray, kind: str, weights: np.ndarray | None) -> np.ndarray:
    mass, _ = exact_cell_moments(positions, 1.0, kind, weights, DOMAIN)
    return mass


def grid_moments(
    positions: np.ndarray, kind: str, weights: np.ndarray | None, rows: int, cols: int
) -> tuple[np.ndarray, np.ndarray]:
    """Brute force: label pixel centres by argmin of the cost, sum the paper density."""
    n = positions.shape[0]
    x = DOMAIN[0] + (np.arange(cols) + 0.5) * 3.2 / cols
    y = DOMAIN[2] + (np.arange(rows) + 0.5) * 2.0 / rows
    mass = np.zeros(n)
    first = np.zeros((n, 2))
    for r0 in range(0, rows, 250):
        yy, xx = np.meshgrid(y[r0 : r0 + 250], x, indexing="ij")
        d2 = (xx[None] - positions[:, 0, None, None]) ** 2 + (
            yy[None] - positions[:, 1, None, None]
        ) ** 2
        if kind == "mw":
            cost = d2 / weights[:, None, None] ** 2
        elif kind == "power":
            cost = d2 - weights[:, None, None] ** 2
        else:
            cost = d2
        label = np.argmin(cost, axis=0).ravel()
        phi = PAPER(xx, yy).ravel() * (3.2 / cols) * (2.0 / rows)
        mass += np.bincount(label, phi, n)
        first[:, 0] += np.bincount(label, phi * xx.ravel(), n)
        first[:, 1] += np.bincount(label, phi * yy.ravel(), n)
    return mass, first / mass[:, None]


# --- partitions cover the domain -------------------------------------------------------------


@pytest.mark.parametrize("n", [2, 5, 10, 30])
def test_mw_cell_areas_sum_to_the_domain(n: int) -> None:
    rng = np.random.default_rng(100 + n)
    for _ in range(4):
        p = random_positions(rng, n)
        speeds = rng.uniform(1.0, 3.0, n)
        cells = mw_cells(p, speeds, DOMAIN)
        mass = integrate_cells(cells, 1.0, p).mass
        assert abs(mass.sum() - AREA) < 1e-9
        assert mass.min() > 0  # an MW cell always holds its own robot
        assert closure_gap(cells) < 1e-12


@pytest.mark.parametrize("kind", ["power", "voronoi"])
@pytest.mark.parametrize("n", [2, 10, 30])
def test_power_and_voronoi_areas_sum_to_the_domain(kind: str, n: int) -> None:
    rng = np.random.default_rng(200 + n)
    for _ in range(4):
        p = random_positions(rng, n)
        weights = rng.uniform(0.0, 0.5, n) if kind == "power" else None
        cells = build_cells(p, kind, weights, DOMAIN)
        assert abs(integrate_cells(cells, 1.0, p).mass.sum() - AREA) < 1e-9
        assert closure_gap(cells) < 1e-12
        assert all(np.all(c.curvature == 0) for c in cells)  # polygons


def test_n100_mw_partition_is_complete() -> None:
    rng = np.random.default_rng(7)
    p = random_positions(rng, 100)
    speeds = rng.choice(PAPER_SPEEDS, 100)
    assert abs(areas(p, "mw", speeds).sum() - AREA) < 1e-9


def test_clustered_robots_with_large_speed_ratios() -> None:
    # Robots packed in a corner: pruning must stay local, and the outer cells reach the walls.
    rng = np.random.default_rng(17)
    p = rng.normal(0.0, 0.03, size=(120, 2)) + np.array([1.2, 0.7])
    speeds = rng.uniform(0.05, 0.5, 120)
    mass = areas(p, "mw", speeds)
    assert abs(mass.sum() - AREA) < 1e-9
    assert abs(areas(p, "voronoi", None).sum() - AREA) < 1e-9


@pytest.mark.parametrize("kind", ["mw", "power", "voronoi"])
def test_gaussian_masses_sum_to_the_erf_product(kind: str) -> None:
    rng = np.random.default_rng(3)
    expected = paper_mass_in_domain()
    for n in (1, 10, 40):
        p = random_positions(rng, n)
        weights = {"mw": rng.uniform(1.0, 3.0, n), "power": rng.uniform(0, 0.4, n)}.get(kind)
        mass, _ = exact_cell_moments(p, PAPER, kind, weights, DOMAIN)
        assert abs(mass.sum() - expected) < 1e-9


# --- closed forms --------------------------------------------------------------------------


def apollonius(p_i: np.ndarray, p_j: np.ndarray, v_i: float, v_j: float) -> tuple:
    """Lemma 1: centre and radius of the bisector, v_j > v_i."""
    centre = (v_j**2 * p_i - v_i**2 * p_j) / (v_j**2 - v_i**2)
    radius = v_i * v_j * np.linalg.norm(p_i - p_j) / (v_j**2 - v_i**2)
    return centre, radius


def test_paper_fig3_two_robots_three_to_one() -> None:
    # Left robot three times as fast as the right one: the right (slow) one owns a disk.
    p = np.array([[-0.6, 0.0], [0.4, 0.1]])
    speeds = np.array([0.15, 0.05])
    centre, radius = apollonius(p[1], p[0], 0.05, 0.15)
    assert radius < 0.5  # the disk is well inside the arena
    mass, centroid = exact_cell_moments(p, 1.0, "mw", speeds, DOMAIN)
    assert mass[1] == pytest.approx(math.pi * radius**2, rel=1e-12)
    assert np.allclose(centroid[1], centre, atol=1e-12)
    assert mass[0] == pytest.approx(AREA - math.pi * radius**2, rel=1e-12)
    (arc,) = mw_cells(p, speeds, DOMAIN)[1].pieces()
    assert isinstance(arc, Arc) and arc.orientation == 1 and arc.neighbor == 0
    assert np.allclose(arc.centre, centre, atol=1e-12)
    assert arc.radius == pytest.approx(radius, rel=1e-12)
    assert arc.end_angle - arc.start_angle == pytest.approx(2 * math.pi)


def test_fast_robot_cell_has_a_hole() -> None:
    # A slow robot in the middle, a fast one elsewhere: the fast cell is the arena minus a disk.
    p = np.array([[1.0, -0.5], [0.0, 0.2], [-1.2, 0.6]])
    speeds = np.array([3.0, 1.0, 3.0])
    cells = mw_cells(p, speeds, DOMAIN)
    ints = integrate_cells(cells, 1.0, p)
    # The slow robot's cell is the intersection of its two disks; the fast ones' cells have
    # a hole each where that lens is.
    assert abs(ints.mass.sum() - AREA) < 1e-12
    _, r0 = apollonius(p[1], p[0], 1.0, 3.0)
    # Remove robot 2: robot 0's cell is the arena minus one disk, a hole oriented clockwise.
    two = p[:2]
    cells = mw_cells(two, speeds[:2], DOMAIN)
    mass = integrate_cells(cells, 1.0, two).mass
    assert mass[0] == pytest.approx(AREA - math.pi * r0**2, rel=1e-12)
    pieces = cells[0].pieces()
    holes = [a for a in pieces if isinstance(a, Arc)]
    assert len(holes) == 1 and holes[0].orientation == -1
    assert holes[0].end_angle - holes[0].start_angle == pytest.approx(-2 * math.pi)
    assert sum(isinstance(s, Segment) for s in pieces) == 4
    assert mass[1] == pytest.approx(math.pi * r0**2, rel=1e-12)


def test_lemmas_1_and_2_on_random_pairs() -> None:
    rng = np.random.default_rng(12)
    big = (-20.0, 20.0, -20.0, 20.0)  # the whole circle inside
    for _ in range(25):
        p = rng.uniform(-1, 1, size=(2, 2))
        speeds = rng.uniform(0.05, 0.15, 2)
        slow, fast = (0, 1) if speeds[0] < speeds[1] else (1, 0)
        centre, radius = apollonius(p[slow], p[fast], speeds[slow], speeds[fast])
        if radius > 15:
            continue
        cells = mw_cells(p, speeds, big)
        (arc,) = cells[slow].pieces()
        assert isinstance(arc, Arc) and arc.orientation == 1  # Lemma 2: the slow one owns it
        assert np.allclose(arc.centre, centre, atol=1e-9 * radius)
        assert arc.radius == pytest.approx(radius, rel=1e-10)
        assert np.linalg.norm(p[slow] - centre) < radius  # the slow robot is inside
        assert np.linalg.norm(p[fast] - centre) > radius
        # Lemma 1: equal travel times on the circle.
        q = arc.sample(0.01)
        t_slow = np.linalg.norm(q - p[slow], axis=1) / speeds[slow]
        t_fast = np.linalg.norm(q - p[fast], axis=1) / speeds[fast]
        assert np.max(np.abs(t_slow - t_fast) / t_fast) < 1e-10
        hole = [a for a in cells[fast].pieces() if isinstance(a, Arc)]
        assert len(hole) == 1 and hole[0].orientation == -1


def test_equal_speeds_reduce_to_voronoi() -> None:
    rng = np.random.default_rng(5)
    for n in (3, 10, 30):
        p = random_positions(rng, n)
        mw = exact_cell_integrals(p, PAPER, "mw", np.full(n, 0.1), DOMAIN)
        vor = exact_cell_integrals(p, PAPER, "voronoi", None, DOMAIN)
        assert np.max(np.abs(areas(p, "mw", np.full(n, 0.1)) - areas(p, "voronoi", None))) < 1e-10
        assert np.max(np.abs(mw.mass - vor.mass)) < 1e-12
        assert np.max(np.abs(mw.first_moment - vor.first_moment)) < 1e-12
        assert all(np.all(c.curvature == 0) for c in mw_cells(p, np.full(n, 0.1), DOMAIN))


def test_nearly_equal_speeds_approach_voronoi_smoothly() -> None:
    p = np.array([[-0.3, 0.1], [0.4, -0.2], [0.0, 0.6]])
    base = areas(p, "voronoi", None)
    for eps in (1e-3, 1e-6, 1e-9, 1e-12):
        diff = np.abs(areas(p, "mw", np.array([1.0, 1.0 + eps, 1.0 - eps / 2])) - base).max()
        assert 1e-3 * eps < diff < 1e1 * eps  # first order in eps, no blow-up of huge circles


def test_gaussian_full_covariance_against_product_quadrature() -> None:
    density = Mixture(
        weights=np.array([0.7, 0.3, 0.2]),
        means=np.array([[0.3, -0.2], [-1.0, 0.5], [0.45, 0.3]]),
        covariances=np.array(
            [[[0.2, 0.12], [0.12, 0.15]], [[0.05, -0.03], [-0.03, 0.4]], [[0.01, 0], [0, 0.002]]]
        ),
    )

    def pdf(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        out = np.zeros_like(x)
        for w, mu, cov in zip(density.weights, density.means, density.covariances, strict=True):
            d = np.stack([x - mu[0], y - mu[1]], axis=-1)
            quad = np.einsum("...i,ij,...j->...", d, np.linalg.inv(cov), d)
            out += w * np.exp(-0.5 * quad) / (2 * math.pi * math.sqrt(np.linalg.det(cov)))
        return out

    p = np.array([[0.2, 0.1], [-0.5, -0.3]])
    speeds = np.array([1.0, 2.5])
    ints = exact_cell_integrals(p, density, "mw", speeds, DOMAIN)
    centre, radius = apollonius(p[0], p[1], 1.0, 2.5)
    # Reference: polar product rule on the disk (Gauss-Legendre in r, trapezoid in theta, both
    # converged far below the tolerance for this smooth integrand).
    x, wx = np.polynomial.legendre.leggauss(120)
    r = 0.5 * radius * (x + 1)
    theta = np.linspace(0, 2 * math.pi, 800, endpoint=False)
    rr, tt = np.meshgrid(r, theta, indexing="ij")
    qx, qy = centre[0] + rr * np.cos(tt), centre[1] + rr * np.sin(tt)
    weight = (0.5 * radius * wx)[:, None] * rr * (2 * math.pi / theta.size)
    phi = pdf(qx, qy) * weight
    assert ints.mass[0] == pytest.approx(phi.sum(), rel=1e-11)
    assert ints.first_moment[0, 0] == pytest.approx((phi * qx).sum(), rel=1e-11)
    assert ints.first_moment[0, 1] == pytest.approx((phi * qy).sum(), rel=1e-11)
    second = (phi * ((qx - p[0, 0]) ** 2 + (qy - p[0, 1]) ** 2)).sum()
    assert ints.second_moment[0] == pytest.approx(second, rel=1e-11)
    # And the second robot's cell (the rest of the arena): masses add up to the rectangle's.
    x, wx = np.polynomial.legendre.leggauss(200)
    gx, gy = np.meshgrid(1.6 * x, 1.0 * x, indexing="ij")
    total = (pdf(gx, gy) * np.outer(1.6 * wx, 1.0 * wx)).sum()
    assert ints.mass.sum() == pytest.approx(total, rel=1e-11)


# --- against a brute-force grid ------------------------------------------------------------


@pytest.mark.parametrize("kind", ["mw", "power"])
def test_moments_match_a_fine_grid(kind: str) -> None:
    rng = np.random.default_rng(21)
    p = random_positions(rng, 10)
    weights = PAPER_SPEEDS if kind == "mw" else rng.uniform(0.0, 0.3, 10)
    mass, centroid = exact_cell_moments(p, PAPER, kind, weights, DOMAIN)
    g_mass, g_centroid = grid_moments(p, kind, weights, rows=2000, cols=3200)
    full = mass > 1e-3
    assert np.max(np.abs(g_mass[full] - mass[full]) / mass[full]) < 1e-3
    assert np.max(np.linalg.norm(g_centroid[full] - centroid[full], axis=1)) < 2e-4


# --- Corollary 1 ----------------------------------------------------------------------------


def test_corollary_1_gradient_matches_finite_differences() -> None:
    rng = np.random.default_rng(8)
    step = 1e-5
    for _ in range(2):
        p = random_positions(rng, 10)
        mass, centroid = exact_cell_moments(p, PAPER, "mw", PAPER_SPEEDS, DOMAIN)
        grad = (2.0 / PAPER_SPEEDS**2)[:, None] * mass[:, None] * (p - centroid)
        fd = np.zeros_like(p)
        for i in range(10):
            for k in range(2):
                up, down = p.copy(), p.copy()
                up[i, k] += step
                down[i, k] -= step
                h_up = exact_cost(up, PAPER, "mw", PAPER_SPEEDS, DOMAIN)
                h_down = exact_cost(down, PAPER, "mw", PAPER_SPEEDS, DOMAIN)
                fd[i, k] = (h_up - h_down) / (2 * step)
        assert np.max(np.abs(fd - grad)) < 1e-4 * np.max(np.abs(grad))
        assert np.max(np.abs(fd - grad) / np.linalg.norm(grad, axis=1)[:, None]) < 1e-4


def test_costs_are_the_weighted_second_moments() -> None:
    rng = np.random.default_rng(9)
    p = random_positions(rng, 6)
    v = rng.uniform(0.05, 0.15, 6)
    ints = exact_cell_integrals(p, PAPER, "mw", v, DOMAIN)
    assert exact_cost(p, PAPER, "mw", v, DOMAIN) == pytest.approx(
        np.sum(ints.second_moment / v**2), rel=1e-14
    )
    ints = exact_cell_integrals(p, PAPER, "power", v, DOMAIN)
    assert exact_cost(p, PAPER, "power", v, DOMAIN) == pytest.approx(
        np.sum(ints.second_moment - v**2 * ints.mass), rel=1e-14
    )
    # One robot: the second moment of the uniform rectangle about (0, 0) is A (w^2 + h^2) / 12.
    one = exact_cell_integrals(np.zeros((1, 2)), 1.0, "voronoi", None, DOMAIN)
    assert one.second_moment[0] == pytest.approx(AREA * (3.2**2 + 2.0**2) / 12, rel=1e-13)


# --- degenerate configurations --------------------------------------------------------------


def test_coincident_robots_give_one_empty_cell_without_nan() -> None:
    p = np.array([[0.0, 0.0], [0.0, 0.0], [1.0, 0.5]])
    for kind, w, empty in (
        ("mw", np.array([1.0, 1.0, 2.0]), 1),  # equal speeds: the lower index keeps the cell
        ("mw", np.array([1.0, 2.0, 2.0]), 0),  # the faster one takes it
        ("voronoi", None, 1),
        ("power", np.array([0.3, 0.1, 0.2]), 1),
    ):
        mass, centroid = exact_cell_moments(p, PAPER, kind, w, DOMAIN)
        assert mass[empty] == 0.0
        assert np.array_equal(centroid[empty], p[empty])
        assert np.all(np.isfinite(centroid))
        assert abs(areas(p, kind, w).sum() - AREA) < 1e-12


def test_empty_power_cell() -> None:
    p = np.array([[0.0, 0.0], [0.3, 0.0]])
    # The bisector is the line x = (0.09 - 2.25) / 0.6 = -3.6, outside the arena.
    mass, centroid = exact_cell_moments(p, 1.0, "power", np.array([0.0, 1.5]), DOMAIN)
    assert mass[0] == 0.0 and np.array_equal(centroid[0], p[0])
    assert mass[1] == pytest.approx(AREA, rel=1e-14)


def test_internally_tangent_circles() -> None:
    # Collinear robots placed so that both disks of robot 0 touch at one point.
    p = np.array([[0.0, 0.0], [1.0, 0.0], [4.0 / 3.0, 0.0]])
    speeds = np.array([1.0, 2.0, 3.0])
    mass = areas(p, "mw", speeds)
    assert mass[0] == pytest.approx(math.pi * 0.25, rel=1e-12)  # the smaller disk, R = 1/2
    assert abs(mass.sum() - AREA) < 1e-12
    for eps in (1e-7, 1e-11, -1e-11, -1e-7):
        shifted = p.copy()
        shifted[2, 0] += eps
        mass = areas(shifted, "mw", speeds)
        assert abs(mass.sum() - AREA) < 1e-12
        assert abs(mass[0] - math.pi * 0.25) < 2 * abs(eps)


def test_disk_tangent_to_an_edge_and_circle_through_a_corner() -> None:
    # Slow robot at (0, 0.5), fast (3x) at (0, -0.5): disk centre (0, 0.625), R = 0.375, which
    # touches the top edge y = 1.
    p = np.array([[0.0, 0.5], [0.0, -0.5]])
    mass = areas(p, "mw", np.array([1.0, 3.0]))
    assert mass[0] == pytest.approx(math.pi * 0.375**2, rel=1e-12)
    assert abs(mass.sum() - AREA) < 1e-12

    # A disk through the corner (1.6, 1): compare with a 1-D quadrature of its chords.
    from scipy.optimize import brentq

    fast = np.array([0.0, -0.5])

    def miss(t: float) -> float:
        c, r = apollonius(np.array([t, 0.5 * t]), fast, 1.0, 3.0)
        return float(np.linalg.norm(np.array([1.6, 1.0]) - c) - r)

    t = brentq(miss, 0.3, 1.6, xtol=1e-15)
    slow = np.array([t, 0.5 * t])
    c, r = apollonius(slow, fast, 1.0, 3.0)

    def chord(x: float) -> float:
        half = math.sqrt(max(r * r - (x - c[0]) ** 2, 0.0))
        return max(0.0, min(1.0, c[1] + half) - max(-1.0, c[1] - half))

    expected = integrate.quad(chord, c[0] - r, 1.6, epsabs=1e-13, limit=200)[0]
    mass = areas(np.array([slow, fast]), "mw", np.array([1.0, 3.0]))
    assert mass[0] == pytest.approx(expected, rel=1e-9)
    assert abs(mass.sum() - AREA) < 1e-12


def test_lattice_configurations_with_many_cocircular_points() -> None:
    rng = np.random.default_rng(4)
    for _ in range(30):
        n = int(rng.integers(2, 20))
        p = np.stack([rng.integers(-8, 9, n) * 0.2, rng.integers(-5, 6, n) * 0.2], axis=-1)
        kind = str(rng.choice(["mw", "voronoi", "power"]))
        w = {"mw": rng.choice([1.0, 1.5, 2.0, 3.0], n), "power": rng.choice([0, 0.1, 0.2], n)}
        assert abs(areas(p.astype(float), kind, w.get(kind)).sum() - AREA) < 1e-9


def test_bisector_along_an_edge_is_counted_once() -> None:
    # The second robot is the mirror image of the first across the top edge.
    p = np.array([[0.0, 0.5], [0.0, 1.5]])
    mass = areas(p, "voronoi", None)
    assert mass[0] == pytest.approx(AREA, rel=1e-14) and mass[1] == 0.0


# --- boundary representation ----------------------------------------------------------------


def test_loops_are_closed_polylines_with_the_right_signed_area() -> None:
    p = np.array([[1.0, -0.5], [0.0, 0.2], [-1.2, 0.6]])
    speeds = np.array([3.0, 1.0, 3.0])
    cells = mw_cells(p, speeds, DOMAIN)
    exact = areas(p, "mw", speeds)
    for cell, area in zip(cells, exact, strict=True):
        loops = cell.loops(max_step=0.002)
        signed = 0.0
        for loop in loops:
            assert np.allclose(loop[0], loop[-1])
            x, y = loop[:, 0], loop[:, 1]
            signed += 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))
        assert signed == pytest.approx(area, rel=1e-4)
        assert set(cell.neighbors().tolist()) <= {0, 1, 2} - {cell.robot}


def test_voronoi_cells_of_a_grid_are_rectangles() -> None:
    p = np.array([[x, y] for x in (-1.2, -0.4, 0.4, 1.2) for y in (-0.5, 0.5)])
    cells = voronoi_cells(p, DOMAIN)
    mass, centroid = exact_cell_moments(p, 1.0, "voronoi", None, DOMAIN)
    assert np.allclose(mass, 0.8, atol=1e-14)
    assert np.allclose(centroid, p, atol=1e-14)
    assert [c.size for c in cells] == [4] * 8


# --- arguments ------------------------------------------------------------------------------


def test_bad_arguments_are_named() -> None:
    p = np.zeros((3, 2))
    with pytest.raises(ValueError, match=r"positions must have shape \(N, 2\)"):
        exact_cell_moments(np.zeros((2, 3)), 1.0, "voronoi")
    with pytest.raises(ValueError, match="weights must be positive for kind 'mw' \\(the speeds\\)"):
        exact_cell_moments(p, 1.0, "mw", [1.0, 0.0, 1.0])
    with pytest.raises(ValueError, match=r"weights must have shape \(3,\)"):
        exact_cell_moments(p, 1.0, "mw", [1.0, 2.0])
    with pytest.raises(ValueError, match="weights are required"):
        exact_cell_moments(p, 1.0, "mw")
    with pytest.raises(ValueError, match="kind must be one of"):
        exact_cell_moments(p, 1.0, "lloyd")
    with pytest.raises(ValueError, match="xmin < xmax"):
        exact_cell_moments(p, 1.0, "voronoi", None, (1.0, -1.0, 0.0, 1.0))
    with pytest.raises(TypeError, match="density must have weights/means/covariances"):
        exact_cell_moments(p, "uniform", "voronoi")
    bad = Mixture(np.ones(1), np.zeros((1, 2)), np.array([[[1.0, 0.0], [0.0, -1.0]]]))
    with pytest.raises(ValueError, match="positive definite"):
        exact_cell_moments(p, bad, "voronoi")


def test_density_objects_with_uniform_value() -> None:
    p = np.array([[0.0, 0.0], [0.5, 0.2]])
    flat = type("U", (), {"uniform_value": 2.0})()
    mass, _ = exact_cell_moments(p, flat, "voronoi", None, DOMAIN)
    assert mass.sum() == pytest.approx(2.0 * AREA, rel=1e-14)
