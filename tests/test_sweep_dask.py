"""A sweep on a real Dask cluster: `dask scheduler` and `dask worker` started here on
127.0.0.1, the sweep given by `--scheduler`, the results equal to the same sweep run locally;
and a sweep interrupted by SIGINT, started again, with every run exactly once."""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import pytest
from sweep_helpers import BIN, SWEEP, dask_cluster, stop, times, wait_for

from robotarium_experiments.cli import main


def test_real_scheduler_and_worker_equal_local_run(tmp_path: Path) -> None:
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP)
    remote = tmp_path / "remote"
    with dask_cluster(tmp_path) as cluster:
        command = ["sweep", str(sweep), "--scheduler", cluster.address]
        assert main([*command, "--out", str(remote), "-q"]) == 0
    local = tmp_path / "local"
    assert main(["sweep", str(sweep), "--workers", "2", "--out", str(local), "-q"]) == 0
    got, want = times(remote), times(local)
    assert len(got) == 6 and got == want
    assert (remote / "summary.csv").read_text() == (local / "summary.csv").read_text()


@pytest.mark.slow
def test_sigint_part_way_then_resume_runs_each_variant_once(tmp_path: Path) -> None:
    sweep = tmp_path / "s.yaml"
    # Longer runs (several seconds each), so the interrupt lands while tasks are still pending
    # even when the machine is busy.
    sweep.write_text(
        SWEEP.replace("max_steps: 60", "max_steps: 1500").replace("seeds: 3", "seeds: 5")
    )
    out = tmp_path / "out"
    command = [
        str(BIN / "robotarium-sim"),
        "sweep",
        str(sweep),
        "--workers",
        "2",
        "--out",
        str(out),
    ]
    first = subprocess.Popen(command, stderr=subprocess.PIPE, text=True, cwd=tmp_path)
    try:
        runs = out / "runs"
        wait_for(
            lambda: runs.is_dir() and sum(not p.name.startswith(".") for p in runs.iterdir()) >= 2,
            120,
            "two finished runs",
        )
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=60)
    finally:
        stop(first)
    assert first.returncode == 130, err
    done_first = {p.name for p in runs.iterdir()}
    assert 2 <= len(done_first) < 10, err
    second = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert second.returncode == 0, second.stderr
    assert f"{len(done_first)} done before" in second.stderr
    ran = [line for line in second.stderr.splitlines() if " done in " in line]
    assert len(ran) == 10 - len(done_first)
    assert not {line.split()[2] for line in ran} & done_first  # none twice
    assert len(list(runs.iterdir())) == 10  # every run once, no temporary directory left
