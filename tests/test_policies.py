"""Coverage policies: registry, settings, the saturated centroid law, cells and costs."""

from __future__ import annotations

import numpy as np
import pytest

from coverage_policies import (
    Domain,
    cell_moments,
    grid_partitioner,
    locational_cost,
    power_cost,
    temporal_cost,
)
from coverage_policies.policies import (
    PAPER_DENSITY,
    POLICIES,
    CoveragePolicy,
    CoverageSettings,
    get_policy,
    lloyd,
    paper_setting,
    saturated_law,
    temporal,
)

RES = (100, 160)  # coarse grid: these tests check the law, not the grid's accuracy
ARENA = Domain()


def random_positions(n: int, rng: np.random.Generator, *, corner: bool = False) -> np.ndarray:
    if corner:  # clustered in one corner: every centroid is far away
        return np.column_stack([rng.uniform(-1.6, -1.2, n), rng.uniform(-1.0, -0.7, n)])
    return np.column_stack([rng.uniform(-1.6, 1.6, n), rng.uniform(-1.0, 1.0, n)])


def settings_for(speeds: np.ndarray, gains: np.ndarray, **kw: object) -> CoverageSettings:
    return CoverageSettings(speeds=speeds, gains=gains, resolution=RES, **kw)  # type: ignore[arg-type]


# -- registry ---------------------------------------------------------------------------------


def test_registry_names_and_kinds() -> None:
    assert list(POLICIES) == ["lloyd", "power", "temporal"]
    assert {k: p.kind for k, p in POLICIES.items()} == {
        "lloyd": "voronoi",
        "power": "power",
        "temporal": "mw",
    }
    assert get_policy("temporal") is POLICIES["temporal"]
    assert get_policy(POLICIES["power"]) is POLICIES["power"]


@pytest.mark.parametrize("bad", ["voronoi", "Lloyd", "", 3])
def test_unknown_policy_lists_valid_names(bad: object) -> None:
    with pytest.raises(ValueError) as err:
        get_policy(bad)  # type: ignore[arg-type]
    assert str(err.value) == f"unknown policy {bad!r}; valid names: 'lloyd', 'power', 'temporal'"


# -- settings ---------------------------------------------------------------------------------


def test_paper_setting_numbers() -> None:
    s = paper_setting()
    r = np.array([2, 3, 1, 1, 2, 2, 3, 2, 2, 3])
    np.testing.assert_allclose(s.speeds, 0.05 * r, rtol=0, atol=1e-15)
    np.testing.assert_allclose(s.gains, r / 3, rtol=0, atol=1e-15)
    assert sorted(set(np.round(s.speeds, 12))) == [0.05, 0.1, 0.15]
    assert s.density is PAPER_DENSITY
    assert s.domain.as_tuple() == (-1.6, 1.6, -1.0, 1.0)
    assert s.resolution == (400, 640)
    assert s.method == "grid" and s.saturate
    # speed_scale scales the speeds, not the gains.
    t = paper_setting(speed_scale=1.52)
    np.testing.assert_allclose(t.speeds, 1.52 * 0.05 * r, rtol=1e-15)
    np.testing.assert_array_equal(t.gains, s.gains)
    with pytest.raises(ValueError, match="speed_scale must be positive"):
        paper_setting(speed_scale=0.0)


def test_paper_setting_reads_sigma_either_way() -> None:
    # At a Gaussian's centre (23) peaks at 0.5 / (2 pi s^2) (the other one adds < 3e-4):
    # s^2 = 0.3 as printed, 0.09 read as a standard deviation.
    printed = float(paper_setting().density(0.8, 0.8))
    std = float(paper_setting(sigma_reading="standard_deviation").density(0.8, 0.8))
    assert printed == pytest.approx(0.5 / (2 * np.pi * 0.3), rel=3e-4)
    assert std == pytest.approx(0.5 / (2 * np.pi * 0.09), rel=1e-6)
    with pytest.raises(ValueError, match=r"sigma_reading must be one of .* got 'variance'"):
        paper_setting(sigma_reading="variance")


def test_power_weight_mappings() -> None:
    s = paper_setting()
    np.testing.assert_array_equal(s.power_weight_vector(), s.speeds)  # "speed": w_i = v_i
    scaled = paper_setting(power_weights="scaled")
    # Default w_max = 0.5 sqrt(6.4 m^2 / 10) = 0.4 m for the fastest robots.
    np.testing.assert_allclose(scaled.power_weight_vector(), 0.4 * s.speeds / 0.15, rtol=1e-14)
    custom = paper_setting(power_weights="scaled", power_weight_max=0.6)
    assert custom.power_weight_vector().max() == pytest.approx(0.6, rel=1e-15)
    explicit = paper_setting(power_weights=np.linspace(0.0, 0.9, 10))
    np.testing.assert_array_equal(explicit.power_weight_vector(), np.linspace(0.0, 0.9, 10))


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"speeds": [0.1, -0.1]}, "speeds must be positive"),
        ({"speeds": [[0.1, 0.2]]}, r"speeds must have shape \(N,\)"),
        ({"gains": [1.0, 1.0, 1.0]}, r"gains must have shape \(2,\)"),
        ({"gains": [1.0, 0.0]}, "gains must be positive"),
        ({"method": "mesh"}, "method must be 'grid' or 'exact'"),
        ({"resolution": (0, 10)}, "resolution rows must be a positive integer"),
        ({"power_weights": "speeds"}, "power_weights must be 'speed', 'scaled'"),
        ({"power_weights": [0.1, 0.2, 0.3]}, r"power_weights must have shape \(2,\)"),
        ({"power_weight_max": -1.0}, "power_weight_max must be None or finite and positive"),
        ({"clip_tolerance": -0.1}, "clip_tolerance must be finite and nonnegative"),
    ],
)
def test_settings_validation(changes: dict[str, object], message: str) -> None:
    fields: dict[str, object] = {"speeds": [0.1, 0.2], "gains": [1.0, 1.0]}
    fields.update(changes)
    with pytest.raises(ValueError, match=message):
        CoverageSettings(**fields)  # type: ignore[arg-type]


def test_settings_arrays_are_read_only() -> None:
    s = settings_for(np.array([0.1, 0.2]), np.array([1.0, 2.0]))
    with pytest.raises(ValueError):
        s.speeds[0] = 1.0
    assert s.replace(saturate=False).saturate is False
    np.testing.assert_array_equal(CoverageSettings(speeds=[0.1, 0.2]).gains, [1.0, 1.0])


# -- the law ----------------------------------------------------------------------------------


def test_saturated_law_numbers() -> None:
    p = np.array([[0.0, 0.0], [1.0, 0.0], [0.5, 0.5]])
    c = np.array([[0.3, 0.4], [1.0, 0.0], [0.5, 0.45]])
    v = np.array([0.1, 0.1, 0.1])
    k = np.array([1.0, 1.0, 1.0])
    u, d = saturated_law(p, c, v, k)
    np.testing.assert_allclose(d, [0.5, 0.0, 0.05], atol=1e-15)
    np.testing.assert_allclose(u[0], [0.06, 0.08], atol=1e-15)  # capped at v = 0.1 along c - p
    np.testing.assert_array_equal(u[1], [0.0, 0.0])  # on its centroid: exactly 0, no NaN
    np.testing.assert_allclose(u[2], [0.0, -0.05], atol=1e-15)  # k d = 0.05 < v: unsaturated
    unsat, _ = saturated_law(p, c, v, k, saturate=False)
    np.testing.assert_allclose(unsat, -(p - c), atol=1e-15)


@pytest.mark.parametrize("seed", range(6))
def test_temporal_never_exceeds_own_speed(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 8
    v = rng.choice([0.05, 0.1, 0.15], n)
    k = rng.uniform(0.1, 20.0, n)  # large gains: most robots saturate
    s = settings_for(v, k)
    pol = POLICIES["temporal"]
    for corner in (False, True):
        p = random_positions(n, rng, corner=corner)
        out = pol.step(p, s)
        speed = np.hypot(out.velocities[:, 0], out.velocities[:, 1])
        assert np.all(speed <= v + 1e-12)
        sat = k * out.distances > v
        # Saturated robots go at exactly their own top speed, the rest at k_i d_i.
        np.testing.assert_allclose(speed[sat], v[sat], rtol=1e-12)
        np.testing.assert_allclose(speed[~sat], (k * out.distances)[~sat], rtol=1e-12)
        if corner:  # far from the centroids, (22) binds for most robots
            assert sat.sum() >= n // 2 and out.distances.max() > 1.0


def test_lloyd_unsaturated_is_plain_law() -> None:
    rng = np.random.default_rng(7)
    p = random_positions(6, rng)
    s = settings_for(np.full(6, 0.05), np.full(6, 3.0), saturate=False)
    out = POLICIES["lloyd"].step(p, s)
    _, c = cell_moments(p, s.density, kind="voronoi", resolution=RES)
    np.testing.assert_allclose(out.velocities, -3.0 * (p - c), atol=1e-15)
    # The temporal policy saturates regardless of the setting.
    t = POLICIES["temporal"].step(p, s)
    assert np.hypot(*t.velocities.T).max() <= 0.05 + 1e-12


@pytest.mark.parametrize("seed", range(3))
def test_equal_speeds_temporal_equals_lloyd(seed: int) -> None:
    rng = np.random.default_rng(seed)
    p = random_positions(10, rng)
    s = settings_for(np.full(10, 0.1), rng.uniform(0.2, 2.0, 10))
    np.testing.assert_array_equal(temporal(p.T, s), lloyd(p.T, s))
    a = POLICIES["temporal"].step(p, s)
    b = POLICIES["lloyd"].step(p, s)
    np.testing.assert_array_equal(a.centroids, b.centroids)
    # Costs differ only by the constant 1 / v^2.
    assert a.cost == pytest.approx(b.cost / 0.01, rel=1e-12)


def test_velocities_chase_the_right_centroids() -> None:
    rng = np.random.default_rng(11)
    s = paper_setting(resolution=RES, power_weights="scaled")
    p = random_positions(10, rng)
    for name, kind, w in (
        ("lloyd", "voronoi", None),
        ("power", "power", s.power_weight_vector()),
        ("temporal", "mw", s.speeds),
    ):
        out = POLICIES[name].step(p, s)
        mass, c = cell_moments(p, s.density, kind=kind, weights=w, resolution=RES)
        np.testing.assert_array_equal(out.centroids, c)
        np.testing.assert_array_equal(out.masses, mass)
        # Each velocity points from p_i to c_i.
        cross = (c - p)[:, 0] * out.velocities[:, 1] - (c - p)[:, 1] * out.velocities[:, 0]
        np.testing.assert_allclose(cross, 0.0, atol=1e-15)
        assert np.all(np.einsum("ij,ij->i", c - p, out.velocities) >= 0)


def test_costs_match_partition_costs() -> None:
    rng = np.random.default_rng(5)
    s = paper_setting(resolution=RES, power_weights="scaled")
    p = random_positions(10, rng)
    grid = grid_partitioner(s.density, s.domain, RES)
    w = s.power_weight_vector()
    assert POLICIES["lloyd"].step(p, s).cost == pytest.approx(locational_cost(grid, p), rel=1e-12)
    assert POLICIES["power"].step(p, s).cost == pytest.approx(power_cost(grid, p, w), rel=1e-12)
    assert POLICIES["temporal"].step(p, s).cost == pytest.approx(
        temporal_cost(grid, p, s.speeds), rel=1e-12
    )


def test_exact_method_agrees_with_grid() -> None:
    rng = np.random.default_rng(2)
    p = random_positions(10, rng)
    grid = paper_setting()
    exact = paper_setting(method="exact")
    for name in POLICIES:
        a = POLICIES[name].step(p, grid)
        b = POLICIES[name].step(p, exact)
        np.testing.assert_allclose(a.centroids, b.centroids, atol=2e-3)
        assert a.cost == pytest.approx(b.cost, rel=2e-3)


# -- layouts and clipping ---------------------------------------------------------------------


def test_testbed_layout_in_and_out() -> None:
    rng = np.random.default_rng(3)
    p = random_positions(4, rng)
    s = settings_for(np.full(4, 0.1), np.ones(4))
    poses = np.vstack([p.T, rng.uniform(-np.pi, np.pi, 4)])  # (3, N)
    u_points = temporal(p.T, s)
    u_poses = temporal(poses, s)
    assert u_points.shape == (2, 4)
    np.testing.assert_array_equal(u_points, u_poses)
    np.testing.assert_array_equal(u_points, POLICIES["temporal"].step(p, s).velocities.T)
    with pytest.raises(ValueError, match=r"x must be testbed points \(2, N\) or poses \(3, N\)"):
        temporal(p, s)  # (N, 2) rows are the coverage layout, not the testbed's
    with pytest.raises(ValueError, match=r"positions must have shape \(4, 2\)"):
        POLICIES["temporal"].step(p[:3], s)


def test_positions_a_hair_outside_are_clipped() -> None:
    p = np.array([[1.6 + 1e-3, 0.2], [-0.5, -1.0 - 2e-3], [0.3, 0.1]])
    s = settings_for(np.array([0.05, 0.1, 0.15]), np.ones(3))
    out = POLICIES["temporal"].step(p, s)
    inside = np.array([[1.6, 0.2], [-0.5, -1.0], [0.3, 0.1]])
    np.testing.assert_array_equal(out.positions, inside)
    _, c = cell_moments(inside, s.density, kind="mw", weights=s.speeds, resolution=RES)
    np.testing.assert_array_equal(out.centroids, c)
    # The law uses the actual positions, so a robot outside is pulled back in.
    np.testing.assert_allclose(out.distances, np.hypot(*(p - c).T), rtol=1e-15)
    assert out.velocities[0, 0] < 0 and out.velocities[1, 1] > 0
    with pytest.raises(ValueError, match=r"positions\[0\] .* more than clip_tolerance=0.1 m"):
        POLICIES["temporal"].step(p + np.array([0.2, 0.0]), s)


def test_policy_is_a_frozen_value() -> None:
    pol = POLICIES["lloyd"]
    assert isinstance(pol, CoveragePolicy)
    with pytest.raises(AttributeError):
        pol.name = "other"  # type: ignore[misc]
