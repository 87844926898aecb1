"""The ``robotarium-sim`` command."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, Protocol

from robotarium_sim.backends import BACKENDS

if TYPE_CHECKING:
    from robotarium_experiments.plan import Plan


class _Commands(Protocol):
    """What `_build_parser` adds subcommands to (argparse's subparsers action)."""

    def add_parser(self, name: str, **kwargs: Any) -> argparse.ArgumentParser: ...


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robotarium-sim",
        description="The Robotarium testbed emulated in PyBullet.",
    )
    commands = parser.add_subparsers(dest="command", required=True)
    _add_script(commands)
    _add_run(commands)
    _add_validate(commands)
    _add_sweep(commands)
    _add_check(commands)
    return parser


def _add_script(commands: _Commands) -> None:
    """`robotarium-sim script`: an unmodified rps script on the emulated testbed."""
    script = commands.add_parser(
        "script",
        help="run an unmodified Robotarium (rps) script on the emulated testbed",
        description="Run a script written for the rps package; `import rps...` resolves to "
        "robotarium_sim for this run only.",
    )
    script.add_argument("file", help="the script, e.g. examples/go_to_point.py")
    script.add_argument(
        "args", nargs="*", help="arguments passed to the script; put them after `--`"
    )
    script.add_argument(
        "--backend", choices=BACKENDS, default=None, help="physics backend (default: pybullet)"
    )
    script.add_argument("--seed", type=int, default=None, help="seed for generated start poses")
    pacing = script.add_mutually_exclusive_group()
    pacing.add_argument(
        "--fast", action="store_true", help="never pace steps to wall time (overrides the script)"
    )
    pacing.add_argument(
        "--real-time", action="store_true", help="always pace steps to 0.033 s of wall time"
    )
    script.add_argument(
        "--release",
        choices=("classic", "v1", "v2"),
        default=None,
        help="the Robotarium release whose API the script uses: classic (5f4b290), v1 "
        "(v1.0.0) or v2 (V2.0.0); default: detected from the names the script uses",
    )
    script.add_argument(
        "--robot",
        default=None,
        help="robot model (default: the release's, GRITSbot for classic and v1, GTernal for v2)",
    )
    script.add_argument(
        "-v",
        "--verbose",
        action="store_true",
        help="say on stderr, in one line, which release the script runs as and why",
    )


def _add_run(commands: _Commands) -> None:
    """`robotarium-sim run`: a scenario file into a run directory."""
    run = commands.add_parser(
        "run",
        help="run a scenario file (e.g. scenarios/paper.yaml) into a run directory",
        description="Run every policy of a scenario from the same start, score the formations "
        "on targets and write results.json, tables, trajectories and figures. Exit codes: 0 "
        "done, 1 a figure or video failed, 2 bad scenario or arguments, 130 interrupted "
        "(what finished is kept).",
    )
    run.add_argument("scenario", help="the scenario YAML file")
    run.add_argument(
        "--out", metavar="DIR", help="run directory (new or empty; default runs/<name>-<time>)"
    )
    run.add_argument("--video", action="store_true", help="also write the MP4s (outputs.video)")
    _add_set(run)
    _add_force(run)
    run.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")


def _add_validate(commands: _Commands) -> None:
    """`robotarium-sim validate`: a scenario checked, not run."""
    validate = commands.add_parser(
        "validate",
        help="check a scenario file without running it",
        description="Validate a scenario (with any --set overrides) as `run` would, print a "
        "summary, and exit 0; or print every problem and exit 2.",
    )
    validate.add_argument("scenario", help="the scenario YAML file")
    _add_set(validate)
    _add_force(validate)
    validate.add_argument(
        "--print",
        dest="print_resolved",
        action="store_true",
        help="print the resolved scenario (every default filled in) as YAML",
    )


def _add_sweep(commands: _Commands) -> None:
    """`robotarium-sim sweep`: a sweep file on Dask (or serially)."""
    sweep = commands.add_parser(
        "sweep",
        help="run a sweep file: one scenario over many seeds and field values, on Dask",
        description="Expand a sweep file into scenario variants and run each as one Dask task "
        "(a local cluster by default), writing each finished run into DIR/runs/ as it arrives; "
        "started again, it runs only what is not done. Then summary.md, summary.csv and "
        "summary.png. Exit codes: 0 done, 1 some variants failed (see DIR/failures/) or the "
        "scheduler was lost part way, 2 bad sweep file or arguments (a --scheduler that does "
        "not answer, an --out holding another sweep; nothing is written), 130 interrupted "
        "(finished runs are kept).",
    )
    sweep.add_argument("sweep", help="the sweep YAML file, e.g. scenarios/sweep_paper.yaml")
    sweep.add_argument(
        "--scheduler", metavar="ADDRESS", help="an existing Dask scheduler, e.g. tcp://host:8786"
    )
    sweep.add_argument(
        "--workers", type=int, metavar="N", help="local cluster worker processes (default: cores)"
    )
    sweep.add_argument(
        "--serial", action="store_true", help="run the tasks one by one in this process, no Dask"
    )
    sweep.add_argument("--out", metavar="DIR", help="sweep directory (default sweeps/<name>)")
    sweep.add_argument("--quiet", "-q", action="store_true", help="no progress on stderr")
    _add_force(sweep)


def _add_check(commands: _Commands) -> None:
    """`robotarium-sim check` (is a run directory complete) and `evidence` (sweeps against
    Table II)."""
    check = commands.add_parser(
        "check",
        help="say whether a run directory is complete, and what is missing if not",
        description="Read a run directory's marker (results.json) and the files it lists: "
        "exit 0 when the run is complete with every file there, 1 otherwise (stopped during "
        "a phase, interrupted, failed, files missing), printing one line per directory.",
    )
    check.add_argument("runs", nargs="+", metavar="DIR", help="run directories")

    evidence = commands.add_parser(
        "evidence",
        help="compare finished sweeps (one setting each) with the paper's Table II",
        description="Per sweep directory (one setting each: a density reading, a power-weight "
        "mapping, ...): the distribution over its starts of the temporal mean time and of "
        "Lloyd / temporal and power / temporal, how often the paper's order holds, and where "
        "the published values fall; writes evidence.md, evidence.csv and evidence.png.",
    )
    evidence.add_argument("sweeps", nargs="+", metavar="DIR", help="sweep directories")
    evidence.add_argument("--out", metavar="DIR", default="evidence", help="output directory")
    evidence.add_argument(
        "--lend-from",
        metavar="DIR",
        help="a sweep whose runs lend the Lloyd and temporal times to runs that lack them "
        "(power-weight sweeps), matched on the scenario apart from the controllers run and "
        "their power weights",
    )
    evidence.add_argument(
        "--converged-only",
        action="store_true",
        help="leave out the times of controllers stopped at max_steps before converging",
    )


def _add_force(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--force",
        action="store_true",
        help="go beyond this machine's resource limits on purpose (memory estimate; sweeps: "
        "the number of variants)",
    )


def _add_set(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a field before validation, e.g. --set robots.count=5 (value is YAML; "
        "repeatable)",
    )


def _problems(source: str, problems: Sequence[str]) -> int:
    for problem in problems:
        print(f"robotarium-sim: {source}: {problem}", file=sys.stderr)
    return 2


def _load_plan(path: str, overrides: Sequence[str], force: bool = False) -> Plan:
    from robotarium_experiments.plan import build_plan
    from robotarium_experiments.scenario import load_scenario

    return build_plan(load_scenario(path, overrides), force=force)


def _summary(plan: Plan) -> str:
    sc = plan.scenario
    t = sc.targets
    parts = [f"{t.sets_of_100} x 100"] if t.sets_of_100 else []
    parts += [f"{c:,}" for c in t.counts]
    rows, cols = sc.partition.resolution
    text = (
        f"{sc.run_name}: {plan.number_of_robots} robots, speeds {plan.speeds.min():.4g}-"
        f"{plan.speeds.max():.4g} m/s; {', '.join(sc.policies.names)} on {sc.backend.kind}; "
        f"{sc.partition.method} cells {rows} x {cols}; stop at {sc.stop.tolerance:g} m or "
        f"{sc.stop.max_steps} steps; targets {' + '.join(parts)}"
    )
    r = sc.response
    if r is None:
        return text
    runs = [
        f"{r.events} single events" if m == "single" else f"{r.stream_events} at {r.rate:g}/s"
        for m in r.modes
    ]
    return f"{text}; response on {r.backend}: {' + '.join(runs)}, {r.rule} rule"


def _validate(args: argparse.Namespace) -> int:
    from robotarium_experiments.resources import describe, estimate
    from robotarium_experiments.scenario import ScenarioError, dump_scenario

    try:
        plan = _load_plan(args.scenario, args.overrides, args.force)
    except ScenarioError as error:
        return _problems(args.scenario, error.problems)
    for warning in plan.warnings:
        print(f"robotarium-sim: warning: {warning}", file=sys.stderr)
    if args.print_resolved:
        print(dump_scenario(plan.scenario), end="")
    else:
        print(f"{args.scenario}: ok ({_summary(plan)}; {describe(estimate(plan.scenario))})")
    return 0


def _run(args: argparse.Namespace) -> int:
    from robotarium_experiments.outputs import check_out_dir, create_run_dir
    from robotarium_experiments.progress import Progress
    from robotarium_experiments.runner import EXIT_INTERRUPTED, execute
    from robotarium_experiments.scenario import ScenarioError

    overrides = list(args.overrides)
    if args.video:
        overrides.append("outputs.video=true")
    # Everything is checked before the run directory exists.
    try:
        plan = _load_plan(args.scenario, overrides, args.force)
    except ScenarioError as error:
        return _problems(args.scenario, error.problems)
    if args.out is not None:
        bad = check_out_dir(args.out)
        if bad:
            for problem in bad:
                print(f"robotarium-sim: {problem}", file=sys.stderr)
            return 2
    try:
        directory = create_run_dir(plan.scenario.run_name, out=args.out)
    except OSError as error:
        print(f"robotarium-sim: cannot create the run directory: {error}", file=sys.stderr)
        return 2
    progress = Progress(quiet=args.quiet)
    progress.note(f"{_summary(plan)}\nrun directory: {directory}")
    try:
        report = execute(
            plan,
            directory,
            progress=progress,
            scenario_file=args.scenario,
            overrides=overrides,
            argv=["robotarium-sim", *getattr(args, "argv", [])],
        )
    except KeyboardInterrupt:  # landed while the last files were written
        print(f"robotarium-sim: interrupted; partial results in {directory}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as error:
        if not (directory / "error.txt").is_file():  # failed before the run could start
            print(
                f"robotarium-sim: --out {directory}: cannot write the run directory: "
                f"{type(error).__name__}: {error}",
                file=sys.stderr,
            )
            return 2 if isinstance(error, OSError) else 1
        print(
            f"robotarium-sim: run failed: {type(error).__name__}: {error} (what finished, and "
            f"error.txt with the traceback, are in {directory})",
            file=sys.stderr,
        )
        return 1
    if report.status == "interrupted":
        print(f"robotarium-sim: interrupted; what finished is in {directory}", file=sys.stderr)
    print(directory)
    return report.exit_code


def _sweep(args: argparse.Namespace) -> int:
    from pathlib import Path

    from robotarium_experiments.sweep import SweepError, expand, load_sweep, run_sweep
    from robotarium_experiments.sweep.cluster import SchedulerError, SchedulerLost
    from robotarium_experiments.sweep.directory import SweepDirectoryError

    given = [args.scheduler is not None, args.workers is not None, args.serial]
    if sum(given) > 1:
        print("robotarium-sim: give one of --scheduler, --workers, --serial", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print(f"robotarium-sim: --workers must be >= 1, got {args.workers}", file=sys.stderr)
        return 2
    try:
        spec, base, _ = load_sweep(args.sweep)
        variants = expand(spec, base, force=args.force)
    except SweepError as error:
        return _problems(args.sweep, error.problems)
    out = Path(args.out) if args.out is not None else Path("sweeps") / str(spec.name)
    if out.exists() and not out.is_dir():
        print(f"robotarium-sim: --out {out}: exists and is not a directory", file=sys.stderr)
        return 2
    try:
        report = run_sweep(
            spec,
            variants,
            out,
            scheduler=args.scheduler,
            workers=args.workers,
            serial=args.serial,
            sweep_text=Path(args.sweep).read_text(encoding="utf-8"),
            quiet=args.quiet,
        )
    except KeyboardInterrupt:  # landed outside the task loop (start-up or shutdown)
        print(f"robotarium-sim: interrupted; finished runs are in {out}", file=sys.stderr)
        return 130
    except SweepDirectoryError as error:
        print(
            f"robotarium-sim: --out {error.directory} {error.reason}; choose another --out or "
            "remove it",
            file=sys.stderr,
        )
        return 2
    except SchedulerError as error:
        which = "--scheduler" if args.scheduler is not None else "the local Dask scheduler"
        print(f"robotarium-sim: {which} {error.address}: {error.reason}", file=sys.stderr)
        return 1 if isinstance(error, SchedulerLost) else 2
    except OSError as error:
        print(f"robotarium-sim: sweep failed: {type(error).__name__}: {error}", file=sys.stderr)
        return 2
    if report.interrupted:
        print(f"robotarium-sim: interrupted; finished runs are in {out}", file=sys.stderr)
    elif report.failed:
        print(
            f"robotarium-sim: {len(report.failed)} of {report.total} variants failed; see "
            f"{out / 'failures'}",
            file=sys.stderr,
        )
    print(out)
    return report.exit_code


def _run_script(args: argparse.Namespace) -> int:
    from robotarium_sim.rps_shim import accepts_robot_choice, run_script
    from robotarium_sim.script_release import describe, detect_release

    overrides: dict[str, object] = {}
    if args.backend is not None:
        overrides["backend"] = args.backend
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.fast:
        overrides["sim_in_real_time"] = False
    elif args.real_time:
        overrides["sim_in_real_time"] = True
    if args.robot is not None:
        if not accepts_robot_choice():
            print("robotarium-sim: --robot: this testbed has one robot model", file=sys.stderr)
            return 2
        overrides["robot"] = args.robot
    try:
        release = args.release
        if release is None:
            try:
                release, evidence = detect_release(args.file)
            except SyntaxError:
                release = None  # running it raises the error with its traceback
            else:
                if args.verbose:
                    print(f"robotarium-sim: {describe(release, evidence)}", file=sys.stderr)
        elif args.verbose:
            print(f"robotarium-sim: release {release} (--release)", file=sys.stderr)
        run_script(args.file, args.args, release=release, **overrides)
    except FileNotFoundError as error:
        print(f"robotarium-sim: {error}", file=sys.stderr)
        return 2
    return 0


def _check(args: argparse.Namespace) -> int:
    from robotarium_experiments.run_directory import inspect_run

    found = [inspect_run(d) for d in args.runs]
    for inspection in found:
        print(inspection.describe())
    return 0 if all(i.complete for i in found) else 1


def _evidence(args: argparse.Namespace) -> int:
    from robotarium_experiments.sweep.evidence import write_evidence

    try:
        paths = write_evidence(
            args.sweeps, args.out, lender=args.lend_from, converged_only=args.converged_only
        )
    except FileNotFoundError as error:
        print(f"robotarium-sim: {error}", file=sys.stderr)
        return 2
    print(paths[0].parent)
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; returns the process exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    # Everything after `--` belongs to the script, flags included.
    passthrough: list[str] = []
    if "--" in argv:
        cut = argv.index("--")
        argv, passthrough = argv[:cut], argv[cut + 1 :]
    args = _build_parser().parse_args(argv)
    if args.command == "script":
        args.args = [*args.args, *passthrough]
        return _run_script(args)
    if passthrough:
        print(f"robotarium-sim: unexpected arguments after --: {passthrough}", file=sys.stderr)
        return 2
    args.argv = argv
    if args.command == "run":
        return _run(args)
    if args.command == "validate":
        return _validate(args)
    if args.command == "sweep":
        return _sweep(args)
    if args.command == "evidence":
        return _evidence(args)
    if args.command == "check":
        return _check(args)
    raise AssertionError(f"unhandled command {args.command!r}")  # argparse guarantees choices


if __name__ == "__main__":
    sys.exit(main())
