"""Scenario files: the bundled ones, the schema's messages, overrides and the resolved plan."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.distance import pdist

from coverage_policies.densities import GaussianMixture, Uniform
from coverage_policies.policies import PAPER_DENSITIES, PAPER_DENSITY
from robotarium_experiments.plan import build_plan, resolve_speeds
from robotarium_experiments.scenario import (
    Scenario,
    ScenarioError,
    apply_overrides,
    dump_scenario,
    load_scenario,
    parse_yaml,
    validate_data,
)

REPO = Path(__file__).resolve().parents[1]
# Sweep files (sweep_*.yaml) sit beside the scenarios they vary; they are not scenarios.
SCENARIOS = sorted(
    p for p in (REPO / "scenarios").glob("*.yaml") if not p.name.startswith("sweep_")
)
BUNDLED = {"paper", "paper_printed_sigma", "two_robots", "uniform", "fifty_robots"}


def problems_of(data: object) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        build_plan(validate_data(data))
    return info.value.problems


def write(tmp_path: Path, text: str, name: str = "s.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


# -- the bundled scenarios --------------------------------------------------------------------


def test_all_bundled_scenarios_are_there() -> None:
    assert {p.stem for p in SCENARIOS} >= BUNDLED


@pytest.mark.parametrize("path", SCENARIOS, ids=lambda p: p.stem)
def test_bundled_scenario_validates_and_round_trips(path: Path) -> None:
    scenario = load_scenario(path)
    assert scenario.name == path.stem
    plan = build_plan(scenario)
    n = plan.number_of_robots
    assert plan.initial_poses.shape == (3, n)
    assert np.all(plan.settings.domain.contains(plan.initial_poses[:2].T))
    if n > 1:  # every start is a lattice or explicit pose at least a robot apart
        assert pdist(plan.initial_poses[:2].T).min() >= 0.3 - 1e-9
    # The resolved dump loads back to the same scenario.
    again = validate_data(parse_yaml(dump_scenario(scenario)))
    assert again == scenario


def test_paper_yaml_is_the_papers_experiment() -> None:
    plan = build_plan(load_scenario(REPO / "scenarios" / "paper.yaml"))
    sc = plan.scenario
    r = np.array([2, 3, 1, 1, 2, 2, 3, 2, 2, 3], dtype=float)
    np.testing.assert_allclose(plan.speeds, 0.15 * r / 3, rtol=1e-15)
    np.testing.assert_allclose(plan.gains, r / 3, rtol=1e-15)
    # Sigma = 0.3 I read as a standard deviation; the printed reading is the other file's.
    assert plan.settings.density is PAPER_DENSITIES["standard_deviation"]
    printed = build_plan(load_scenario(REPO / "scenarios" / "paper_printed_sigma.yaml"))
    assert printed.settings.density is PAPER_DENSITY
    np.testing.assert_array_equal(printed.initial_poses, plan.initial_poses)
    np.testing.assert_array_equal(printed.speeds, plan.speeds)
    assert plan.settings.resolution == (400, 640) and plan.settings.method == "grid"
    assert plan.settings.domain.as_tuple() == (-1.6, 1.6, -1.0, 1.0)
    assert [p.name for p in plan.policies] == ["lloyd", "temporal", "power"]
    assert sc.backend.kind == "pybullet" and sc.barrier.kind == "si_with_boundary"
    assert (sc.barrier.gain, sc.barrier.safety_radius, sc.barrier.magnitude_limit) == (
        100.0,
        0.17,
        0.2,
    )
    assert sc.targets.counts == [1000, 10_000, 100_000] and sc.targets.sets_of_100 == 3
    assert not sc.outputs.video and sc.outputs.figures
    assert plan.paper_setting and plan.warnings == ()
    # scaled power weights: w_i = 0.4 m v_i / max v
    np.testing.assert_allclose(plan.settings.power_weight_vector(), 0.4 * r / 3, rtol=1e-12)


def test_paper_response_yaml_is_paper_yaml_plus_the_response() -> None:
    paper = load_scenario(REPO / "scenarios" / "paper.yaml").model_dump()
    response = load_scenario(REPO / "scenarios" / "paper_response.yaml").model_dump()
    assert response.pop("response")["certificate"] == "body_safe"
    assert paper.pop("response") is None
    for key in ("name", "description"):
        paper.pop(key), response.pop(key)
    assert response == paper


@pytest.mark.parametrize("backend", ["ideal", "kinematic", "pybullet"])
def test_no_backend_takes_speeds_over_the_robots(backend: str) -> None:
    # The fitted factor 1.52 of the published times: 0.228 m/s, over the GRITSbot's 0.2.
    data = {"backend": {"kind": backend}, "robots": {"speed_scale": 1.52}}
    with pytest.raises(ScenarioError) as info:
        build_plan(validate_data(data))
    assert info.value.problems == [
        "robots.top_speed: robots [1, 6, 9] would drive at up to 0.228 m/s (speed_scale 1.52), "
        "above the robot's 0.2 m/s"
    ]
    with pytest.raises(ScenarioError, match=r"robots\.speeds: robots \[1\] would drive at up"):
        build_plan(validate_data({"backend": {"kind": backend}, "robots": {"speeds": [0.1, 0.21]}}))
    build_plan(validate_data({"backend": {"kind": backend}, "robots": {"speeds": [0.1, 0.2]}}))


def test_other_bundled_scenarios() -> None:
    two = build_plan(load_scenario(REPO / "scenarios" / "two_robots.yaml"))
    assert two.speeds.tolist() == pytest.approx([0.15, 0.05])
    fifty = build_plan(load_scenario(REPO / "scenarios" / "fifty_robots.yaml"))
    assert fifty.number_of_robots == 50
    np.testing.assert_allclose(fifty.speeds[:6], [0.05, 0.1, 0.15] * 2)
    assert isinstance(fifty.settings.density, GaussianMixture) and not fifty.paper_setting
    uniform = build_plan(load_scenario(REPO / "scenarios" / "uniform.yaml"))
    assert isinstance(uniform.settings.density, Uniform)


# -- defaults and resolution ------------------------------------------------------------------


def test_empty_file_is_the_paper_with_printed_speeds(tmp_path: Path) -> None:
    plan = build_plan(load_scenario(write(tmp_path, "", "empty.yaml")))
    assert plan.scenario.name == "empty"
    assert plan.number_of_robots == 10 and plan.speeds.max() == pytest.approx(0.15)
    assert plan.scenario.policies.power_weights == "speed"
    assert plan.scenario.stop.tolerance == 0.005 and plan.scenario.stop.max_steps == 20_000


def test_lists_cycle_to_count_and_gains_follow_speeds() -> None:
    sc = validate_data({"robots": {"count": 5, "speed_ratios": [1, 3], "speed_scale": 2.0}})
    speeds, gains = resolve_speeds(sc)
    np.testing.assert_allclose(speeds, 2 * 0.15 * np.array([1, 3, 1, 3, 1]) / 3)
    np.testing.assert_allclose(gains, np.array([1, 3, 1, 3, 1]) / 3)
    sc = validate_data({"robots": {"speeds": [0.1, 0.05], "gains": [1.0]}})
    speeds, gains = resolve_speeds(sc)
    assert speeds.tolist() == [0.1, 0.05] and gains.tolist() == [1.0, 1.0]


def test_seeds_draw_the_same_poses_and_differ_between_seeds() -> None:
    a = build_plan(validate_data({"seed": 3})).initial_poses
    b = build_plan(validate_data({"seed": 3})).initial_poses
    c = build_plan(validate_data({"seed": 4})).initial_poses
    d = build_plan(validate_data({"seed": 3, "robots": {"initial": {"seed": 9}}})).initial_poses
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c) and not np.array_equal(a, d)


def test_lattice_is_centred_on_the_domain() -> None:
    sc = {
        "domain": {"xmin": 0.0, "xmax": 1.6, "ymin": 0.0, "ymax": 1.0},
        "backend": {"kind": "ideal"},
        "robots": {"count": 4, "initial": {"width": 1.2, "height": 0.6}},
    }
    poses = build_plan(validate_data(sc)).initial_poses
    assert np.all(np.abs(poses[0] - 0.8) <= 0.6 + 1e-12)
    assert np.all(np.abs(poses[1] - 0.5) <= 0.3 + 1e-12)


def test_yaml_12_floats_and_overrides() -> None:
    assert parse_yaml("a: 1e5\nb: -2.5E-3\nc: 7\nd: .nan")["a"] == 100000.0
    data = {"robots": {"speed_ratios": [2, 3, 1]}}
    out = apply_overrides(
        data,
        ["robots.count=5", "stop.max_steps=100", "robots.speed_ratios[1]=4", "targets.counts=[10]"],
    )
    assert out["robots"]["count"] == 5 and out["robots"]["speed_ratios"] == [2, 4, 1]
    assert out["stop"] == {"max_steps": 100} and out["targets"] == {"counts": [10]}
    assert data == {"robots": {"speed_ratios": [2, 3, 1]}}  # not modified
    sc = validate_data(out)
    assert sc.robots.number == 5 and sc.stop.max_steps == 100


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("robots.cont=3", "--set robots.cont: robots has no field 'cont' (did you mean 'count'?)"),
        ("stop.max_steps.x=3", "--set stop.max_steps.x: stop.max_steps is a value, not a section"),
        ("robots.speed_ratios[3]=1", "index 3 is past the end of robots.speed_ratios (3 items)"),
        ("nothing", "--set 'nothing': expected key=value"),
        ("sed=1", "--set sed: the scenario has no field 'sed' (did you mean 'seed'?)"),
        ("robots.count=[1", "--set robots.count: bad value '[1': YAML syntax error"),
    ],
)
def test_bad_overrides_name_the_key(override: str, message: str) -> None:
    with pytest.raises(ScenarioError) as info:
        apply_overrides({"robots": {"speed_ratios": [2, 3, 1]}}, [override])
    assert len(info.value.problems) == 1
    assert message in info.value.problems[0]


# -- the messages of bad files ----------------------------------------------------------------


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({"robots": {"speeds": [0.1, 0.2, 0.1, -0.2]}}, "robots.speeds[3]: must be > 0, got -0.2"),
        ({"robots": {"count": -3}}, "robots.count: must be >= 1, got -3"),
        ({"robots": {"count": "ten"}}, "robots.count: must be an integer, got 'ten'"),
        ({"robots": {"count": 2.0}}, "robots.count: must be an integer, got 2.0"),
        ({"robots": {"cont": 3}}, "robots.cont: unknown field (did you mean 'count'?)"),
        ({"robotz": {}}, "robotz: unknown field (did you mean 'robots'?)"),
        ({"robots": {"top_speed": float("nan")}}, "robots.top_speed: must be a finite number"),
        ({"stop": {"tolerance": float("inf")}}, "stop.tolerance: must be a finite number, got inf"),
        ({"outputs": {"figures": 1}}, "outputs.figures: must be true or false, got 1"),
        ({"targets": {"counts": 1000}}, "targets.counts: must be a list, got 1000"),
        ({"targets": {"counts": [10, 10]}}, "targets.counts[1]: 10 is listed twice"),
        ({"policies": {"names": ["cortes"]}}, "policies.names[0]: must be 'lloyd', 'temporal'"),
        ({"policies": {"names": []}}, "policies.names: must have at least 1 items, got 0"),
        ({"partition": {"method": "hex"}}, "partition.method: must be 'grid' or 'exact'"),
        ({"partition": {"resolution": [400]}}, "partition.resolution: must have at least 2"),
        ({"domain": {"xmin": 1.0, "xmax": 0.0}}, "domain.xmax: must be > xmin = 1.0, got 0.0"),
        (
            {"backend": {"kind": "ideal", "substeps": 2}},
            "backend.substeps: only for kind 'pybullet'",
        ),
        (
            {"robots": {"speeds": [0.1], "speed_ratios": [1]}},
            "robots.speeds: give speeds or speed_ratios, not both",
        ),
        (
            {"robots": {"count": 3, "initial": {"poses": [[0, 0, 0]]}}},
            "robots.initial.poses: has 1 poses but count is 3",
        ),
        (
            {"robots": {"initial": {"poses": [[0, 0]]}}},
            "robots.initial.poses[0]: must have at least 3 items, got 2",
        ),
        (
            {"density": {"kind": "gaussian_mixture", "weights": [1.0]}},
            "density.means: required when kind is 'gaussian_mixture'",
        ),
        (
            {
                "density": {
                    "kind": "gaussian_mixture",
                    "weights": [1],
                    "means": [[0, 0]],
                    "covariances": [[[1, 2], [2, 1]]],
                }
            },
            "density.covariances[0]: must be positive definite",
        ),
        ({"density": {"kind": "uniform", "weights": [1]}}, "density.weights: only for kind"),
        (
            {"policies": {"power_weights": "explicit"}},
            "policies.power_weight_values: required when power_weights is 'explicit'",
        ),
        (
            {"outputs": {"video_policy": "power"}, "policies": {"names": ["lloyd"]}},
            "outputs.video_policy: 'power' is not in policies.names",
        ),
        (
            {"domain": {"xmax": 2.0}},
            "domain: must lie inside the arena (-1.6, 1.6, -1.0, 1.0) on the testbed",
        ),
        ({"name": "a/b"}, "name: must match"),
        ([1, 2], "scenario: must be a mapping of sections, got a list"),
    ],
)
def test_schema_messages(data: object, expected: str) -> None:
    problems = problems_of(data)
    assert any(expected in p for p in problems), problems


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        ({"robots": {"count": 100}}, "robots.initial: "),  # more than the lattice holds
        ({"robots": {"initial": {"width": 4.0}}}, "robots.initial.width: must be <= the domain"),
        (
            {"robots": {"initial": {"poses": [[0, 0, 0], [0.05, 0, 0]]}}},
            "robots.initial.poses[1]: overlaps robot 0 (centres 0.050 m apart",
        ),
        (
            {"robots": {"initial": {"poses": [[0, 0, 0], [1.7, 0, 0]]}}},
            "robots.initial.poses[1]: (1.7, 0) is outside the domain",
        ),
        (
            {"backend": {"kind": "ideal"}, "robots": {"gains": [40.0]}},
            "robots.gains: the ideal backend's Euler step needs dt k_i <= 1",
        ),
    ],
)
def test_plan_messages(data: object, expected: str) -> None:
    problems = problems_of(data)
    assert any(p.startswith(expected) for p in problems), problems


def test_every_problem_is_reported_at_once() -> None:
    problems = problems_of(
        {"robots": {"count": 0, "speeds": [0.1, -1.0]}, "stop": {"max_steps": 0}, "zzz": 1}
    )
    assert len(problems) == 4, problems


def test_duplicate_keys_name_key_path_and_lines(tmp_path: Path) -> None:
    path = write(tmp_path, "seed: 1\nrobots:\n  count: 3\n  count: 4\nstop: {}\nseed: 2\n")
    with pytest.raises(ScenarioError) as info:
        load_scenario(path)
    assert info.value.problems == [
        "robots.count: duplicate key at line 4 (first at line 3)",
        "seed: duplicate key at line 6 (first at line 1)",
    ]


def test_missing_file_and_syntax_error(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match="scenario file not found"):
        load_scenario(tmp_path / "nope.yaml")
    with pytest.raises(ScenarioError, match=r"YAML syntax error at line 2, column 1"):
        load_scenario(write(tmp_path, "robots: [1, 2\n"))
    with pytest.raises(ScenarioError, match="is a directory"):
        load_scenario(tmp_path)


def test_scenario_model_forbids_extra_and_is_strict() -> None:
    assert Scenario.model_config["extra"] == "forbid"
    assert Scenario.model_config["allow_inf_nan"] is False
    problems = problems_of({"seed": "3"})
    assert problems == ["seed: must be an integer, got '3'"]


def test_sigma_readings_build_the_density_and_the_targets_density() -> None:
    from coverage_policies.policies import PAPER_DENSITIES
    from robotarium_experiments.coverage_phase import draw_targets

    printed = build_plan(validate_data({}))
    assert printed.settings.density is PAPER_DENSITY and printed.target_density is PAPER_DENSITY
    std = build_plan(validate_data({"density": {"sigma_reading": "standard_deviation"}}))
    assert std.settings.density is PAPER_DENSITIES["standard_deviation"]
    np.testing.assert_allclose(std.settings.density.covariances[0], 0.09 * np.eye(2))
    # The mixed reading: controllers on (23) as printed, targets with a 0.3 m deviation.
    mixed_data = {
        "targets": {
            "counts": [20000],
            "sets_of_100": 0,
            "density": {"sigma_reading": "standard_deviation"},
        }
    }
    mixed = build_plan(validate_data(mixed_data))
    assert mixed.settings.density is PAPER_DENSITY and mixed.paper_setting
    q = draw_targets(mixed).counts[20000]
    upper = q[q[:, 0] + q[:, 1] > 0]  # the component at (0.8, 0.8), truncated by the arena
    # The arena cuts y at 0.67 sigma from the mean (narrowing it) but x only at 2.7 sigma.
    assert abs(upper[:, 0].mean() - 0.8) < 0.02 and abs(upper[:, 0].std() - 0.3) < 0.02
    printed_q = draw_targets(printed).counts[1000]
    assert printed_q[printed_q.sum(axis=1) > 0, 0].std() > 0.4


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (
            {"density": {"sigma_reading": "variance"}},
            "density.sigma_reading: must be 'covariance' or 'standard_deviation'",
        ),
        (
            {"density": {"kind": "uniform", "sigma_reading": "covariance"}},
            "density.sigma_reading: only for kind 'paper', not 'uniform'",
        ),
        (
            {"targets": {"density": {"kind": "gaussian_mixture"}}},
            "targets.density.weights: required when kind is 'gaussian_mixture'",
        ),
    ],
)
def test_density_reading_messages(data: object, expected: str) -> None:
    assert any(expected in p for p in problems_of(data))


def test_policy_names_of_the_schema_are_the_registered_policies() -> None:
    from typing import get_args

    from coverage_policies.policies import POLICIES
    from robotarium_experiments.scenario import PolicyName

    assert set(get_args(PolicyName)) == set(POLICIES)


def test_scenario_and_sweep_errors_share_one_base() -> None:
    from robotarium_experiments.errors import ProblemsError
    from robotarium_experiments.sweep import SweepError

    for error in (ScenarioError(["a: b", "c: d"]), SweepError(["a: b", "c: d"])):
        assert isinstance(error, ProblemsError) and isinstance(error, ValueError)
        assert error.problems == ["a: b", "c: d"] and str(error) == "a: b\nc: d"
