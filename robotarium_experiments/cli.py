"""The ``robotarium-sim`` command."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from robotarium_sim.backends import BACKENDS


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="robotarium-sim",
        description="The Robotarium testbed emulated in PyBullet.",
    )
    commands = parser.add_subparsers(dest="command", required=True)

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
    return parser


def _run_script(args: argparse.Namespace) -> int:
    from robotarium_sim.rps_shim import run_script

    overrides: dict[str, object] = {}
    if args.backend is not None:
        overrides["backend"] = args.backend
    if args.seed is not None:
        overrides["seed"] = args.seed
    if args.fast:
        overrides["sim_in_real_time"] = False
    elif args.real_time:
        overrides["sim_in_real_time"] = True
    try:
        run_script(args.file, args.args, **overrides)
    except FileNotFoundError as error:
        print(f"robotarium-sim: {error}", file=sys.stderr)
        return 2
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
    raise AssertionError(f"unhandled command {args.command!r}")  # argparse guarantees choices


if __name__ == "__main__":
    sys.exit(main())
