"""One script on the reference, then on each backend of ours, each in a subprocess."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from reference_examples import scratch_copy, script_label
from reference_metrics import Row, compare
from side_results import SideResult, failed_side, load_side

REPO = Path(__file__).resolve().parents[1]
#: The script whose ``--run-ours`` runs the ours side.
COMPARE_REFERENCE = Path(__file__).resolve().with_name("compare_reference.py")


def _run_side(
    command: list[str], spec: dict[str, Any], workdir: Path, env: dict[str, str], timeout: float
) -> SideResult:
    """Run one side's subprocess on ``spec`` and read the result file it writes."""
    spec_path = workdir / "spec.json"
    spec_path.write_text(json.dumps(spec))
    log = workdir / "log.txt"
    start = time.perf_counter()
    with log.open("w") as out:
        process = subprocess.Popen(
            [*command, str(spec_path)],
            cwd=Path(spec["script"]).parent,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
        )  # in our process group: Ctrl-C stops it with us
        try:
            code = process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            return failed_side(f"timeout after {timeout:g} s", time.perf_counter() - start)
    seconds = time.perf_counter() - start
    out_path = Path(spec["out"])
    if not out_path.is_file():
        lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
        last = lines[-1].strip() if lines else "no output"
        return failed_side(f"exit {code}: {last}", seconds)
    return load_side(out_path, seconds)


@dataclass
class Settings:
    """What every comparison of one invocation shares."""

    reference: Path
    reference_python: str
    ours_python: str
    release: str
    backends: Sequence[str]
    seed: int
    max_steps: int
    timeout: float
    workdir: Path
    argv: Sequence[str] = ()


def compare_script(script: Path, settings: Settings, index: int) -> list[Row]:
    """Run ``script`` on the reference, then on each backend of ours; one row per backend."""
    label = script_label(script, settings.reference)
    base = settings.workdir / f"{index:03d}_{script.stem}"
    shutil.rmtree(base, ignore_errors=True)  # a --keep directory from an earlier run
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(settings.reference.resolve()))
    ref_dir = base / "reference"
    ref_dir.mkdir(parents=True)
    bootstrap = settings.workdir / "reference_bootstrap.py"
    reference = _run_side(
        [settings.reference_python, str(bootstrap)],
        {
            "script": str(scratch_copy(script, ref_dir)),
            "argv": list(settings.argv),
            "seed": settings.seed,
            "max_steps": settings.max_steps,
            "out": str(ref_dir / "result.npz"),
        },
        ref_dir,
        env,
        settings.timeout,
    )
    # Ours from this checkout, installed or not; never the reference's rps.
    ours_env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(REPO))
    rows = []
    for backend in settings.backends:
        ours_dir = base / f"ours_{backend}"
        ours_dir.mkdir()
        reference_file = ref_dir / "result.npz"
        ours = _run_side(
            [settings.ours_python, str(COMPARE_REFERENCE), "--run-ours"],
            {
                "script": str(scratch_copy(script, ours_dir)),
                "argv": list(settings.argv),
                "seed": settings.seed,
                "max_steps": settings.max_steps,
                "backend": backend,
                "reference_result": str(reference_file) if reference.started else None,
                "out": str(ours_dir / "result.npz"),
            },
            ours_dir,
            ours_env,
            settings.timeout,
        )
        rows.append(compare(label, settings.release, backend, reference, ours))
    return rows
