"""The ``robotarium-sim`` console script: the command, with Ctrl-C at any moment (even while
the heavy modules are still being imported) ending in exit code 130 and one line, never a
traceback. Nothing is imported here before the guard but ``sys`` and ``signal`` (both loaded
by the interpreter already)."""

import signal
import sys

#: Exit code of an interrupted command (128 + SIGINT), as shells report it.
EXIT_INTERRUPTED = 130


def main() -> int:
    try:
        from robotarium_experiments.cli import main as command

        status = command()
        # Done: a Ctrl-C during the interpreter's shutdown would otherwise end the process by
        # SIGINT, with no message, after the work succeeded.
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        return status
    except KeyboardInterrupt:
        sys.stderr.write("robotarium-sim: interrupted\n")
        return EXIT_INTERRUPTED
