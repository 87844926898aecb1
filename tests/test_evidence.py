"""The evidence report: our distributions over starts against the published Table II."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from robotarium_experiments.cli import main
from robotarium_experiments.sweep.evidence import (
    PUBLISHED,
    load_setting,
    paper_order_holds,
    summarize_setting,
)


def fake_sweep(root: Path, name: str, times: list[dict[str, float]]) -> Path:
    """A sweep directory with one complete results.json per entry of ``times``."""
    d = root / name
    (d / "runs").mkdir(parents=True)
    (d / "sweep.yaml").write_text(f"name: {name}\ndescription: a test setting\nbase: x.yaml\n")
    for i, t in enumerate(times):
        run = d / "runs" / f"s{i}"
        run.mkdir()
        policies = {n: {"targets": {"100000": {"owner": {"mean": v}}}} for n, v in t.items()}
        doc = {"status": "complete", "targets": {"counts": [100000]}, "policies": policies}
        (run / "results.json").write_text(json.dumps(doc))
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
