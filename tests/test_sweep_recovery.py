"""Sweeps that survive: a worker SIGKILLed while it runs a task, a run that kills its worker
every time (and one whose error cannot be pickled), a SIGKILLed client started again, a
scheduler address where nothing answers, a scheduler killed part way, and an --out that holds
another sweep."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import psutil
import pytest
from sweep_helpers import BIN, SWEEP, dask_cluster, finished_runs, stop, times, wait_for

from robotarium_experiments.cli import main
from robotarium_experiments.sweep import expand, load_sweep, run_sweep
from robotarium_experiments.sweep.cluster import SchedulerError
from robotarium_experiments.sweep.directory import TMP_PREFIX

#: Worker preload: runs named in SWEEP_TEST_KILL SIGKILL their worker process, runs named in
#: SWEEP_TEST_RECURSE recurse without end (a RecursionError, whose traceback cannot be
#: pickled). It wraps runner.execute, which run_variant calls, so run_variant runs as is.
PRELOAD = """\
import os
import signal

from robotarium_experiments import runner

KILL = set(os.environ.get("SWEEP_TEST_KILL", "").split(","))
RECURSE = set(os.environ.get("SWEEP_TEST_RECURSE", "").split(","))
# dask imports a preload twice; wrap the real execute once.
real = getattr(runner, "_sweep_test_real_execute", runner.execute)
runner._sweep_test_real_execute = real


def down(n):
    return down(n + 1)


def execute(plan, directory, *args, **kwargs):
    if plan.scenario.name in KILL:
        os.kill(os.getpid(), signal.SIGKILL)
    if plan.scenario.name in RECURSE:
        down(0)
    return real(plan, directory, *args, **kwargs)


runner.execute = execute
"""
#: The sweep of the faulty runs: SWEEP with other ids (a different step count).
FAULTY = SWEEP.replace("max_steps: 60", "max_steps: 50")
#: Runs of about 0.4 s, so that a kill lands while one runs.
LONGER = SWEEP.replace("max_steps: 60", "max_steps: 100")


def variant_ids(path: Path) -> list[str]:
    spec, base, _ = load_sweep(path)
    return [v.id for v in expand(spec, base)]


def serial_times(path: Path, out: Path) -> dict[str, dict[str, float]]:
    spec, base, _ = load_sweep(path)
    report = run_sweep(spec, expand(spec, base), out, serial=True, quiet=True)
    assert report.exit_code == 0
    return times(out)


@dataclass
class Faulty:
    """A cluster whose runs of ``killer`` kill their worker and of ``recursive`` recurse."""

    address: str
    sweep: Path
    ids: list[str]
    killer: str
    recursive: str


@pytest.fixture(scope="module")
def faulty(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Faulty]:
    """A scheduler and two worker processes (with the PRELOAD) on which FAULTY's 2nd variant
    kills its worker and its 5th recurses; other runs, of any sweep, are unharmed."""
    root = tmp_path_factory.mktemp("cluster")
    sweep = root / "faulty.yaml"
    sweep.write_text(FAULTY)
    ids = variant_ids(sweep)
    preload = root / "sweep_test_preload.py"
    preload.write_text(PRELOAD)
    env = {"SWEEP_TEST_KILL": ids[1], "SWEEP_TEST_RECURSE": ids[4]}
    with dask_cluster(root, 2, preload=preload, env=env) as cluster:
        yield Faulty(cluster.address, sweep, ids, killer=ids[1], recursive=ids[4])


def test_worker_killed_mid_run_the_run_is_redone_elsewhere_once(
    tmp_path: Path, faulty: Faulty
) -> None:
    from distributed import Client

    address = faulty.address
    sweep = tmp_path / "s.yaml"
    sweep.write_text(LONGER)
    ids = variant_ids(sweep)
    out = tmp_path / "out"
    err_path = tmp_path / "sweep.err"
    command = [str(BIN / "robotarium-sim"), "sweep", str(sweep), "--scheduler", address]
    with open(err_path, "w") as err, Client(address, timeout="30s") as client:
        client.wait_for_workers(2, timeout=60)

        # Local, so that cloudpickle sends it by value (the workers cannot import this module).
        def executing(dask_worker) -> tuple[int, list[str]]:
            return os.getpid(), [str(ts.key) for ts in dask_worker.state.executing]

        sweep_process = subprocess.Popen([*command, "--out", str(out)], stderr=err, cwd=tmp_path)
        try:
            wait_for(lambda: len(finished_runs(out)) >= 1, 60, "a first finished run")
            victim: tuple[int, str] | None = None

            def running() -> bool:
                nonlocal victim
                for pid, keys in client.run(executing).values():
                    if keys:
                        victim = pid, keys[0]
                        return True
                return False

            wait_for(running, 30, "a worker running a task")
            assert victim is not None
            pid, key = victim
            os.kill(pid, signal.SIGKILL)
            killed_at = time.monotonic()
            assert sweep_process.wait(timeout=120) == 0, err_path.read_text()
            print(f"killed {pid} running {key}; sweep done {time.monotonic() - killed_at:.1f} s on")
        finally:
            stop(sweep_process)
    log = err_path.read_text()
    victim_id = next(i for i in ids if f"-{i}-" in key)
    done_lines = [line for line in log.splitlines() if " done in " in line]
    assert sorted(line.split()[2] for line in done_lines) == sorted(ids), log  # each once
    # The killed worker's run was run again by another worker process.
    (redone,) = [line for line in done_lines if line.split()[2] == victim_id]
    assert not redone.rstrip().split(" (")[0].endswith(f":{pid}"), redone
    assert not psutil.pid_exists(pid) or psutil.Process(pid).status() == psutil.STATUS_ZOMBIE
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(ids)  # no .tmp- left
    assert not any(TMP_PREFIX in p.name for p in out.rglob("*"))
    assert times(out) == serial_times(sweep, tmp_path / "serial")


def test_run_that_kills_every_worker_is_recorded_and_the_rest_finish(
    tmp_path: Path, faulty: Faulty, capsys: pytest.CaptureFixture[str]
) -> None:
    ids, killer, recursive = faulty.ids, faulty.killer, faulty.recursive
    out = tmp_path / "out"
    command = ["sweep", str(faulty.sweep), "--scheduler", faulty.address]
    started = time.monotonic()
    assert main([*command, "--out", str(out)]) == 1
    print(f"faulty sweep: {time.monotonic() - started:.1f} s")
    err = capsys.readouterr().err
    assert f"2 of 6 variants failed; see {out / 'failures'}" in err
    assert f"{killer}: 4 workers died while it was on them" in err
    assert finished_runs(out) == sorted(set(ids) - {killer, recursive})
    failures = {p.stem: json.loads(p.read_text()) for p in (out / "failures").iterdir()}
    assert sorted(failures) == sorted([killer, recursive])
    error = failures[killer]["error"]
    assert error.startswith(f"KilledWorker: Attempted to run task 'sweep-run-{killer}-"), error
    assert "-alone' on 4 different workers" in error
    assert error.endswith("and its workers died again: it is what kills them.")
    assert failures[recursive]["error"] == "RecursionError: maximum recursion depth exceeded"
    assert "in down" in failures[recursive]["traceback"]
    assert "4 of 6 variants done, 2 failed" in (out / "summary.md").read_text()


def test_client_killed_part_way_then_started_again_runs_each_variant_once(
    tmp_path: Path,
) -> None:
    sweep = tmp_path / "s.yaml"
    sweep.write_text(LONGER.replace("seeds: 3", "seeds: 4"))
    ids = variant_ids(sweep)
    out = tmp_path / "out"
    command = [str(BIN / "robotarium-sim"), "sweep", str(sweep), "--workers", "2"]
    command += ["--out", str(out)]
    with open(tmp_path / "first.err", "w") as err:
        first = subprocess.Popen(command, stderr=err, cwd=tmp_path)
        try:
            wait_for(lambda: len(finished_runs(out)) >= 2, 120, "two finished runs")
            cluster = psutil.Process(first.pid).children(recursive=True)
            first.kill()
            first.wait(timeout=30)
        finally:
            stop(first)
    # The local cluster's processes follow their parent: nothing is left running.
    _, alive = psutil.wait_procs(cluster, timeout=30)
    for process in alive:
        process.kill()
    assert cluster and not alive
    done_first = finished_runs(out)
    assert 2 <= len(done_first) < len(ids)
    # What a kill in the middle of writing a run or a summary file leaves behind.
    missing = sorted(set(ids) - set(done_first))
    leftover = out / "runs" / f"{TMP_PREFIX}{missing[0]}-99999"
    leftover.mkdir()
    (leftover / "results.json").write_text("{")
    (out / ".summary.tmp-99999-0123abcd.md").write_text("# partial")
    second = subprocess.run(command, capture_output=True, text=True, cwd=tmp_path, timeout=300)
    assert second.returncode == 0, second.stderr
    assert f"{len(done_first)} done before" in second.stderr
    assert "removed 2 unfinished files left by an earlier start" in second.stderr
    ran = [line.split()[2] for line in second.stderr.splitlines() if " done in " in line]
    assert sorted(ran) == missing  # the rest, each once, none done before
    assert sorted(p.name for p in (out / "runs").iterdir()) == sorted(ids)
    assert not [p for p in out.rglob("*") if ".tmp-" in p.name]
    csv = (out / "summary.csv").read_text().splitlines()
    assert csv[1].startswith(f"temporal,{len(ids)},"), csv
    assert f"{len(ids)} of {len(ids)} variants done" in (out / "summary.md").read_text()


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _snapshot(directory: Path) -> dict[str, tuple[bytes, int]]:
    """Every path under ``directory``: its bytes (files) and modification time."""
    return {
        str(p.relative_to(directory)): (
            p.read_bytes() if p.is_file() else b"",
            p.stat().st_mtime_ns,
        )
        for p in sorted(directory.rglob("*"))
    }


def test_unreachable_scheduler_fails_with_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    sweep = tmp_path / "s.yaml"
    sweep.write_text(SWEEP)
    address = f"tcp://127.0.0.1:{_free_port()}"
    out = tmp_path / "new" / "out"
    started = time.monotonic()
    assert main(["sweep", str(sweep), "--scheduler", address, "--out", str(out)]) == 2
    print(f"unreachable scheduler: exit after {time.monotonic() - started:.1f} s")
    assert capsys.readouterr().err == (
        f"robotarium-sim: --scheduler {address}: no Dask scheduler answered within 5 s\n"
    )
    assert not (tmp_path / "new").exists()
    # An interrupted sweep's directory is left as it is, leftovers and all.
    old = tmp_path / "old"
    (old / "runs" / f"{TMP_PREFIX}x-1").mkdir(parents=True)
    before = _snapshot(old)
    spec, base, _ = load_sweep(sweep)
    with pytest.raises(SchedulerError, match=r"no Dask scheduler answered within 0.5 s") as caught:
        run_sweep(spec, expand(spec, base), old, scheduler=address, connect_timeout=0.5)
    assert caught.value.address == address
    assert _snapshot(old) == before
    assert main(["sweep", str(sweep), "--scheduler", "tcp://127.0.0.1", "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        "robotarium-sim: --scheduler tcp://127.0.0.1: not a scheduler address (missing port "
        "number in address '127.0.0.1')\n"
    )
    assert not (tmp_path / "new").exists()


def test_scheduler_killed_part_way_stops_the_sweep_with_what_finished_kept(
    tmp_path: Path,
) -> None:
    sweep = tmp_path / "s.yaml"
    sweep.write_text(LONGER.replace("seeds: 3", "seeds: 4"))
    out = tmp_path / "out"
    with dask_cluster(tmp_path, 2) as cluster, open(tmp_path / "sweep.err", "w") as err:
        command = [str(BIN / "robotarium-sim"), "sweep", str(sweep), "-q"]
        command += ["--scheduler", cluster.address, "--out", str(out)]
        sweep_process = subprocess.Popen(command, stderr=err, cwd=tmp_path)
        try:
            wait_for(lambda: len(finished_runs(out)) >= 1, 60, "a first finished run")
            cluster.scheduler.kill()
            code = sweep_process.wait(timeout=60)
        finally:
            stop(sweep_process)
    log = (tmp_path / "sweep.err").read_text()
    assert code == 1, log
    # One line of ours (distributed logs its own traceback of the lost connection too).
    (line,) = [line for line in log.splitlines() if line.startswith("robotarium-sim: ")]
    lost = f"robotarium-sim: --scheduler {cluster.address}: the connection to the scheduler"
    assert line.startswith(f"{lost} was lost part way ("), log
    assert line.endswith("the runs that finished are kept, start the sweep again to run the rest")
    done = finished_runs(out)
    assert 1 <= len(done) < 8
    assert sorted(p.name for p in (out / "runs").iterdir()) == done
    assert not (out / "summary.md").exists()


def _sweep_file(tmp_path: Path, name: str, seeds: int = 2, steps: int = 60) -> Path:
    path = tmp_path / name
    text = SWEEP.replace("seeds: 3", f"seeds: {seeds}").replace("[4, 5]", "[4]")
    path.write_text(text.replace("max_steps: 60", f"max_steps: {steps}"))
    return path


def test_out_holding_another_sweep_is_refused_before_anything_is_written(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first = _sweep_file(tmp_path, "first.yaml")
    out = tmp_path / "out"
    assert main(["sweep", str(first), "--serial", "--out", str(out), "-q"]) == 0
    first_ids = variant_ids(first)
    before = _snapshot(out)
    capsys.readouterr()

    def refused(sweep: Path, *extra: str) -> str:
        assert main(["sweep", str(sweep), *extra, "--out", str(out), "-q"]) == 2
        assert _snapshot(out) == before
        err = capsys.readouterr().err
        assert err.startswith(f"robotarium-sim: --out {out} holds runs of another sweep ("), err
        assert err.endswith("); choose another --out or remove it\n"), err
        assert err.count("\n") == 1
        return err

    # Other fixed fields: every id differs. Checked before connecting to a scheduler.
    other = _sweep_file(tmp_path, "other.yaml", steps=61)
    unreachable = f"tcp://127.0.0.1:{_free_port()}"
    err = refused(other, "--scheduler", unreachable)
    assert (
        f"(sweep.yaml differs; 2 of its 2 variants are not in this sweep (2 of them done), "
        f"e.g. {first_ids[0]})" in err
    )
    # Fewer seeds: one of the runs there is not in this sweep.
    err = refused(_sweep_file(tmp_path, "fewer.yaml", seeds=1))
    assert f"1 of its 2 variants are not in this sweep (1 of them done), e.g. {first_ids[1]}" in err
    # The same id with other overrides (variants.json edited by hand, say).
    listed = json.loads((out / "variants.json").read_text())
    listed[0]["overrides"]["robots.count"] = 7
    (out / "variants.json").write_text(json.dumps(listed))
    before = _snapshot(out)
    err = refused(first)
    assert (
        f"(1 variants have other overrides, e.g. {first_ids[0]}: "
        "{'robots.initial.seed': 0, 'robots.count': 7} there, "
        "{'robots.initial.seed': 0, 'robots.count': 4} here)" in err
    )
    # A directory that is no sweep at all.
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "todo.txt").write_text("x")
    assert main(["sweep", str(first), "--serial", "--out", str(notes), "-q"]) == 2
    assert capsys.readouterr().err == (
        f"robotarium-sim: --out {notes} is not empty and holds no sweep (no variants.json; "
        "'todo.txt'); choose another --out or remove it\n"
    )
    assert sorted(p.name for p in notes.iterdir()) == ["todo.txt"]


def test_same_sweep_resumes_and_a_sweep_with_more_seeds_extends(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    first = _sweep_file(tmp_path, "first.yaml")
    out = tmp_path / "out"
    assert main(["sweep", str(first), "--serial", "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    # The same sweep file with a comment added: the same variants, nothing to run.
    first.write_text(first.read_text() + "# again\n")
    assert main(["sweep", str(first), "--serial", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "2 variants: 2 done before, 0 invalid, 0 to run" in err
    assert "sweep.yaml differs from the one saved there, but every variant it lists" in err
    more = _sweep_file(tmp_path, "more.yaml", seeds=3)
    assert main(["sweep", str(more), "--serial", "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert "1 variants are new since the last start" in err
    assert "3 variants: 2 done before, 0 invalid, 1 to run" in err
    assert finished_runs(out) == sorted(variant_ids(more))
    assert (out / "sweep.yaml").read_text() == more.read_text()
    assert len(json.loads((out / "variants.json").read_text())) == 3
