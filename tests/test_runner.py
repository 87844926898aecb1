"""The runner's pieces: headings and safety of ideal runs, targets, scoring, results.json,
tables, atomic files, and interrupted or failed runs."""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from coverage_policies.metrics import response_times
from coverage_policies.policies import POLICIES
from robotarium_experiments import runner
from robotarium_experiments.coverage_phase import draw_targets, logged_safety, motion_headings
from robotarium_experiments.outputs import (
    PUBLISHED_TABLE1,
    PUBLISHED_TABLE2,
    atomic_path,
    atomic_write_json,
    atomic_write_text,
    render_tables,
    table1_rows,
    table2_rows,
)
from robotarium_experiments.plan import Plan, build_plan
from robotarium_experiments.results import SCHEMA_VERSION, check_results, subsample_indices
from robotarium_experiments.results_check import parse_results, upgrade_results
from robotarium_experiments.results_schema import Results, Safety
from robotarium_experiments.run_directory import inspect_run, listed_files
from robotarium_experiments.runner import EXIT_INTERRUPTED, execute
from robotarium_experiments.scenario import validate_data
from robotarium_sim.safety import SafetyReport

SMALL = {
    "name": "small",
    "robots": {"count": 4, "speed_ratios": [1, 3, 2, 1]},
    "partition": {"resolution": [50, 80]},
    "backend": {"kind": "ideal"},
    "stop": {"max_steps": 60},
    "targets": {"counts": [200, 500], "sets_of_100": 2},
    "outputs": {"figures": False, "cost_history_points": 10},
}


def small_plan(**changes: dict) -> Plan:
    data = {**SMALL, **changes}
    return build_plan(validate_data(data))


def test_motion_headings_follow_the_motion() -> None:
    p = np.zeros((4, 2, 2))
    p[1:, 0, 0] = [0.1, 0.2, 0.2]  # robot 0 moves +x, then stops
    p[2:, 1, 1] = [-0.1, -0.2]  # robot 1 waits, then moves -y
    h = motion_headings(p, np.array([1.0, 2.0]))
    np.testing.assert_allclose(h[:, 0], [1.0, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(h[:, 1], [2.0, 2.0, -np.pi / 2, -np.pi / 2])


def test_logged_safety_counts_by_the_testbed_rules() -> None:
    # Two robots facing each other 0.2 m apart, then 0.1 m (check points 0.05 m apart).
    p = np.array([[[-0.1, 0.0], [0.1, 0.0]], [[-0.05, 0.0], [0.05, 0.0]], [[1.7, 0.0], [0.5, 0]]])
    h = np.array([[0.0, np.pi]] * 3)
    report = logged_safety(p, h, (-1.6, 1.6, -1.0, 1.0))
    assert report["steps"] == 2
    assert report["collisions"] == 1 and report["boundary_violations"] == 1
    assert report["checked_by"] == "log" and isinstance(report["collisions"], int)


def test_targets_are_seeded_inside_and_in_order() -> None:
    plan = small_plan()
    a, b = draw_targets(plan), draw_targets(plan)
    assert a.sets.shape == (2, 100, 2) and list(a.counts) == [200, 500]
    np.testing.assert_array_equal(a.counts[500], b.counts[500])
    assert np.all(plan.settings.domain.contains(a.counts[500]))
    other = draw_targets(small_plan(targets={"counts": [200, 500], "sets_of_100": 2, "seed": 5}))
    assert not np.array_equal(a.sets, other.sets)


def test_subsample_keeps_first_and_last() -> None:
    assert subsample_indices(5, 10).tolist() == [0, 1, 2, 3, 4]
    idx = subsample_indices(1001, 10)
    assert idx[0] == 0 and idx[-1] == 1000 and idx.size <= 10
    assert np.all(np.diff(idx) > 0)


def test_atomic_files_leave_nothing_half_written(tmp_path: Path) -> None:
    target = tmp_path / "x.json"
    atomic_write_json(target, {"a": np.float64(1.5), "b": np.arange(3)})
    assert json.loads(target.read_text()) == {"a": 1.5, "b": [0, 1, 2]}
    with pytest.raises(ValueError, match="not a finite number"):
        atomic_write_json(target, {"a": float("nan")})
    with pytest.raises(RuntimeError), atomic_path(target) as tmp:
        tmp.write_text("partial")
        raise RuntimeError("crash while writing")
    assert json.loads(target.read_text()) == {"a": 1.5, "b": [0, 1, 2]}  # untouched
    atomic_write_text(tmp_path / "y.txt", "done\n")
    assert sorted(os.listdir(tmp_path)) == ["x.json", "y.txt"]  # no temporary left


def test_tables_put_the_published_numbers_beside_ours() -> None:
    results = {
        "scenario": "t",
        "paper_setting": True,
        "targets": {"counts": [1000, 5000], "sets_of_100": 3},
        "policies": {
            "temporal": {
                "targets": {
                    "1000": {"owner": {"mean": 1.5}, "fastest": {"mean": 1.5}},
                    "5000": {"owner": {"mean": 1.6}, "fastest": {"mean": 1.6}},
                },
                "target_sets": [
                    {"owner": {"mean": 1.4 + i}, "fastest": {"mean": 1.0}} for i in range(3)
                ],
            },
        },
    }
    t1 = table1_rows(results)
    assert [r["temporal"] for r in t1] == [1.4, 2.4, 3.4]
    assert [r["lloyd"] for r in t1] == [None] * 3
    assert [r["published_power"] for r in t1] == list(PUBLISHED_TABLE1["power"])
    t2 = table2_rows(results)
    assert t2[0]["published_lloyd"] == PUBLISHED_TABLE2[1000]["lloyd"] == 1.7767
    assert t2[1]["published_lloyd"] is None  # the paper has no 5,000 row
    md = render_tables(results)
    assert "| 1,000 |  | 1.5000 |  | 1.7767 | 1.4973 | 1.5353 |" in md
    assert "| 1 |  | 1.4000 |  | 1.8500 | 1.5213 | 1.7347 |" in md


def test_check_results_finds_schema_problems() -> None:
    assert check_results([]) == ["results: must be an object"]
    assert "schema_version: missing" in check_results({})


@pytest.fixture(scope="module")
def small_run(tmp_path_factory: pytest.TempPathFactory) -> tuple[Plan, Path, runner.RunReport]:
    plan = small_plan()
    d = tmp_path_factory.mktemp("run")
    return plan, d, execute(plan, d)


def test_small_run_writes_a_conforming_results_file(small_run) -> None:
    _, d, report = small_run
    assert report.exit_code == 0 and report.status == "complete"
    data = json.loads((d / "results.json").read_text())
    assert check_results(data) == []
    assert data == json.loads(json.dumps(report.results))
    lloyd = data["policies"]["lloyd"]
    assert lloyd["steps"] == 60 and not lloyd["converged"]
    assert len(lloyd["cost_history"]) <= 10 and lloyd["cost_history_subsampled"]
    assert lloyd["cost_history_steps"][-1] == 60
    assert sorted(os.listdir(d)) == [
        "provenance.json",
        "results.json",
        "scenario.yaml",
        "table1.csv",
        "table2.csv",
        "tables.md",
        "targets.npz",
        "trajectories.npz",
    ]
    # Broken copies fail the checker: first the structure (the models), in document order.
    bad = json.loads(json.dumps(data))
    bad["policies"]["lloyd"]["safety"]["collisions"] = 0.5
    bad["policies"]["lloyd"]["safety"]["boundary_violations"] = -1
    bad["policies"]["lloyd"]["safety"]["ok"] = 1
    bad["policies"]["power"]["converged"] = "yes"
    bad["policies"]["power"]["extra"] = 1
    del bad["policies"]["temporal"]["cost"]
    assert data["density"]["policies"] == {"kind": "paper", "sigma_reading": "covariance"}
    bad["density"]["targets"]["sigma_reading"] = "variance"
    assert check_results(bad) == [
        "density.targets.sigma_reading: Input should be 'covariance' or 'standard_deviation'",
        "policies.lloyd.safety.boundary_violations: Input should be greater than or equal to 0",
        "policies.lloyd.safety.collisions: Input should be a valid integer",
        "policies.lloyd.safety.ok: Input should be a valid boolean",
        "policies.temporal.cost: missing",
        "policies.power.converged: Input should be a valid boolean",
        "policies.power.extra: not a key of schema version 2",
    ]
    # Then what the models cannot say alone.
    bad = json.loads(json.dumps(data))
    del bad["policies"]["power"]["targets"]["500"]
    bad["policies"]["temporal"]["final_poses"] = [[0, 0]] * 4
    bad["policies"]["lloyd"]["targets"]["200"]["owner"]["median"] = 1e3
    bad["density"]["targets"]["sigma_reading"] = None
    bad["interrupted"] = True
    assert check_results(bad) == [
        "interrupted: must be true exactly when status is 'interrupted'",
        "density.targets.sigma_reading: not a reading of its kind",
        "policies.lloyd.targets.200.owner: needs median <= p95 <= worst",
        "policies.temporal.final_poses: must be 4 x 3 numbers",
        "policies.power.targets: missing counts ['500']",
    ]


def test_the_document_is_the_schema_models_dump(small_run) -> None:
    _, d, _ = small_run
    data = json.loads((d / "results.json").read_text())
    assert data["schema_version"] == SCHEMA_VERSION == 2
    assert Results.model_validate(data).document() == data
    # Every field of the testbed's safety report is in the schema, and nothing else.
    assert set(Safety.model_fields) == {*SafetyReport.__dataclass_fields__, "ok", "checked_by"}


def test_a_version_1_file_is_read_as_version_2(small_run, tmp_path: Path) -> None:
    _, d, _ = small_run
    data = json.loads((d / "results.json").read_text())
    # Version 1 as written before the marker, the Sigma readings and response runs.
    v1 = {k: v for k, v in data.items() if k not in ("phase", "density", "response")}
    v1["schema_version"] = 1
    assert check_results(v1) == []
    parsed = parse_results(v1)
    assert parsed.schema_version == 2 and parsed.response is None and parsed.phase is None
    assert parsed.density.targets.model_dump() == {
        "kind": "paper",
        "sigma_reading": "covariance",
        "weights": None,
        "means": None,
        "covariances": None,
    }
    assert upgrade_results(data) == data
    assert check_results({**data, "schema_version": 3}) == [
        "schema_version: must be one of [1, 2], got 3"
    ]
    broken = json.loads(json.dumps(v1))
    broken["policies"]["lloyd"]["steps"] = -1
    with pytest.raises(ValueError, match=r"(?s)does not conform:\npolicies.lloyd.steps: "):
        parse_results(broken)
    # robotarium-sim check reads either version.
    (tmp_path / "results.json").write_text(json.dumps(v1))
    for name in listed_files(v1):
        (tmp_path / name).write_bytes(b"")
    assert inspect_run(tmp_path).complete


def test_reported_times_equal_a_recomputation(small_run) -> None:
    _, d, _ = small_run
    data = json.loads((d / "results.json").read_text())
    targets = np.load(d / "targets.npz")
    traj = np.load(d / "trajectories.npz")
    speeds = np.array(data["robots"]["speeds"])
    for name, entry in data["policies"].items():
        final = np.array(entry["final_poses"])[:, :2]
        np.testing.assert_array_equal(final, traj[f"{name}_positions"][-1])
        pol = POLICIES[name]
        weights = None if entry["cell_weights"] is None else np.array(entry["cell_weights"])
        for count in data["targets"]["counts"]:
            q = targets[f"count_{count}"]
            assert q.shape == (count, 2)
            own = response_times(final, speeds, q, rule="owner", kind=pol.kind, weights=weights)
            fast = response_times(final, speeds, q, rule="fastest")
            got = entry["targets"][str(count)]
            assert got["owner"]["mean"] == pytest.approx(own.mean, rel=1e-12)
            assert got["owner"]["p95"] == pytest.approx(own.p95, rel=1e-12)
            assert got["fastest"]["median"] == pytest.approx(fast.median, rel=1e-12)
            assert got["fastest"]["mean"] <= got["owner"]["mean"] + 1e-12
        for i, q in enumerate(targets["sets"]):
            own = response_times(final, speeds, q, rule="owner", kind=pol.kind, weights=weights)
            assert entry["target_sets"][i]["owner"]["mean"] == pytest.approx(own.mean, rel=1e-12)
    # The temporal owner rule is the fastest rule by definition (3).
    t = data["policies"]["temporal"]["targets"]["500"]
    assert t["owner"] == t["fastest"]


def test_every_policy_starts_from_the_same_poses(small_run) -> None:
    plan, d, _ = small_run
    traj = np.load(d / "trajectories.npz")
    for name in ("lloyd", "temporal", "power"):
        np.testing.assert_array_equal(traj[f"{name}_positions"][0], plan.initial_poses[:2].T)
    np.testing.assert_array_equal(traj["initial_poses"], plan.initial_poses)


def test_interrupt_keeps_what_finished(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = runner.run_policy

    def stop_at_power(plan, policy, observer=None):
        if policy.name == "power":
            raise KeyboardInterrupt
        return real(plan, policy, observer)

    monkeypatch.setattr(runner, "run_policy", stop_at_power)
    report = execute(small_plan(), tmp_path)
    assert report.exit_code == EXIT_INTERRUPTED == 130
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["status"] == "interrupted" and data["interrupted"] is True
    assert data["stopped_during"] == "policies"
    assert list(data["policies"]) == ["lloyd", "temporal"]
    assert set(data["policies"]["lloyd"]["targets"]) == {"200", "500"}  # still scored
    assert check_results(data) == []
    assert json.loads((tmp_path / "provenance.json").read_text())["status"] == "interrupted"
    assert "interrupted" in (tmp_path / "tables.md").read_text()


def test_failure_is_recorded_then_raised(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    real = runner.run_policy

    def fail_at_temporal(plan, policy, observer=None):
        if policy.name == "temporal":
            raise ValueError("positions[3] lies outside")
        return real(plan, policy, observer)

    monkeypatch.setattr(runner, "run_policy", fail_at_temporal)
    with pytest.raises(ValueError, match="positions"):
        execute(small_plan(), tmp_path)
    data = json.loads((tmp_path / "results.json").read_text())
    assert data["status"] == "failed" and data["error"] == "ValueError: positions[3] lies outside"
    assert check_results(data) == []
    assert list(data["policies"]) == ["lloyd"]
    assert "Traceback" in (tmp_path / "error.txt").read_text()


def test_each_figure_is_written_once_at_its_final_path(tmp_path: Path, monkeypatch) -> None:
    import robotarium_experiments.figures as figures

    paths: dict[str, Path] = {}
    for name in (
        "figure_partition",
        "figure_two_robots",
        "figure_formations",
        "figure_costs",
        "figure_target_sets",
        "figure_time_distributions",
        "figure_lemma2",
        "figure_trajectories",
        "figure_table2",
    ):
        monkeypatch.setattr(
            figures,
            name,
            lambda path, *a, _n=name, **k: (
                paths.setdefault(Path(path).name, Path(path))
                and Path(path).write_bytes(_n.encode())
            ),
        )
    report = execute(small_plan(outputs={"figures": True}), tmp_path)
    assert report.exit_code == 0 and len(report.results["figures"]) == 10
    # The figure functions write atomically themselves: no temporary name around them.
    assert sorted(paths) == sorted(Path(f).name for f in report.results["figures"])
    assert all(path.parent == tmp_path / "figures" for path in paths.values())
    assert (tmp_path / "figures" / "costs.png").read_bytes() == b"figure_costs"
    assert sorted(os.listdir(tmp_path / "figures")) == sorted(paths)


def test_non_convergence_warning_names_the_controller_and_its_gap() -> None:
    from types import SimpleNamespace

    from robotarium_experiments.runner import non_convergence_warning

    distances = np.array([[0.5, 0.2], [0.012, 0.0301]])
    stopped = SimpleNamespace(converged=False, steps=1, distances=distances, tolerance=0.005)
    text = non_convergence_warning("power", SimpleNamespace(run=stopped))  # type: ignore[arg-type]
    assert text is not None and text.startswith("power did not converge")
    assert "largest centroid gap 0.0301 m (tolerance 0.005 m)" in text
    converged = SimpleNamespace(converged=True, steps=1, distances=distances, tolerance=0.005)
    assert non_convergence_warning("power", SimpleNamespace(run=converged)) is None  # type: ignore[arg-type]
