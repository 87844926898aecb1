"""Progress of a run on stderr: one line per policy, updated as it runs.

On a terminal the line is redrawn in place about every 0.5 s; into a file or pipe a new line
is written about every 5 s instead, so logs stay short. ``quiet`` silences all of it.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import TextIO

from coverage_policies.policies import PolicyStep

TTY_INTERVAL = 0.5
LOG_INTERVAL = 5.0


class Progress:
    """Writes progress lines to ``stream`` (stderr by default) unless ``quiet``."""

    def __init__(self, stream: TextIO | None = None, *, quiet: bool = False) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.quiet = quiet
        isatty = getattr(self.stream, "isatty", None)
        self.tty = bool(isatty and isatty())
        self.interval = TTY_INTERVAL if self.tty else LOG_INTERVAL
        self._open_line = False

    def _write(self, text: str, *, final: bool) -> None:
        if self.quiet:
            return
        if self.tty:
            self.stream.write("\r\033[K" + text + ("\n" if final else ""))
            self._open_line = not final
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def note(self, text: str) -> None:
        """A line of its own (ends a line being redrawn)."""
        if self._open_line and not self.quiet:
            self.stream.write("\n")  # keep the redrawn line as it last was
            self._open_line = False
        self._write(text, final=True)

    def warn(self, text: str) -> None:
        """A warning line, ``warning: text``; written even when ``quiet`` (it is not progress)."""
        if self._open_line:
            self.stream.write("\n")
            self._open_line = False
        self.stream.write(f"warning: {text}\n")
        self.stream.flush()

    def policy(self, name: str, max_steps: int, tolerance: float) -> Callable[[PolicyStep], None]:
        """An observer for one policy's steps; call `finish` (or `note`) when it is done."""
        start = time.perf_counter()
        state = {"evals": 0, "last": start - self.interval}

        def observe(step: PolicyStep) -> None:
            state["evals"] += 1
            now = time.perf_counter()
            if now - state["last"] < self.interval:
                return
            state["last"] = now
            done = int(state["evals"]) - 1  # the first evaluation precedes step 1
            self._write(
                f"{name}: step {done}/{max_steps}  cost {step.cost:.5g}  "
                f"max|p-c| {step.distances.max():.4f} m (stop < {tolerance:g})  "
                f"{now - start:.1f} s",
                final=False,
            )

        return observe

    def response(self, name: str, mode: str, total: int) -> Callable[[int, int], None]:
        """An ``on_event(served, total)`` observer for one response run (throttled like
        `policy`); call `finish` when it is done."""
        start = time.perf_counter()
        state = {"last": start}
        self._write(f"response {name} {mode}: 0/{total} events", final=False)

        def observe(served: int, count: int) -> None:
            now = time.perf_counter()
            if now - state["last"] < self.interval:
                return
            state["last"] = now
            self._write(
                f"response {name} {mode}: {served}/{count} events  {now - start:.1f} s",
                final=False,
            )

        return observe

    def finish(self, text: str) -> None:
        """Replace the policy's line with its final state."""
        self._write(text, final=True)
