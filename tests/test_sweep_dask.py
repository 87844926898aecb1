"""A sweep on a real Dask cluster: `dask scheduler` and `dask worker` started here on
127.0.0.1, the sweep given by `--scheduler`, the results equal to the same sweep run locally;
and a sweep interrupted by SIGINT, started again, with every run exactly once."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from robotarium_experiments.cli import main
from robotarium_experiments.sweep.stats import policy_times

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
SWEEP = f"""\
base: {REPO / "scenarios" / "paper.yaml"}
fixed:
  backend.kind: ideal
  partition.resolution: [50, 80]
  targets.counts: [400]
  targets.sets_of_100: 0
  stop.max_steps: 60
seeds: 3
vary:
  robots.count: [4, 5]
"""


def times(directory: Path) -> dict[str, dict[str, float]]:
    return {
        run.name: policy_times(json.loads((run / "results.json").read_text()))
        for run in sorted((directory / "runs").iterdir())
    }


def _wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.2)


def _stop(process: subprocess.Popen) -> None:
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


def test_real_scheduler_and_worker_equal_local_run(tmp_path: Path) -> None:
    from distributed import Client

    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP)
    scheduler_file = tmp_path / "scheduler.json"
    env = dict(os.environ)
    logs = [open(tmp_path / f"{name}.log", "w") for name in ("scheduler", "worker")]
    processes: list[subprocess.Popen] = []
    try:
        processes.append(
            subprocess.Popen(
                [
                    str(BIN / "dask"),
                    "scheduler",
                    "--host",
                    "127.0.0.1",
                    "--port",
                    "0",
                    "--no-dashboard",
                    "--scheduler-file",
                    str(scheduler_file),
                ],
                stdout=logs[0],
                stderr=subprocess.STDOUT,
                env=env,
                cwd=tmp_path,
            )
        )
        _wait_for(scheduler_file.exists, 60, "the scheduler file")
        _wait_for(lambda: scheduler_file.read_text().strip().endswith("}"), 10, "its content")
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        processes.append(
            subprocess.Popen(
                [
                    str(BIN / "dask"),
                    "worker",
                    "--scheduler-file",
                    str(scheduler_file),
                    "--host",
                    "127.0.0.1",
                    "--nthreads",
                    "1",
                    "--nworkers",
                    "1",
                    "--no-dashboard",
                ],
                stdout=logs[1],
                stderr=subprocess.STDOUT,
                env=env,
                cwd=tmp_path,
            )
        )
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        remote = tmp_path / "remote"
        assert main(["sweep", str(sweep), "--scheduler", address, "--out", str(remote), "-q"]) == 0
    finally:
        for process in reversed(processes):
            _stop(process)
        for log in logs:
            log.close()
    local = tmp_path / "local"
    assert main(["sweep", str(sweep), "--workers", "2", "--out", str(local), "-q"]) == 0
    got, want = times(remote), times(local)
    assert len(got) == 6 and got == want
    assert (remote / "summary.csv").read_text() == (local / "summary.csv").read_text()


@pytest.mark.slow
def test_sigint_part_way_then_resume_runs_each_variant_once(tmp_path: Path) -> None:
    sweep = tmp_path / "s.yaml"
    # Longer runs, so the interrupt lands while tasks are still pending.
    sweep.write_text(
        SWEEP.replace("max_steps: 60", "max_steps: 400").replace("seeds: 3", "seeds: 5")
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
        _wait_for(
            lambda: runs.is_dir() and sum(not p.name.startswith(".") for p in runs.iterdir()) >= 2,
            120,
            "two finished runs",
        )
        first.send_signal(signal.SIGINT)
        _, err = first.communicate(timeout=60)
    finally:
        _stop(first)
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
