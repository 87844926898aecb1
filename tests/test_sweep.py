"""Sweeps: the sweep file schema, expansion into variants, execution on a dask LocalCluster
with atomic runs and resume, failure records, statistics, and the `sweep` subcommand."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from scipy import stats as scipy_stats

from robotarium_experiments.cli import main
from robotarium_experiments.plan import build_plan
from robotarium_experiments.scenario import validate_data
from robotarium_experiments.sweep import (
    SweepError,
    expand,
    load_sweep,
    run_sweep,
    summarize,
)
from robotarium_experiments.sweep.directory import done_ids
from robotarium_experiments.sweep.stats import mean_ci, policy_times, winners

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"

#: A tiny run: ideal backend, coarse grid, few steps and targets.
TINY_FIXED = f"""\
base: {SCENARIOS / "paper.yaml"}
fixed:
  backend.kind: ideal
  partition.resolution: [50, 80]
  targets.counts: [400]
  targets.sets_of_100: 0
  stop.max_steps: 60
"""


def write_sweep(tmp_path: Path, body: str, name: str = "tiny.yaml") -> Path:
    path = tmp_path / name
    path.write_text(TINY_FIXED + body, encoding="utf-8")
    return path


def load(path: Path):
    spec, base, _ = load_sweep(path)
    return spec, expand(spec, base)


def means(directory: Path) -> dict[str, dict[str, float]]:
    out = {}
    for run in sorted((directory / "runs").iterdir()):
        results = json.loads((run / "results.json").read_text())
        out[run.name] = policy_times(results)
    return out


# -- schema and expansion ---------------------------------------------------------------------


def test_grid_expands_seeds_times_values_with_stable_distinct_ids(tmp_path: Path) -> None:
    path = write_sweep(tmp_path, "seeds: 3\nvary:\n  robots.count: [4, 6]\n")
    _, variants = load(path)
    assert len(variants) == 6
    assert [v.overrides for v in variants[:2]] == [
        {"robots.initial.seed": 0, "robots.count": 4},
        {"robots.initial.seed": 1, "robots.count": 4},
    ]
    assert variants[0].id.startswith("s0_count4-")
    assert len({v.id for v in variants}) == 6
    assert [v.id for v in variants] == [v.id for v in load(path)[1]]  # stable
    # The seed reaches the initial poses and nothing else: same targets seed, other poses.
    p0, p1 = (build_plan(validate_data(v.data)) for v in variants[:2])
    assert p0.initial_poses.shape == (3, 4)
    assert np.min(np.linalg.norm(p0.initial_poses[:2] - p1.initial_poses[:2], axis=0)) >= 0
    assert not np.allclose(p0.initial_poses, p1.initial_poses)
    assert variants[0].data["outputs"] == {"figures": False, "video": False, "trajectories": False}
    # A changed fixed field changes every id.
    other = write_sweep(tmp_path, "seeds: 3\nvary:\n  robots.count: [4, 6]\n", "b.yaml")
    other.write_text(other.read_text().replace("max_steps: 60", "max_steps: 61"))
    assert not {v.id for v in variants} & {v.id for v in load(other)[1]}


def test_random_sample_is_seeded_and_without_replacement(tmp_path: Path) -> None:
    body = (
        "mode: random\nsamples: 4\nsample_seed: 7\nvary:\n  robots.count: [3, 4, 5]\n"
        "  robots.speed_scale: [0.5, 1.0, 2.0]\n"
    )
    _, a = load(write_sweep(tmp_path, body))
    _, b = load(write_sweep(tmp_path, body, "again.yaml"))
    assert [v.id for v in a] == [v.id for v in b]
    combos = [tuple(v.overrides.values()) for v in a]
    assert len(set(combos)) == 4
    assert all(c[0] in (3, 4, 5) and c[1] in (0.5, 1.0, 2.0) for c in combos)
    with pytest.raises(SweepError, match=r"samples: 10 is more than the 9 combinations"):
        load(write_sweep(tmp_path, body.replace("samples: 4", "samples: 10"), "c.yaml"))


@pytest.mark.parametrize(
    ("body", "message"),
    [
        ("vary:\n  robots.cont: [3]\n", "vary: --set robots.cont: robots has no field 'cont'"),
        ("fixed2: 1\n", "fixed2: unknown field"),
        ("mode: random\nvary:\n  robots.count: [3]\n", "samples: required when mode is 'random'"),
        ("vary:\n  robots.count: [3, 3]\n", "vary.robots.count[1]: 3 is listed twice"),
        ("seeds: [1, 1]\n", "seeds: a seed is listed twice"),
        ("seeds: 0\n", "seeds: must be a count >= 1 (or a list of seeds >= 0), got 0"),
        ("seeds: [3, -1]\n", "seeds[1]: must be >= 0, got -1"),
        ("seeds: many\n", "seeds: must be a count >= 1 or a list of seeds >= 0, got 'many'"),
        ("vary:\n  robots.count: []\n", "vary.robots.count"),
        (
            "seeds: 2\nseed_field: robots.speeds\n",
            "seed_field: 'robots.speeds' is not a seed; the seeds go into one of seed, "
            "robots.initial.seed, targets.seed, response.seed",
        ),
        (
            "target_count: 77\n",
            "target_count: 77 is not among the base's targets.counts [400], so no run would "
            "score it",
        ),
    ],
)
def test_bad_sweep_files_name_the_field(tmp_path: Path, body: str, message: str) -> None:
    with pytest.raises(SweepError) as caught:
        load_sweep(write_sweep(tmp_path, body))
    assert any(message in p for p in caught.value.problems), caught.value.problems


def test_no_pydantic_codes_in_sweep_messages(tmp_path: Path) -> None:
    with pytest.raises(SweepError) as caught:
        load_sweep(write_sweep(tmp_path, "seeds: [3, -1]\nsamples: 0\n"))
    assert not [p for p in caught.value.problems if "constrained" in p or "list[" in p]


@pytest.mark.parametrize(
    ("body", "problems"),
    [
        (
            "mode: random\nseeds: [1, 1]\nvary: {}\nfixed:\n  robots.count: .nan\n",
            [
                "samples: required when mode is 'random'",
                "vary: mode 'random' samples from vary, which is empty",
                "seeds: a seed is listed twice in [1, 1]",
                "fixed.robots.count: NaN and infinity are not allowed",
            ],
        ),
        # Unknown keys are hinted from the sweep's own fields, not the scenario's.
        ("seed: 3\nrobots: {count: 4}\n", ["seed: unknown field (did you mean 'seeds'?)",
                                          "robots: unknown field"]),
    ],
)  # fmt: skip
def test_sweep_problems_are_one_message_each(tmp_path: Path, body: str, problems: list) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(f"base: {SCENARIOS / 'paper.yaml'}\n{body}")
    with pytest.raises(SweepError) as caught:
        load_sweep(path)
    assert caught.value.problems == problems


def test_fixed_and_varied_values_are_set_as_given(tmp_path: Path) -> None:
    # Values straight from the sweep file (no text round trip): a quoted number stays a
    # string (and fails its variant), 1e3 a float, a list of lists a list of lists.
    body = "vary:\n  robots.speed_ratios: [[1, 2.5]]\n  description: ['1e3', 'yes']\n"
    spec, variants = load(write_sweep(tmp_path, body))
    assert [v.data["description"] for v in variants] == ["1e3", "yes"]
    assert [v.data["robots"]["speed_ratios"] for v in variants] == [[1, 2.5], [1, 2.5]]
    assert variants[0].data["stop"]["max_steps"] == 60
    # The variants' data are copies: changing one leaves the sweep's values alone.
    variants[0].data["robots"]["speed_ratios"].append(9)
    assert spec.vary["robots.speed_ratios"] == [[1, 2.5]]
    assert variants[1].data["robots"]["speed_ratios"] == [1, 2.5]


def test_target_count_must_be_in_every_varied_list_of_counts(tmp_path: Path) -> None:
    path = tmp_path / "counts.yaml"
    path.write_text(
        f"base: {SCENARIOS / 'paper.yaml'}\ntarget_count: 1000\n"
        "vary:\n  targets.counts: [[1000], [500, 600]]\n"
    )
    with pytest.raises(SweepError) as caught:
        load_sweep(path)
    assert caught.value.problems == [
        "target_count: 1000 is not among vary.targets.counts[1] [500, 600], so no run would "
        "score it"
    ]


def test_a_base_that_is_a_sweep_file_is_one_error(tmp_path: Path) -> None:
    own = tmp_path / "self.yaml"
    own.write_text("base: self.yaml\nseeds: 2\n")
    with pytest.raises(SweepError) as caught:
        load_sweep(own)
    assert caught.value.problems == ["base: 'self.yaml' is this sweep file itself, not a scenario"]
    other = tmp_path / "other.yaml"
    other.write_text("base: self.yaml\n")
    with pytest.raises(SweepError, match=r"self.yaml is a sweep file \(it has a base of its own\)"):
        load_sweep(other)


def test_bad_sweep_file_through_cli_exits_2(tmp_path: Path, capsys) -> None:
    path = write_sweep(tmp_path, "vary:\n  robots.cont: [3]\n")
    assert main(["sweep", str(path), "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "robots has no field 'cont' (did you mean 'count'?)" in err
    assert not (tmp_path / "o").exists()


def test_paper_sweep_file_is_50_ideal_seeds() -> None:
    spec, variants = load(SCENARIOS / "sweep_paper.yaml")
    assert len(variants) == 50 and spec.reference == "temporal"
    assert {v.overrides["robots.initial.seed"] for v in variants} == set(range(50))
    sc = validate_data(variants[0].data)
    assert sc.backend.kind == "ideal" and sc.partition.resolution == [400, 640]
    assert sc.robots.speed_ratios == [2, 3, 1, 1, 2, 2, 3, 2, 2, 3]


# -- statistics -------------------------------------------------------------------------------


def test_summary_statistics_by_hand() -> None:
    rows = [
        {"id": "a", "overrides": {}, "times": {"temporal": 1.0, "lloyd": 1.5, "power": 1.2}},
        {"id": "b", "overrides": {}, "times": {"temporal": 2.0, "lloyd": 2.2, "power": 1.9}},
        {"id": "c", "overrides": {}, "times": {"temporal": 1.5, "lloyd": 2.3, "power": 1.5}},
    ]
    table = {s["policy"]: s for s in summarize(rows, "temporal")}
    assert list(table) == ["temporal", "lloyd", "power"]
    t = table["temporal"]
    half = scipy_stats.t.ppf(0.975, 2) * np.std([1.0, 2.0, 1.5], ddof=1) / math.sqrt(3)
    assert t["mean"] == pytest.approx(1.5)
    assert (t["ci_low"], t["ci_high"]) == pytest.approx((1.5 - half, 1.5 + half))
    d = [0.5, 0.2, 0.8]
    half_d = scipy_stats.t.ppf(0.975, 2) * np.std(d, ddof=1) / math.sqrt(3)
    assert table["lloyd"]["diff"] == pytest.approx(0.5)
    assert table["lloyd"]["diff_ci_high"] == pytest.approx(0.5 + half_d)
    assert table["lloyd"]["ratio"] == pytest.approx(np.mean([1.5, 1.1, 2.3 / 1.5]))
    # Wins: temporal a and c (c tied with power), power b and c, lloyd none.
    assert (t["wins"], table["power"]["wins"], table["lloyd"]["wins"]) == (2, 2, 0)
    assert table["power"]["win_rate"] == pytest.approx(2 / 3)
    assert winners(rows[2]["times"]) == {"temporal", "power"}
    assert mean_ci([3.0]) == (3.0, None, None)
    lloyd = [r["times"]["lloyd"] for r in rows]
    temporal = [r["times"]["temporal"] for r in rows]
    expected_p = scipy_stats.ttest_rel(lloyd, temporal).pvalue
    assert table["lloyd"]["p_value"] == pytest.approx(expected_p, rel=1e-12)
    assert 0.0 < expected_p < 1.0


# -- running ----------------------------------------------------------------------------------


def test_local_cluster_equals_serial_and_resume_runs_only_the_rest(tmp_path: Path) -> None:
    spec, variants = load(write_sweep(tmp_path, "seeds: 4\nvary:\n  robots.count: [4]\n"))
    serial = run_sweep(spec, variants, tmp_path / "serial", serial=True, quiet=True)
    assert serial.exit_code == 0 and len(serial.ran) == 4
    out = tmp_path / "dask"
    stop_after = 2

    def interrupt(variant_id: str, ok: bool) -> None:
        if len(done_ids(out)) >= stop_after:
            raise KeyboardInterrupt

    first = run_sweep(spec, variants, out, workers=2, quiet=True, on_result=interrupt)
    assert first.interrupted and first.exit_code == 130
    assert len(first.ran) == stop_after and done_ids(out) == set(first.ran)
    assert not (out / "summary.md").exists()
    second = run_sweep(spec, variants, out, workers=2, quiet=True)
    assert second.exit_code == 0
    assert sorted(second.skipped) == sorted(first.ran)
    assert len(second.ran) == 4 - stop_after
    assert sorted(first.ran + second.ran) == sorted(v.id for v in variants)  # each once
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(v.id for v in variants)
    assert means(out) == means(tmp_path / "serial")
    csv = (out / "summary.csv").read_text().splitlines()
    assert csv[0].startswith("policy,n,mean,ci_low,ci_high,diff")
    assert csv[1].startswith("temporal,4,")
    assert (out / "summary.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    third = run_sweep(spec, variants, out, serial=True, quiet=True)
    assert third.ran == [] and len(third.skipped) == 4


def test_bad_variants_are_recorded_and_the_rest_finish(tmp_path: Path, capsys) -> None:
    # count 0: invalid field (caught before submission); count 200: no room for the lattice
    # (raised on the worker by build_plan).
    path = write_sweep(tmp_path, "seeds: 2\nvary:\n  robots.count: [4, 0, 200]\n")
    out = tmp_path / "out"
    code = main(["sweep", str(path), "--workers", "2", "--out", str(out), "--quiet"])
    assert code == 1
    assert "4 of 6 variants failed" in capsys.readouterr().err
    failures = {p.stem: json.loads(p.read_text()) for p in (out / "failures").iterdir()}
    assert len(failures) == 4 and len(done_ids(out)) == 2
    by_count = {f["overrides"]["robots.count"]: f for f in failures.values()}
    assert by_count[0]["error"] == "ScenarioError: robots.count: must be >= 1, got 0"
    worker = by_count[200]
    assert worker["error"].startswith("ValueError: invalid scenario: robots.initial: cannot place")
    assert "N=200" in worker["error"] and "run_variant" in worker["traceback"]
    summary = (out / "summary.md").read_text()
    assert "2 of 6 variants done, 4 failed" in summary
    assert "## Failed variants (4)" in summary


def test_an_incomplete_stored_run_is_set_aside_and_run_again(tmp_path: Path, capsys) -> None:
    spec, variants = load(write_sweep(tmp_path, "seeds: 2\n"))
    out = tmp_path / "sweep"
    assert run_sweep(spec, variants, out, serial=True, quiet=True).exit_code == 0
    first = variants[0].id
    before = means(out)[first]
    results = json.loads((out / "runs" / first / "results.json").read_text())
    results.update(status="running", phase="figures")  # as a run killed there leaves it
    (out / "runs" / first / "results.json").write_text(json.dumps(results))
    assert done_ids(out) == {variants[1].id}
    again = run_sweep(spec, variants, out, serial=True, quiet=False)
    assert again.ran == [first] and again.skipped == [variants[1].id]
    err = capsys.readouterr().err
    assert "incomplete: the run stopped during its figures phase: moved to incomplete/" in err
    assert (out / "incomplete" / first / "results.json").is_file()  # nothing deleted
    assert means(out)[first] == before
