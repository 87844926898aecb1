"""Run Robotarium scripts on the reference simulator and on ours from the same start; compare.

The reference (robotarium/robotarium_python_simulator, not a dependency) runs in a subprocess
with its own Python: a bootstrap this tool writes puts the reference's ``rps`` first on
``PYTHONPATH``, selects matplotlib's Agg backend (no rendering each step), seeds ``random`` and
``np.random``, forces ``sim_in_real_time=False`` and records, without editing the reference,

* the poses the script starts from (V2: after the reference's initialization phase, whose
  steps are counted apart), the poses after every later step and the steps until the script
  ends, or ``--max-steps`` ("did not end");
* the reference's own error counts (collisions / too close, boundary, actuator);
* what the script drew from ``rps.utilities.misc.generate_*`` (random goals, starts).

Then the script runs on ours, also in a subprocess, with ``robotarium-sim script`` semantics
(the rps shim) on each ``--backend``: the reference's start is injected when the script passes
no ``initial_conditions``, its draws are replayed (same name and shape, in call order), and the
same things are recorded (:mod:`robotarium_sim.script_recording`). Each script runs in a scratch
copy of its folder, so files it writes stay out of the reference tree.

Collisions are counted on both trajectories by the reference release's own rule: the points
``offset`` ahead of two robots no farther apart than ``diameter`` (V2, v1.0.0: 0.025 m,
0.135 m; classic: the centres, 0.11 m), once per pair and step, on the poses each ``step()``
starts from, as the reference checks them. The verdict says whether both runs agree on
"collided at least once".

    python benchmarks/compare_reference.py --reference /tmp/ref/5f4b290 \\
        /tmp/ref/5f4b290/rps/examples/go_to_point/si_go_to_point.py
    ROBOTARIUM_REFERENCE_PYTHON=path/to/reference-venv/bin/python \\
        python benchmarks/compare_reference.py --all /tmp/ref/b23069e --backend pybullet kinematic

Exit status 0 whatever the rows say (it is a benchmark); 2 on misuse (no reference package, a
missing script or interpreter).

This file is the command line; the pieces lie beside it: ``reference_side`` (the bootstrap),
``ours_side`` (``--run-ours``), ``side_results``, ``reference_metrics`` (collisions, pose
errors, verdicts), ``reference_examples`` (releases, examples, scratch copies),
``reference_runs`` (both subprocesses of one script) and ``reference_table``.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import sys
import tempfile
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ours_side import run_ours
from reference_examples import detect_release, find_examples
from reference_metrics import Row, closest_distance, collision_count, compare, pose_error
from reference_runs import Settings, compare_script
from reference_side import BOOTSTRAP
from reference_table import format_table
from side_results import SideResult, load_side, reference_counts

from robotarium_sim.backends import BACKENDS

# What the tests and other tools use of it, wherever it lives.
__all__ = [
    "Row",
    "SideResult",
    "build_parser",
    "closest_distance",
    "collision_count",
    "compare",
    "format_table",
    "load_side",
    "main",
    "pose_error",
    "reference_counts",
    "run_ours",
]


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(
        description="Run rps scripts on the reference simulator and on ours from the same "
        "start; print steps, collisions and final pose differences.",
    )
    parser.add_argument("scripts", nargs="*", type=Path, help="scripts to compare")
    parser.add_argument(
        "--all",
        type=Path,
        metavar="DIR",
        help="compare every example under DIR/rps/examples (DIR is the reference by default)",
    )
    parser.add_argument(
        "--reference", type=Path, metavar="PATH", help="directory holding the reference's rps"
    )
    parser.add_argument(
        "--reference-python",
        default=os.environ.get("ROBOTARIUM_REFERENCE_PYTHON", sys.executable),
        help="interpreter with the reference's needs, e.g. numpy<2, cvxopt, matplotlib, scipy "
        "(default: $ROBOTARIUM_REFERENCE_PYTHON, else this interpreter)",
    )
    parser.add_argument(
        "--ours-python",
        default=sys.executable,
        help="interpreter that runs ours, with robotarium-sim's dependencies (default: this "
        "one), e.g. one with numpy<2 to compare the classic examples on NumPy 1",
    )
    parser.add_argument(
        "--backend",
        nargs="+",
        default=["pybullet"],
        choices=list(BACKENDS),
        help="our backends to run (default: pybullet)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of random and np.random")
    parser.add_argument(
        "--max-steps", type=int, default=10000, help="stop a script after this many steps"
    )
    parser.add_argument(
        "--timeout", type=float, default=900.0, help="seconds per script and simulator"
    )
    parser.add_argument("--jobs", type=int, default=1, help="scripts compared at once")
    parser.add_argument("--json", type=Path, help="also write the rows here as JSON")
    parser.add_argument(
        "--keep", type=Path, help="keep logs, results and scratch copies in this directory"
    )
    parser.add_argument("--run-ours", type=Path, help=argparse.SUPPRESS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; 0 whatever the comparisons say, 2 on misuse."""
    args = build_parser().parse_args(argv)
    if args.run_ours is not None:
        return run_ours(args.run_ours)
    reference = args.reference or args.all
    if reference is None:
        print("compare_reference: give --reference PATH or --all DIR", file=sys.stderr)
        return 2
    if not (reference / "rps" / "robotarium.py").is_file():
        print(f"compare_reference: no rps package in {reference}", file=sys.stderr)
        return 2
    for option, python in (
        ("--reference-python", args.reference_python),
        ("--ours-python", args.ours_python),
    ):
        if shutil.which(python) is None:
            print(f"compare_reference: {option} not found: {python}", file=sys.stderr)
            return 2
    scripts = [Path(s) for s in args.scripts] + (find_examples(args.all) if args.all else [])
    missing = [str(s) for s in scripts if not s.is_file()]
    if missing or not scripts:
        what = f"scripts not found: {', '.join(missing)}" if missing else "no scripts given"
        print(f"compare_reference: {what}", file=sys.stderr)
        return 2
    if args.max_steps < 1 or args.jobs < 1 or args.timeout <= 0:
        print(
            "compare_reference: --max-steps, --jobs and --timeout must be positive", file=sys.stderr
        )
        return 2

    with tempfile.TemporaryDirectory(prefix="compare_reference_") as temporary:
        workdir = args.keep or Path(temporary)
        workdir.mkdir(parents=True, exist_ok=True)
        (workdir / "reference_bootstrap.py").write_text(BOOTSTRAP)
        settings = Settings(
            reference=reference,
            reference_python=args.reference_python,
            ours_python=args.ours_python,
            release=detect_release(reference),
            backends=args.backend,
            seed=args.seed,
            max_steps=args.max_steps,
            timeout=args.timeout,
            workdir=workdir,
        )

        def one(item: tuple[int, Path]) -> list[Row]:
            index, script = item
            rows = compare_script(script, settings, index)
            for row in rows:
                print(
                    f"[{index + 1}/{len(scripts)}] {row.script} ({row.backend}): "
                    f"{row.seconds[0]:.1f} s ref, {row.seconds[1]:.1f} s ours; {row.verdict}",
                    file=sys.stderr,
                    flush=True,
                )
            return rows

        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            rows = [row for rows in pool.map(one, enumerate(scripts)) for row in rows]
    versions = sorted({f"NumPy {row.numpy[0] or '?'} / {row.numpy[1] or '?'}" for row in rows})
    print(
        f"reference {reference} ({settings.release}) against ours; seed {args.seed}, "
        f"at most {args.max_steps} steps; ref / ours on {', '.join(versions)}\n"
    )
    print(format_table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps([row.to_dict() for row in rows], indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
