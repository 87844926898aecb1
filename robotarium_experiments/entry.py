"""The ``robotarium-sim`` console script: the command, with Ctrl-C at any moment (even while
the heavy modules are still being imported) ending in exit code 130 and one line, never a
traceback. Nothing is imported here before the guard but ``sys``."""

import sys

#: Exit code of an interrupted command (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


def main() -> int:
    try:
        from robotarium_experiments.cli import main as command

        return command()
    except KeyboardInterrupt:
        sys.stderr.write("robotarium-sim: interrupted\n")
        return EXIT_INTERRUPTED
