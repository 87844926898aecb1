"""Coverage runs: the ideal single-integrator model (Prop. 1, the paper's comparison) and the
policies on the emulated Robotarium."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from coverage_policies import response_times, sample_targets
from coverage_policies.policies import POLICIES, CoverageSettings, paper_setting
from coverage_policies.runs import RunResult, initial_poses, run_ideal, run_testbed

RES = (100, 160)  # coarse grid for the fast runs; the slow comparison uses the paper's grid

#: Prop. 1 on the grid: the cost may rise by at most this fraction of itself in one step
#: (pixel labels change discretely). Measured: no step of these runs raises it at all.
GRID_NOISE = 1e-4

SETTING = paper_setting(resolution=RES)
SETTING_SCALED = paper_setting(resolution=RES, power_weights="scaled")


def start(seed: int) -> np.ndarray:
    """Seeded starting positions (N, 2) for the paper's 10 robots."""
    return initial_poses(10, np.random.default_rng(seed))[:2].T


@pytest.fixture(scope="module")
def ideal_runs() -> dict[str, tuple[RunResult, CoverageSettings]]:
    p0 = start(1)
    return {
        "lloyd": (run_ideal("lloyd", SETTING, p0), SETTING),
        "temporal": (run_ideal("temporal", SETTING, p0), SETTING),
        "power-speed": (run_ideal("power", SETTING, p0), SETTING),
        "power-scaled": (run_ideal("power", SETTING_SCALED, p0), SETTING_SCALED),
    }


# -- the ideal run ----------------------------------------------------------------------------


@pytest.mark.parametrize("label", ["temporal", "lloyd", "power-speed", "power-scaled"])
def test_prop1_cost_never_increases_and_run_converges(ideal_runs, label: str) -> None:
    run, settings = ideal_runs[label]
    assert run.converged
    assert 0 < run.steps < 5000
    rise = np.diff(run.costs)
    if label == "power-scaled":  # H_p can cross zero; measure against the start
        assert rise.max() <= GRID_NOISE * abs(run.costs[0])
    else:
        assert np.all(rise <= GRID_NOISE * run.costs[:-1])
    assert run.costs[-1] < 0.6 * run.costs[0]
    # Ends at p_i = c_i within the tolerance, and the logged centroids are the policy's own.
    assert run.distances[-1].max() < run.tolerance == 0.005
    assert run.distances[:-1].max(axis=1).min() >= run.tolerance  # stopped at the first
    fresh = POLICIES[run.policy].step(run.final_positions, settings)
    np.testing.assert_array_equal(fresh.centroids, run.centroids)
    np.testing.assert_allclose(run.final_positions, run.centroids, atol=0.005)


def test_ideal_run_is_explicit_euler(ideal_runs) -> None:
    run, settings = ideal_runs["temporal"]
    n = settings.number_of_robots
    assert run.positions.shape == (run.steps + 1, n, 2)
    assert run.costs.shape == (run.steps + 1,)
    assert run.distances.shape == (run.steps + 1, n)
    assert run.velocities.shape == (run.steps, n, 2)
    assert run.dt == 0.033 and run.duration == pytest.approx(0.033 * run.steps)
    np.testing.assert_array_equal(run.positions[1:], run.positions[:-1] + 0.033 * run.velocities)
    speed = np.linalg.norm(run.velocities, axis=2)
    assert np.all(speed <= settings.speeds + 1e-12)
    # (22): robots with k_i d_i > v_i go at exactly v_i, the others at k_i d_i.
    kd = settings.gains * run.distances[:-1]
    sat = kd > settings.speeds
    assert sat[0].sum() >= 3 and not sat[-1].any()  # far at the start, near at the end
    np.testing.assert_allclose(speed[sat], np.broadcast_to(settings.speeds, sat.shape)[sat], 1e-12)
    np.testing.assert_allclose(speed[~sat], kd[~sat], rtol=1e-12)
    assert np.all(settings.domain.contains(run.positions))


def test_exact_run_logs_exact_costs() -> None:
    from coverage_policies.exact import exact_cost

    settings = paper_setting(method="exact")
    p0 = start(0)
    run = run_ideal("temporal", settings, p0, max_steps=5)
    assert run.costs[0] == pytest.approx(
        exact_cost(p0, settings.density, "mw", settings.speeds), rel=1e-12
    )
    assert np.all(np.diff(run.costs) < 0)
    grid = run_ideal("temporal", paper_setting(), p0, max_steps=5)
    np.testing.assert_allclose(run.costs, grid.costs, rtol=1e-3)


def test_zero_steps_and_argument_errors() -> None:
    run = run_ideal("lloyd", SETTING, start(0), max_steps=0)
    assert run.steps == 0 and not run.converged
    assert run.positions.shape == (1, 10, 2) and run.velocities.shape == (0, 10, 2)
    with pytest.raises(ValueError, match=r"positions must have shape \(10, 2\)"):
        run_ideal("lloyd", SETTING, start(0).T)
    with pytest.raises(ValueError, match="tolerance must be finite and positive"):
        run_ideal("lloyd", SETTING, start(0), tolerance=0.0)
    with pytest.raises(ValueError, match="unknown policy 'cortes'"):
        run_ideal("cortes", SETTING, start(0))


def test_temporal_is_fastest_to_targets_one_seed(ideal_runs) -> None:
    """The paper's Table II on one seeded start, coarse grid, 20,000 targets."""
    targets = sample_targets(SETTING.density, 20_000, SETTING.domain, rng=2024)
    means = {}
    for label, (run, settings) in ideal_runs.items():
        pol = POLICIES[run.policy]
        means[label] = response_times(
            run.final_positions,
            settings.speeds,
            targets,
            kind=pol.kind,
            weights=pol.cell_weights(settings),
        ).mean
    best = means.pop("temporal")
    assert 2.2 < best < 2.45  # printed speeds: ~2.3 s, not the published 1.53 s (4(a))
    for label, mean in means.items():
        assert mean > 1.01 * best, (label, mean, best)


# -- initial poses ----------------------------------------------------------------------------


def test_initial_poses_seeded_and_spaced() -> None:
    a = initial_poses(10, np.random.default_rng(4))
    b = initial_poses(10, 4)
    np.testing.assert_array_equal(a, b)
    assert a.shape == (3, 10)
    assert pdist(a[:2].T).min() >= 0.3 - 1e-12
    assert np.abs(a[0]).max() <= 1.35 + 1e-12 and np.abs(a[1]).max() <= 0.75 + 1e-12
    assert np.all(np.abs(a[2]) <= np.pi)
    assert not np.array_equal(a, initial_poses(10, 5))
    with pytest.raises(ValueError, match="rng must be"):
        initial_poses(10, None)  # type: ignore[arg-type]


# -- the testbed ------------------------------------------------------------------------------


def check_testbed_run(run: RunResult, settings: CoverageSettings, steps: int) -> None:
    report = run.safety
    assert report is not None
    assert report.steps == run.steps == steps
    assert report.collisions == 0
    assert report.boundary_violations == 0
    assert report.barrier_failures == 0 and run.barrier_failures == 0
    assert run.costs[-1] < 0.5 * run.costs[0]  # cost decreases overall
    assert run.distances[-1].mean() < 0.2 * run.distances[0].mean()
    assert run.distances[-1].max() < run.distances[0].max()
    assert np.all(np.linalg.norm(run.velocities, axis=2) <= settings.speeds + 1e-12)
    assert run.headings is not None and run.headings.shape == (steps + 1, 10)


@pytest.mark.parametrize(
    ("name", "point"),
    [("temporal", "centre"), ("temporal", "projected"), ("lloyd", "centre"), ("power", "centre")],
)
def test_testbed_kinematic(name: str, point: str) -> None:
    poses = initial_poses(10, 0)
    settings = SETTING_SCALED if name == "power" else SETTING
    run = run_testbed(name, settings, poses, backend="kinematic", max_steps=400, policy_point=point)
    check_testbed_run(run, settings, 400)
    ahead = 0.05 * np.vstack([np.cos(poses[2]), np.sin(poses[2])]) if point == "projected" else 0
    np.testing.assert_allclose(run.positions[0], (poses[:2] + ahead).T, atol=1e-15)


def test_testbed_pybullet_temporal() -> None:
    pytest.importorskip("pybullet")
    run = run_testbed("temporal", SETTING, rng=0, backend="pybullet", max_steps=300)
    check_testbed_run(run, SETTING, 300)


def test_testbed_argument_errors() -> None:
    with pytest.raises(ValueError, match="rng is required when poses is None"):
        run_testbed("temporal", SETTING, backend="kinematic", max_steps=1)
    with pytest.raises(ValueError, match=r"poses must have shape \(3, 10\)"):
        run_testbed("temporal", SETTING, np.zeros((3, 4)), backend="kinematic", max_steps=1)
    with pytest.raises(ValueError, match="policy_point must be 'centre' or 'projected'"):
        run_testbed("temporal", SETTING, rng=0, backend="kinematic", policy_point="ahead")


# -- slow: the paper's comparison and a converged testbed run ---------------------------------


@pytest.mark.slow
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_paper_table2_temporal_is_fastest(seed: int) -> None:
    """Paper's grid, 100,000 targets, each controller's own partition and the owner rule.

    Measured (printed speeds): temporal 2.32-2.34 s; Lloyd 1.19-1.28 times that; power with
    w_i = v_i 1.16-1.24 times; power with the scaled weights (w_max = 0.4 m) 1.05-1.08 times.
    """
    full = paper_setting()
    scaled = paper_setting(power_weights="scaled")
    targets = sample_targets(full.density, 100_000, full.domain, rng=2024)
    p0 = start(seed)
    means = {}
    for label, name, settings in (
        ("lloyd", "lloyd", full),
        ("temporal", "temporal", full),
        ("power-speed", "power", full),
        ("power-scaled", "power", scaled),
    ):
        run = run_ideal(name, settings, p0)
        assert run.converged, label
        pol = POLICIES[name]
        means[label] = response_times(
            run.final_positions,
            settings.speeds,
            targets,
            kind=pol.kind,
            weights=pol.cell_weights(settings),
        ).mean
    best = means.pop("temporal")
    for label, mean in means.items():
        assert mean > 1.02 * best, (label, mean, best)


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["kinematic", "pybullet"])
def test_testbed_temporal_converges(backend: str) -> None:
    pytest.importorskip("pybullet")
    settings = paper_setting()
    run = run_testbed("temporal", settings, rng=0, backend=backend, max_steps=4000)
    assert run.converged
    check_testbed_run(run, settings, run.steps)
