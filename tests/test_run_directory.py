"""The run directory's marker: results.json says ``running`` with the phase until every file
it lists is on disk, then the final status. Runs are killed with SIGKILL in each phase."""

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
from robotarium_experiments.run_directory import inspect_run

REPO = Path(__file__).resolve().parents[1]
#: A run with each phase long enough to be caught: kinematic robots on a coarse grid, many
#: targets, figures on.
RUN = [
    str(REPO / "scenarios" / "paper.yaml"),
    "--set", "backend.kind=kinematic",
    "--set", "partition.resolution=[100,160]",
    "--set", "stop.max_steps=150",
    "--set", "targets.counts=[100000,200000]",
    "--quiet",
]  # fmt: skip


def start(out: Path) -> subprocess.Popen[bytes]:
    return subprocess.Popen(
        [sys.executable, "-m", "robotarium_experiments.cli", "run", *RUN, "--out", str(out)],
        cwd=REPO,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        env={**os.environ, "MPLBACKEND": "Agg"},
    )


def phase_of(out: Path) -> str | None:
    try:
        return json.loads((out / "results.json").read_text())["phase"]
    except (OSError, ValueError, KeyError):
        return None  # not written yet, or being replaced


@pytest.mark.parametrize("phase", ["policies", "targets", "figures"])
def test_a_run_killed_in_a_phase_says_so(tmp_path: Path, phase: str, capsys) -> None:
    out = tmp_path / "run"
    proc = start(out)
    try:
        deadline = time.monotonic() + 120
        while phase_of(out) != phase:
            assert proc.poll() is None, f"the run ended before its {phase} phase was seen"
            assert time.monotonic() < deadline
            time.sleep(0.005)
        proc.send_signal(signal.SIGKILL)
    finally:
        proc.wait()
    found = inspect_run(out)
    assert (found.status, found.phase) == ("running", phase)
    assert found.missing == ()  # what results.json lists is there
    assert not found.complete
    assert main(["check", str(out)]) == 1
    assert f"incomplete: the run stopped during its {phase} phase" in capsys.readouterr().out
    # A new run into it is refused, naming what it holds.
    assert main(["run", *RUN, "--out", str(out)]) == 2
    assert f"holds a run ({out}: incomplete" in capsys.readouterr().err


@pytest.mark.slow
def test_kills_at_any_moment_never_leave_a_complete_marker_with_missing_files(
    tmp_path: Path,
) -> None:
    seen = set()
    for k, delay in enumerate((0.5, 2.0, 3.5, 5.0, 6.5)):
        out = tmp_path / f"run{k}"
        proc = start(out)
        time.sleep(delay)
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        found = inspect_run(out)
        seen.add(found.status)
        assert found.status in ("missing", "running", "complete"), found
        assert found.missing == (), found.describe()
        if found.status == "complete":
            results = json.loads((out / "results.json").read_text())
            assert len(results["figures"]) == 10 and all(
                (out / f).is_file() for f in results["figures"]
            )
    assert "running" in seen


def test_a_complete_run_with_a_file_removed_is_not_complete(tmp_path: Path, capsys) -> None:
    out = tmp_path / "run"
    assert main(["run", *RUN[:-1], "--set", "outputs.figures=false", "--quiet", "--out",
                 str(out)]) == 0  # fmt: skip
    assert inspect_run(out).complete
    (out / "targets.npz").unlink()
    (out / ".table1.tmp-1-ab.csv").write_text("half")
    found = inspect_run(out)
    assert found.missing == ("targets.npz",) and found.leftovers == (".table1.tmp-1-ab.csv",)
    capsys.readouterr()
    assert main(["check", str(out)]) == 1
    line = capsys.readouterr().out.strip()
    assert line == (
        f"{out}: says complete but files are missing; missing targets.npz; half-written "
        ".table1.tmp-1-ab.csv"
    )
