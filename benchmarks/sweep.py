"""Time the same 16-run sweep serially (in this process) and on a 2-worker local Dask cluster.

Run: python benchmarks/sweep.py [--workers 2] [--steps 400] [--grid 400 640]
[--keep DIR]

The sweep: the paper's setting (scenarios/paper.yaml) on the ideal backend at the paper's
400 x 640 grid (``--grid``), 16 seeded initial poses, stop at ``--steps`` steps, 1000 targets,
no figures: about 3 s a run here. ``--grid 100 160`` gives 2 s runs, where the cluster's fixed
costs (start-up, the workers' first imports, the tail) weigh more.

Printed: wall time of each, the cluster's start-up (included in its wall time), the speed-up
serial / cluster with and without the start-up, the per-task overhead: (cluster wall x
workers - sum of task times on the workers) / tasks, i.e. the core time per task not spent
running the scenario (scheduling, pickling the files back, writing them, idle cores at the
tail), and the cluster's timeline (when the first task started, idle worker time, the
summary). Both sweeps must give the same per-policy means; the script checks it. Goal: a
speed-up of at least 1.7 on 2 cores.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time
from pathlib import Path

from robotarium_experiments.sweep import expand, load_sweep, run_sweep
from robotarium_experiments.sweep.stats import policy_times

REPO = Path(__file__).resolve().parents[1]
RUNS = 16


def sweep_text(steps: int, grid: tuple[int, int] = (400, 640)) -> str:
    return f"""\
name: bench
base: {REPO / "scenarios" / "paper.yaml"}
fixed:
  backend.kind: ideal
  partition.resolution: [{grid[0]}, {grid[1]}]
  targets.counts: [1000]
  targets.sets_of_100: 0
  stop.max_steps: {steps}
seeds: {RUNS}
"""


def means(directory: Path) -> dict[str, dict[str, float]]:
    return {
        run.name: policy_times(json.loads((run / "results.json").read_text()))
        for run in sorted((directory / "runs").iterdir())
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--steps", type=int, default=400, help="stop.max_steps of each run")
    parser.add_argument(
        "--grid",
        type=int,
        nargs=2,
        default=(400, 640),
        metavar=("ROWS", "COLS"),
        help="partition.resolution of each run",
    )
    parser.add_argument("--keep", type=Path, help="write the sweeps here instead of a temp dir")
    args = parser.parse_args()
    # Import the run machinery now, as each worker process does before its first task.
    import robotarium_experiments.plan
    import robotarium_experiments.runner  # noqa: F401

    root = args.keep or Path(tempfile.mkdtemp(prefix="sweep-bench-"))
    path = root / "bench.yaml"
    root.mkdir(parents=True, exist_ok=True)
    path.write_text(sweep_text(args.steps, tuple(args.grid)))
    spec, base, _ = load_sweep(path)
    variants = expand(spec, base)
    assert len(variants) == RUNS

    start = time.perf_counter()
    serial = run_sweep(spec, variants, root / "serial", serial=True, quiet=True)
    t_serial = time.perf_counter() - start
    start, start_epoch = time.perf_counter(), time.time()
    cluster = run_sweep(spec, variants, root / "cluster", workers=args.workers, quiet=True)
    t_cluster = time.perf_counter() - start
    assert serial.exit_code == 0 and cluster.exit_code == 0
    same = means(root / "serial") == means(root / "cluster")

    work_serial = sum(serial.task_seconds.values())
    work_cluster = sum(cluster.task_seconds.values())
    no_startup = t_cluster - cluster.startup_seconds
    print(
        f"{RUNS} runs, {args.steps} steps each on a {args.grid[0]} x {args.grid[1]} grid, "
        f"{os.cpu_count()} cores; sweeps in {root}"
    )
    print(
        f"serial:   {t_serial:7.2f} s wall, tasks {work_serial:6.2f} s "
        f"({work_serial / RUNS:.2f} s each), overhead {(t_serial - work_serial) / RUNS * 1e3:.0f} "
        "ms/task"
    )
    print(
        f"cluster:  {t_cluster:7.2f} s wall ({args.workers} workers; start-up "
        f"{cluster.startup_seconds:.2f} s), tasks {work_cluster:6.2f} s "
        f"({work_cluster / RUNS:.2f} s each)"
    )
    print(
        f"speed-up: {t_serial / t_cluster:.2f} (with start-up), {t_serial / no_startup:.2f} "
        f"(without); goal >= 1.7"
    )
    overhead = (no_startup * args.workers - work_cluster) / RUNS
    print(
        f"per-task overhead on the cluster: {overhead * 1e3:.0f} ms of core time "
        f"(start-up excluded; {(t_cluster * args.workers - work_cluster) / RUNS * 1e3:.0f} ms "
        "with it)"
    )
    # Where the cluster's wall time went (epoch seconds from the tasks, same machine).
    spans = list(cluster.task_spans.values())
    first = min(s for s, _ in spans) - start_epoch
    last = max(e for _, e in spans) - start_epoch
    idle = (last - first) * args.workers - sum(e - s for s, e in spans)
    print(
        f"cluster timeline: start-up {cluster.startup_seconds:.2f} s, first task at "
        f"{first:.2f} s, last done at {last:.2f} s, idle worker time in between {idle:.2f} s, "
        f"then {t_cluster - last:.2f} s (summary {cluster.summary_seconds:.2f} s, close)"
    )
    print(f"results equal: {same}")


if __name__ == "__main__":
    main()
