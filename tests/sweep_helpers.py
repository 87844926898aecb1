"""Helpers shared by the sweep tests that start real processes: a tiny sweep, a `dask scheduler`
and `dask worker` on 127.0.0.1, waiting on files and stopping processes."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

from robotarium_experiments.sweep.directory import TMP_PREFIX
from robotarium_experiments.sweep.stats import policy_times

REPO = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
#: Six tiny runs (3 seeds x 2 robot counts) of about 0.3 s each.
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
    """Per run under ``directory/runs``: the policies' times to reach the targets."""
    return {
        run.name: policy_times(json.loads((run / "results.json").read_text()))
        for run in sorted((directory / "runs").iterdir())
    }


def finished_runs(directory: Path) -> list[str]:
    """The complete runs under ``directory/runs`` (no temporary directories)."""
    runs = directory / "runs"
    if not runs.is_dir():
        return []
    return sorted(p.name for p in runs.iterdir() if not p.name.startswith(TMP_PREFIX))


def wait_for(predicate: Callable[[], object], timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while not predicate():
        if time.monotonic() > deadline:
            raise TimeoutError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.1)


def stop(process: subprocess.Popen) -> None:
    """SIGTERM ``process`` (dask closes its workers on it), SIGKILL it after 15 s."""
    if process.poll() is None:
        process.terminate()
        try:
            process.wait(timeout=15)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()


@dataclass
class DaskCluster:
    """A running `dask scheduler` (``scheduler``) and `dask worker` (``worker``) process."""

    address: str
    scheduler: subprocess.Popen
    worker: subprocess.Popen


@contextmanager
def dask_cluster(
    directory: Path,
    workers: int = 1,
    *,
    preload: Path | None = None,
    env: Mapping[str, str] | None = None,
) -> Iterator[DaskCluster]:
    """Start `dask scheduler` and one `dask worker` with ``workers`` processes (a nanny and
    one thread each) on 127.0.0.1; yield them once every worker is up.

    Logs go to ``directory``/scheduler.log and worker.log; both processes are stopped on exit.
    """
    scheduler_file = directory / "scheduler.json"
    environ = {**os.environ, **(env or {})}
    logs = [open(directory / f"{name}.log", "w") for name in ("scheduler", "worker")]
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
                env=environ,
                cwd=directory,
            )
        )
        wait_for(scheduler_file.exists, 60, "the scheduler file")
        wait_for(lambda: scheduler_file.read_text().strip().endswith("}"), 10, "its content")
        address = json.loads(scheduler_file.read_text())["address"]
        assert address.startswith("tcp://127.0.0.1:")
        worker = [
            str(BIN / "dask"),
            "worker",
            "--scheduler-file",
            str(scheduler_file),
            "--host",
            "127.0.0.1",
            "--nthreads",
            "1",
            "--nworkers",
            str(workers),
            "--no-dashboard",
        ]
        if preload is not None:
            worker += ["--preload", str(preload)]
        processes.append(
            subprocess.Popen(
                worker, stdout=logs[1], stderr=subprocess.STDOUT, env=environ, cwd=directory
            )
        )
        # Wait for the workers from a child process: a Client made here needs its own IO-loop
        # thread, which after many Clients in one test session once failed to start within
        # distributed's 10 s (an AssertionError in LoopRunner) on the loaded CI machine.
        ready = (
            "import sys\n"
            "from distributed import Client\n"
            "with Client(sys.argv[1], timeout='30s') as client:\n"
            "    client.wait_for_workers(int(sys.argv[2]), timeout=60)\n"
        )
        subprocess.run(
            [sys.executable, "-c", ready, address, str(workers)],
            check=True,
            timeout=120,
            env=environ,
            cwd=directory,
        )
        yield DaskCluster(address, *processes)
    finally:
        for process in reversed(processes):
            stop(process)
        for log in logs:
            log.close()
