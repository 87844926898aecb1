"""Running a sweep: one task per variant on dask.distributed (or in-process), results written
atomically on the client as they arrive, and a restarted sweep skipping what is done.

The sweep directory (layout, atomic runs, resume) is `directory`'s; the Dask connection is
`cluster`'s.

What survives what:

- A directory that holds another sweep is refused before anything is written
  (`directory.check_directory`); the same sweep, or one that only adds variants, resumes. The
  Dask scheduler is connected to (or the local cluster started) before the directory is
  created, so a wrong ``scheduler`` leaves nothing behind.
- A worker that dies (killed, out of memory, a crash in native code) loses its tasks; the
  scheduler runs them again on another worker or on the one its nanny restarts. A task that
  was on ``distributed.scheduler.allowed-failures`` + 1 (default 4) dying workers ends as
  KilledWorker. The scheduler counts every task assigned to the dying worker, the ones
  waiting behind the culprit too, so the KilledWorker tasks are run again at the end, one at a
  time with nothing beside them; one that still kills its workers is recorded as failed.
- A killed client leaves complete runs and perhaps temporary files; the next start removes
  those and runs the rest.
"""

from __future__ import annotations

import os
import socket
import sys
import tempfile
import time
import traceback
import uuid
from collections.abc import Callable, Sequence
from concurrent.futures import CancelledError
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from robotarium_experiments.sweep.cluster import SCHEDULER_TIMEOUT, SchedulerLost, open_client
from robotarium_experiments.sweep.directory import (
    check_directory,
    done_ids,
    prepare_directory,
    record_failure,
    set_aside_incomplete,
    store_run,
)
from robotarium_experiments.sweep.expand import Variant
from robotarium_experiments.sweep.schema import SweepSpec

EXIT_OK = 0
EXIT_FAILURES = 1
EXIT_INTERRUPTED = 130
#: Dask key prefix of the run tasks (`dask.utils.key_split` of every key gives it).
TASK_PREFIX = "sweep-run"


class RunFailed(RuntimeError):
    """A run's exception as text: ``error`` (``"Type: message"``) and ``trace`` (the formatted
    traceback).

    A task raises this instead of the original exception because distributed cannot deliver
    an error whose exception or traceback fails to pickle (a RecursionError's deep traceback
    does): it sends ``Exception(repr(error))`` instead, or, when the traceback fails, its
    client never completes the future (distributed 2026.11), and the sweep would wait forever.
    """

    def __init__(self, error: str, trace: str) -> None:
        super().__init__(error, trace)

    @property
    def error(self) -> str:
        return str(self.args[0])

    @property
    def trace(self) -> str:
        return str(self.args[1])

    def __str__(self) -> str:
        return self.error


@dataclass
class SweepReport:
    """How a sweep (this start of it) ended.

    Attributes
    ----------
    directory : the sweep directory.
    total : variants in the sweep.
    skipped : ids already done before this start.
    ran : ids completed by this start, in the order they arrived.
    failed : ids that failed in this start (invalid or raised).
    interrupted : Ctrl-C stopped it; what finished is kept.
    summary : the statistics files written (none when interrupted).
    task_seconds : per run of this start, the wall time of its task where it ran.
    task_spans : per run of this start, ``(start, end)`` of its task in seconds since the
        epoch on the machine where it ran (`time.time`), for timelines.
    startup_seconds : time to start (or connect to) the Dask cluster; 0 when serial.
    summary_seconds : time to write the statistics.
    """

    directory: Path
    total: int
    skipped: list[str] = field(default_factory=list)
    ran: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    interrupted: bool = False
    summary: list[Path] = field(default_factory=list)
    task_seconds: dict[str, float] = field(default_factory=dict)
    task_spans: dict[str, tuple[float, float]] = field(default_factory=dict)
    startup_seconds: float = 0.0
    summary_seconds: float = 0.0

    @property
    def exit_code(self) -> int:
        if self.interrupted:
            return EXIT_INTERRUPTED
        return EXIT_FAILURES if self.failed else EXIT_OK


# -- the task ---------------------------------------------------------------------------------


def run_variant(data: dict[str, Any]) -> dict[str, Any]:
    """One task: validate, plan and run a variant in a temporary directory on this machine.

    Returns ``{"files": {relative path: bytes}, "seconds", "span", "host", "pid"}`` (``span``:
    start and end, `time.time`); the client writes
    the files, so workers need no access to the sweep directory.

    Raises
    ------
    RunFailed
        With the text of whatever the run raised (a RuntimeError if it did not complete).
    """
    try:
        return _run_variant(data)
    except Exception as exc:
        failure = RunFailed(f"{type(exc).__name__}: {exc}", traceback.format_exc())
    # Raised outside the except clause, so without the original as its context: distributed
    # pickles an error's context chain, tracebacks and all.
    raise failure


def _run_variant(data: dict[str, Any]) -> dict[str, Any]:
    from robotarium_experiments.plan import build_plan
    from robotarium_experiments.runner import execute
    from robotarium_experiments.scenario import ScenarioError, validate_data

    start, started = time.perf_counter(), time.time()
    try:
        # The sweep checked every variant's size when it was expanded (or was forced).
        plan = build_plan(validate_data(data), force=True)
    except ScenarioError as error:
        # The problems on one line ("invalid scenario: a; b"), not ScenarioError's lines.
        raise ValueError("invalid scenario: " + "; ".join(error.problems)) from None
    with tempfile.TemporaryDirectory(prefix="robotarium-sweep-") as tmp:
        report = execute(plan, tmp)
        if report.status != "complete":
            raise RuntimeError(f"the run ended with status {report.status!r}")
        root = Path(tmp)
        files = {
            p.relative_to(root).as_posix(): p.read_bytes()
            for p in sorted(root.rglob("*"))
            if p.is_file()
        }
    return {
        "files": files,
        "seconds": time.perf_counter() - start,
        "span": (started, time.time()),
        "host": socket.gethostname(),
        "pid": os.getpid(),
    }


# -- running ----------------------------------------------------------------------------------


class _Log:
    def __init__(self, stream: TextIO | None, quiet: bool) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.quiet = quiet

    def __call__(self, text: str) -> None:
        if not self.quiet:
            self.stream.write(f"sweep: {text}\n")
            self.stream.flush()


def run_sweep(
    spec: SweepSpec,
    variants: Sequence[Variant],
    directory: str | Path,
    *,
    scheduler: str | None = None,
    workers: int | None = None,
    serial: bool = False,
    sweep_text: str | None = None,
    quiet: bool = False,
    stream: TextIO | None = None,
    on_result: Callable[[str, bool], None] | None = None,
    connect_timeout: float = SCHEDULER_TIMEOUT,
) -> SweepReport:
    """Run every variant not yet done into ``directory`` and write the statistics.

    Parameters
    ----------
    spec, variants : from `load_sweep` and `expand`.
    directory : the sweep directory (created if missing; reopened to resume).
    scheduler : ``tcp://host:port`` of a running Dask scheduler; None: a LocalCluster of
        ``workers`` processes (default: this machine's cores), one thread each.
    serial : run the tasks one after another in this process instead (no Dask).
    sweep_text : the sweep file's text, saved as sweep.yaml.
    quiet, stream : progress lines go to ``stream`` (stderr) unless ``quiet``.
    on_result : called with ``(variant id, succeeded)`` after each result is written.
    connect_timeout : seconds to wait for ``scheduler`` to answer.

    Ctrl-C cancels the pending tasks and returns with ``interrupted`` set; finished runs stay.

    Raises
    ------
    SweepDirectoryError
        ``directory`` holds another sweep (`check_directory`); nothing was written.
    SchedulerError
        ``scheduler`` did not answer; nothing was written. `SchedulerLost` if the connection
        was lost part way: the runs that finished are kept.
    """
    d = Path(directory)
    notes = check_directory(d, variants, sweep_text)
    log = _Log(stream, quiet)
    report = SweepReport(directory=d, total=len(variants))
    done = done_ids(d)
    client = cluster = None
    if not serial and any(v.id not in done and v.error is None for v in variants):
        opened = time.perf_counter()
        client, cluster = open_client(scheduler, workers, connect_timeout)
        report.startup_seconds = time.perf_counter() - opened
    try:
        removed = prepare_directory(d, variants, sweep_text)
        for note in notes:
            log(note)
        for found in set_aside_incomplete(d):
            log(f"{found.describe()}: moved to incomplete/, to be run again")
        if removed:
            log(f"removed {len(removed)} unfinished files left by an earlier start")
        if not _run_pending(variants, d, done, client, log, report, on_result, serial):
            return report
    finally:
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    from robotarium_experiments.sweep.stats import write_summary

    summary_start = time.perf_counter()
    report.summary = write_summary(d, spec, variants)
    report.summary_seconds = time.perf_counter() - summary_start
    log(
        f"finished: {len(report.ran)} ran, {len(report.skipped)} skipped, "
        f"{len(report.failed)} failed; summary in {d / 'summary.md'}"
    )
    return report


def _run_pending(
    variants: Sequence[Variant],
    d: Path,
    done: set[str],
    client: Any,
    log: Callable[[str], None],
    report: SweepReport,
    on_result: Callable[[str, bool], None] | None,
    serial: bool,
) -> bool:
    """Run the variants not in ``done``, recording into ``report``; False if interrupted."""
    pending: list[Variant] = []
    for v in variants:
        if v.id in done:
            report.skipped.append(v.id)
        elif v.error is not None:
            record_failure(d, v, v.error)
            report.failed.append(v.id)
            log(f"{v.id}: invalid scenario: {v.error}")
        else:
            pending.append(v)
    log(
        f"{len(variants)} variants: {len(report.skipped)} done before, "
        f"{len(report.failed)} invalid, {len(pending)} to run"
    )
    started = time.perf_counter()
    finished = 0

    def arrived(v: Variant, payload: dict[str, Any] | None, error: str, trace: str) -> None:
        nonlocal finished
        finished += 1
        if payload is not None:
            store_run(d, v.id, payload["files"])
            report.ran.append(v.id)
            report.task_seconds[v.id] = float(payload["seconds"])
            report.task_spans[v.id] = tuple(payload["span"])
            what = f"done in {payload['seconds']:.1f} s on {payload['host']}:{payload['pid']}"
        else:
            record_failure(d, v, error, trace)
            report.failed.append(v.id)
            what = f"FAILED: {error}"
        elapsed = time.perf_counter() - started
        log(f"[{finished}/{len(pending)}] {v.id} {what} ({elapsed:.0f} s elapsed)")
        if on_result is not None:
            on_result(v.id, payload is not None)

    try:
        if serial:
            for v in pending:
                try:
                    payload = run_variant(v.data)
                except RunFailed as exc:
                    arrived(v, None, exc.error, exc.trace)
                else:
                    arrived(v, payload, "", "")
        elif pending:
            _run_dask(client, pending, arrived, log)
    except KeyboardInterrupt:
        report.interrupted = True
        log(
            f"interrupted: {len(report.ran)} runs finished in this start are kept; start the "
            "sweep again to run the rest"
        )
        return False
    return True


def _run_dask(
    client: Any,
    pending: Sequence[Variant],
    arrived: Callable[[Variant, dict[str, Any] | None, str, str], None],
    log: Callable[[str], None],
) -> None:
    from distributed import KilledWorker, as_completed

    n = len(client.scheduler_info().get("workers", {}))
    address = client.scheduler.address
    log(f"dask scheduler {address}, {n} workers")
    # Fresh keys, never a result cached from an earlier start; one key prefix, so that the
    # scheduler sees one task group and queues it (it hands out queued root tasks only as
    # workers free up; a task group per run would be assigned to workers all at once).
    token = uuid.uuid4().hex[:8]
    futures: dict[Any, Variant] = {}

    def submit(v: Variant, suffix: str = "") -> Any:
        future = client.submit(run_variant, v.data, key=f"{TASK_PREFIX}-{v.id}-{token}{suffix}")
        futures[future] = v
        return future

    def collect(submitted: list[Any], last_try: bool) -> list[Variant]:
        """Record each result as it arrives; return the variants that ended KilledWorker
        (unless ``last_try``: then those are recorded as failed too)."""
        killed: list[Variant] = []
        for future in as_completed(submitted):
            v = futures.pop(future)
            try:
                # result(), not the status: a result can be lost with its worker before it is
                # fetched (status "lost"); result() then waits for it to be computed again.
                payload = future.result()
            except CancelledError:  # the client lost the scheduler, which forgot the tasks
                raise SchedulerLost(
                    address,
                    f"the connection to the scheduler was lost part way ({v.id} was "
                    "cancelled); the runs that finished are kept, start the sweep again to "
                    "run the rest",
                ) from None
            except KilledWorker as exc:
                if not last_try:
                    killed.append(v)
                    log(
                        f"{v.id}: {exc.allowed_failures + 1} workers died while it was on them "
                        "(running, or waiting behind a run that killed them); it runs again "
                        "alone at the end"
                    )
                else:
                    note = (
                        "It was run again with no other run of this sweep beside it, and its "
                        "workers died again: it is what kills them."
                    )
                    arrived(v, None, f"KilledWorker: {exc} {note}", "")
            except RunFailed as exc:
                arrived(v, None, exc.error, exc.trace)
            except Exception as exc:
                trace = "".join(traceback.format_tb(exc.__traceback__))
                arrived(v, None, f"{type(exc).__name__}: {exc}", trace)
            else:
                arrived(v, payload, "", "")
            future.release()
        return killed

    try:
        killed = collect([submit(v) for v in pending], last_try=False)
        # One at a time, so that no other run waits on a worker that this one may kill.
        for v in killed:
            collect([submit(v, "-alone")], last_try=True)
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
