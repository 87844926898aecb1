"""The evidence report: our distributions over starts against the published Table II."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from robotarium_experiments.cli import main
from robotarium_experiments.scenario.loader import validate_data
from robotarium_experiments.sweep.evidence import (
    PUBLISHED,
    lend_controllers,
    load_setting,
    paper_order_holds,
    start_key,
    summarize_setting,
    values_of,
)
from robotarium_experiments.sweep.expand import expand
from robotarium_experiments.sweep.schema import load_sweep

EVIDENCE = Path(__file__).resolve().parents[1] / "scenarios" / "evidence"


def fake_sweep(
    root: Path,
    name: str,
    times: list[dict[str, float]],
    scenarios: list[dict[str, object]] | None = None,
    stopped: dict[int, set[str]] | None = None,
) -> Path:
    """A sweep directory with one complete results.json per entry of ``times`` (and the
    run's scenario.yaml from ``scenarios``); the controllers ``stopped[i]`` of run i stopped
    at max_steps."""
    d = root / name
    (d / "runs").mkdir(parents=True)
    (d / "sweep.yaml").write_text(f"name: {name}\ndescription: a test setting\nbase: x.yaml\n")
    for i, t in enumerate(times):
        run = d / "runs" / f"s{i}"
        run.mkdir()
        late = (stopped or {}).get(i, set())
        policies = {
            n: {"targets": {"100000": {"owner": {"mean": v}}}, "converged": n not in late}
            for n, v in t.items()
        }
        doc = {"status": "complete", "targets": {"counts": [100000]}, "policies": policies}
        (run / "results.json").write_text(json.dumps(doc))
        if scenarios is not None:
            (run / "scenario.yaml").write_text(yaml.safe_dump(scenarios[i]))
    failed = d / "runs" / "broken"
    failed.mkdir()
    (failed / "results.json").write_text(json.dumps({"status": "failed", "policies": {}}))
    return d


def test_summary_of_a_setting(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    temporal = 1.5 + 0.05 * rng.standard_normal(40)
    times = [
        {"lloyd": 1.2 * t, "temporal": t, "power": (1.01 + 0.02 * (i % 4)) * t}
        for i, t in enumerate(temporal)
    ]
    times[0]["power"] = 1.3 * times[0]["temporal"]  # power slower than Lloyd: order broken
    setting = load_setting(fake_sweep(tmp_path, "std", times))
    assert setting.name == "std" and len(setting.times) == 40  # the failed run is left out
    assert set(setting.starts) == {None}  # no scenario.yaml: no seed to mark
    row = summarize_setting(setting)
    assert row["n"] == 40
    t = row["temporal"]
    assert t["mean"] == pytest.approx(temporal.mean())
    assert t["p5"] == pytest.approx(np.percentile(temporal, 5))
    assert t["ci_low"] < t["mean"] < t["ci_high"]
    assert t["published_rank"] == pytest.approx(np.mean(temporal < PUBLISHED["temporal"]))
    assert row["lloyd_ratio"]["mean"] == pytest.approx(1.2)
    assert row["lloyd_ratio"]["published_rank"] == 0.0  # 1.1535 is below every 1.2
    assert row["paper_order"] == pytest.approx(39 / 40)
    assert row["temporal_fastest"] == 1.0


def test_a_two_controller_sweep_gives_the_ratio_it_has(tmp_path: Path) -> None:
    # A power-weight sweep runs temporal and power only.
    times = [{"temporal": 1.5, "power": 1.5 * r} for r in (1.02, 1.04, 1.06)]
    row = summarize_setting(load_setting(fake_sweep(tmp_path, "wmax", times)))
    assert row["n"] == 3
    assert row["power_ratio"]["mean"] == pytest.approx(1.04)
    assert row["power_ratio"]["published_rank"] == pytest.approx(1 / 3)  # 1.02 < 1.027
    assert "lloyd_ratio" not in row
    assert row["paper_order"] is None and row["temporal_fastest"] is None
    out = tmp_path / "report"
    assert main(["evidence", str(tmp_path / "wmax"), "--out", str(out)]) == 0
    md = (out / "evidence.md").read_text()
    assert "| wmax | 3 | 1.040 |" in md and "| wmax | 0 | — |" in md
    assert "wmax,power_ratio,3," in (out / "evidence.csv").read_text()


def test_paper_order() -> None:
    assert paper_order_holds({"temporal": 1.5, "power": 1.55, "lloyd": 1.8})
    assert not paper_order_holds({"temporal": 1.5, "power": 1.85, "lloyd": 1.8})


def test_cli_writes_the_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    a = fake_sweep(tmp_path, "printed", [{"lloyd": 2.8, "temporal": 2.3, "power": 2.4}] * 3)
    b = fake_sweep(tmp_path, "std", [{"lloyd": 1.8, "temporal": 1.53, "power": 1.58}] * 3)
    out = tmp_path / "ev"
    assert main(["evidence", str(a), str(b), "--out", str(out)]) == 0
    assert capsys.readouterr().out.strip() == str(out)
    md = (out / "evidence.md").read_text()
    # Three equal values: a zero-width interval; all three below the published 1.5333 s.
    assert "| std | 3 | 1.530 | 1.530-1.530 | 1.530-1.530 | 100% |" in md
    assert "| printed | 3 | 100% | 100% |" in md
    assert (out / "evidence.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    csv = (out / "evidence.csv").read_text().splitlines()
    assert csv[0].startswith("setting,quantity,n,mean") and len(csv) == 1 + 2 * 3
    assert main(["evidence", str(tmp_path / "nothing")]) == 2
    assert "not a sweep directory" in capsys.readouterr().err


def scenario_of(seed: int, names: list[str], weights: str = "scaled") -> dict[str, object]:
    return {
        "name": f"s{seed}-{names}",
        "seed": 0,
        "robots": {"initial": {"seed": seed}},
        "policies": {"names": names, "saturate": True, "power_weights": weights},
        "outputs": {"video": False},
    }


def test_a_power_sweep_borrows_lloyd_and_temporal_from_runs_of_the_same_start(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    std = fake_sweep(
        tmp_path,
        "std",
        [
            {"lloyd": 1.8, "temporal": 1.5, "power": 1.6},
            {"lloyd": 2.0, "temporal": 1.6, "power": 1.7},
        ],
        [scenario_of(s, ["lloyd", "temporal", "power"]) for s in (0, 1)],
    )
    # Seeds 1 and 0 (in another order), and seed 7, which std did not run.
    power = fake_sweep(
        tmp_path,
        "speed",
        [{"power": 1.65}, {"power": 1.62}, {"power": 1.9}],
        [scenario_of(s, ["power"], "speed") for s in (1, 0, 7)],
    )
    lent = lend_controllers(load_setting(power), load_setting(std))
    assert (lent.lent_by, lent.lent) == ("std", 2)
    assert list(lent.times) == [
        {"power": 1.65, "lloyd": 2.0, "temporal": 1.6},
        {"power": 1.62, "lloyd": 1.8, "temporal": 1.5},
        {"power": 1.9},
    ]
    row = summarize_setting(lent)
    assert row["n"] == 2 and row["runs"] == 3
    assert row["power_ratio"]["mean"] == pytest.approx((1.65 / 1.6 + 1.62 / 1.5) / 2)
    assert row["paper_order"] == 1.0
    # The temporal mean and Lloyd / temporal are std's own numbers: reported there only.
    assert "temporal" not in row and "lloyd_ratio" not in row
    assert lent.starts == (1, 0, 7)
    assert values_of(lent, "power_ratio", start=0) == [pytest.approx(1.62 / 1.5)]
    assert values_of(lent, "temporal") == []
    out = tmp_path / "ev"
    assert main(["evidence", str(power), "--lend-from", str(std), "--out", str(out)]) == 0
    md = (out / "evidence.md").read_text()
    assert "Lloyd and temporal from `std`'s runs of the same scenario (2 of 3 runs)" in md
    assert "| speed | 2 | 1.056 |" in md  # power / temporal over the two matched starts
    assert "| speed |" not in md.split("## power / temporal")[0]


def test_runs_of_another_start_or_density_lend_nothing(tmp_path: Path) -> None:
    other = scenario_of(0, ["temporal"])
    other["density"] = {"sigma_reading": "covariance"}
    std = fake_sweep(tmp_path, "printed", [{"temporal": 2.3}], [other])
    power = fake_sweep(tmp_path, "speed", [{"power": 1.6}], [scenario_of(0, ["power"])])
    lent = lend_controllers(load_setting(power), load_setting(std))
    assert lent.lent == 0 and list(lent.times) == [{"power": 1.6}]
    assert start_key(scenario_of(3, ["power"], "speed")) == start_key(
        scenario_of(3, ["lloyd", "temporal"])
    )
    assert start_key(scenario_of(3, ["power"])) != start_key(scenario_of(4, ["power"]))


@pytest.mark.parametrize("path", sorted(EVIDENCE.glob("*.yaml")), ids=lambda p: p.stem)
def test_the_committed_evidence_sweeps_run_50_valid_starts(path: Path) -> None:
    spec, base, _ = load_sweep(path)
    variants = expand(spec, base)
    assert len(variants) >= 50
    assert [v.error for v in variants if v.error] == []
    assert base["backend"]["kind"] == "pybullet"


def test_the_power_sweeps_start_where_paper_std_lends_its_runs() -> None:
    def keys(name: str) -> list[str]:
        spec, base, _ = load_sweep(EVIDENCE / f"{name}.yaml")
        return [
            start_key(validate_data(v.data).model_dump(mode="json")) for v in expand(spec, base)
        ]

    lender = keys("paper_std_pybullet")
    assert len(set(lender)) == 50
    for name in ("power_speed_pybullet", "power_wmax02_pybullet", "power_wmax06_pybullet"):
        assert keys(name) == lender, name


def test_runs_stopped_before_converging_are_counted_and_can_be_left_out(tmp_path: Path) -> None:
    times = [{"lloyd": 1.8, "temporal": 1.5, "power": p} for p in (1.6, 1.9, 1.65, 1.7)]
    d = fake_sweep(tmp_path, "std", times, stopped={1: {"power"}, 3: {"power", "temporal"}})
    row = summarize_setting(load_setting(d))
    assert row["convergence"] == {"lloyd": (4, 0), "temporal": (4, 1), "power": (4, 2)}
    assert row["power_ratio"]["n"] == 4
    only = summarize_setting(load_setting(d, converged_only=True))
    assert only["convergence"] == row["convergence"]  # still counted
    assert only["power_ratio"]["n"] == 2
    assert only["power_ratio"]["mean"] == pytest.approx((1.6 + 1.65) / 2 / 1.5)
    assert only["temporal"]["n"] == 3 and only["paper_order"] == 1.0  # runs 0 and 2 have all three
    out = tmp_path / "ev"
    assert main(["evidence", str(d), "--converged-only", "--out", str(out)]) == 0
    md = (out / "evidence.md").read_text()
    assert "Converged runs only" in md
    assert "| std | power | 4 | 2 | 2 |" in md and "| std | lloyd | 4 | 4 | 0 |" in md
