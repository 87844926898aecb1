"""Resource estimates: a run or sweep too large for this machine is refused before anything
is allocated, naming the field, the estimate and the limit; files over 1 MB are not parsed."""

from __future__ import annotations

import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from robotarium_experiments.cli import main
from robotarium_experiments.plan import build_plan
from robotarium_experiments.resources import estimate, memory_limit
from robotarium_experiments.scenario import ScenarioError, validate_data
from robotarium_experiments.sweep import SweepError, expand, load_sweep

REPO = Path(__file__).resolve().parents[1]
PAPER = REPO / "scenarios" / "paper.yaml"


def test_the_paper_run_is_estimated_small() -> None:
    est = estimate(validate_data({}))
    # 400 x 640 grid, 10 robots x 3 controllers x 20,001 steps of logs, 111,300 targets.
    assert 20e6 < est.nbytes < 200e6 < memory_limit()
    assert est.seconds < 600


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"robots": {"count": 1_000_000_000}}, "robots.count"),
        ({"partition": {"resolution": [100_000, 100_000]}}, "partition.resolution"),
        ({"stop": {"max_steps": 10**12}}, "stop.max_steps"),
        ({"targets": {"counts": [10**9]}}, "targets.counts"),
    ],
)
def test_too_large_runs_are_refused_naming_the_field(data: dict, field: str) -> None:
    scenario = validate_data(data)
    with pytest.raises(ScenarioError) as info:
        build_plan(scenario)
    (problem,) = info.value.problems
    assert problem.startswith(f"{field}: the run would need about ")
    assert "more than this machine's limit of" in problem and "--force" in problem


def test_force_goes_beyond_the_memory_limit() -> None:
    # A grid over the limit by the estimate but small enough to really build.
    limit_pixels = memory_limit() // 64
    side = int(limit_pixels**0.5) + 10
    data = {"partition": {"resolution": [side, side]}, "robots": {"count": 3}}
    with pytest.raises(ScenarioError):
        build_plan(validate_data(data))
    # force skips only the estimate: the plan is built, no grid is allocated yet.
    plan = build_plan(validate_data(data), force=True)
    assert plan.settings.resolution == (side, side)


def test_a_billion_robots_are_refused_in_seconds_under_a_memory_cap(tmp_path: Path) -> None:
    code = textwrap.dedent(
        f"""
        import resource, sys
        resource.setrlimit(resource.RLIMIT_AS, (1 << 30, 1 << 30))  # 1 GiB of address space
        from robotarium_experiments.cli import main
        sys.exit(main(["validate", {str(PAPER)!r}, "--set", "robots.count=1000000000"]))
        """
    )
    done = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=60, check=False
    )
    assert done.returncode == 2, done.stderr
    assert "robots.count: the run would need about 5.3 PB of memory" in done.stderr
    assert "Traceback" not in done.stderr and "MemoryError" not in done.stderr


def test_sweeps_with_too_many_variants_or_a_huge_variant_are_refused(tmp_path: Path) -> None:
    seeds = tmp_path / "seeds.yaml"
    seeds.write_text(f"base: {PAPER}\nseeds: 100000000\n")
    spec, base, _ = load_sweep(seeds)
    with pytest.raises(SweepError, match=r"seeds: the sweep has 100,000,000 variants, more "):
        expand(spec, base)
    count = tmp_path / "count.yaml"
    count.write_text(f"base: {PAPER}\nvary:\n  robots.count: [10, 1000000000]\n")
    spec, base, _ = load_sweep(count)
    with pytest.raises(SweepError, match=r"vary.robots.count = 1000000000: the run would need"):
        expand(spec, base)
    assert len(expand(spec, base, force=True)) == 2


def test_files_over_a_megabyte_are_refused_before_parsing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    big = tmp_path / "big.yaml"
    big.write_text("# " + "x" * (1 << 20) + "\n")
    assert main(["validate", str(big)]) == 2
    message = "is larger than 1,048,576 bytes (the limit for a scenario or sweep file)"
    assert message in capsys.readouterr().err
    assert main(["validate", "/dev/zero"]) == 2
    assert message in capsys.readouterr().err
    sweep = tmp_path / "sweep.yaml"
    sweep.write_text(f"base: {PAPER}\n# " + "y" * (1 << 20) + "\n")
    assert main(["sweep", str(sweep)]) == 2
    assert message in capsys.readouterr().err
