"""Running a sweep: one task per variant on dask.distributed (or in-process), results written
atomically on the client as they arrive, and a restarted sweep skipping what is done.

Layout of a sweep directory::

    sweep.yaml              the sweep file as given
    variants.json           every variant: id, overrides, validation error
    runs/<variant-id>/      one complete run (results.json, scenario.yaml, ...); present = done
    failures/<variant-id>.json   {variant, overrides, error, traceback} of a failed variant
    summary.md, summary.csv, summary.png, runs.csv   the statistics (`stats.write_summary`)

A run is written into ``runs/.tmp-<id>-<pid>/`` and renamed into place when every file is on
disk, so a crash leaves either the whole run or a temporary directory that the next start
removes. Failed variants are tried again when the sweep is started again.
"""

from __future__ import annotations

import logging
import os
import shutil
import socket
import sys
import tempfile
import time
import traceback
import uuid
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

from robotarium_experiments.outputs import atomic_write_json, atomic_write_text
from robotarium_experiments.sweep.expand import Variant
from robotarium_experiments.sweep.schema import SweepSpec

EXIT_OK = 0
EXIT_FAILURES = 1
EXIT_INTERRUPTED = 130
TMP_PREFIX = ".tmp-"
#: Dask key prefix of the run tasks (`dask.utils.key_split` of every key gives it).
TASK_PREFIX = "sweep-run"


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
    the files, so workers need no access to the sweep directory. Raises whatever the run
    raised, or RuntimeError if it did not complete.
    """
    from robotarium_experiments.plan import build_plan
    from robotarium_experiments.runner import execute
    from robotarium_experiments.scenario import ScenarioError, validate_data

    start, started = time.perf_counter(), time.time()
    try:
        plan = build_plan(validate_data(data))
    except ScenarioError as error:
        # ScenarioError does not survive pickling back from a worker (its args are its
        # joined message, not the list of problems); a ValueError with the message does.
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


# -- the sweep directory ----------------------------------------------------------------------


def runs_dir(directory: str | Path) -> Path:
    return Path(directory) / "runs"


def failures_dir(directory: str | Path) -> Path:
    return Path(directory) / "failures"


def done_ids(directory: str | Path) -> set[str]:
    """Ids of the runs present (complete) in a sweep directory."""
    d = runs_dir(directory)
    if not d.is_dir():
        return set()
    return {p.name for p in d.iterdir() if p.is_dir() and not p.name.startswith(TMP_PREFIX)}


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def store_run(directory: str | Path, variant_id: str, files: dict[str, bytes]) -> Path:
    """Write a run's files into ``runs/<variant_id>/`` atomically: all of them or none.

    Raises FileExistsError if the run is already there.
    """
    runs = runs_dir(directory)
    runs.mkdir(parents=True, exist_ok=True)
    final = runs / variant_id
    if final.exists():
        raise FileExistsError(f"run {variant_id} is already in {runs}")
    tmp = runs / f"{TMP_PREFIX}{variant_id}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    for name, data in files.items():
        path = tmp / name
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb") as handle:
            handle.write(data)
            handle.flush()
            os.fsync(handle.fileno())
    _fsync_dir(tmp)
    os.rename(tmp, final)
    _fsync_dir(runs)
    stale = failures_dir(directory) / f"{variant_id}.json"
    stale.unlink(missing_ok=True)
    return final


def record_failure(directory: str | Path, variant: Variant, error: str, trace: str = "") -> Path:
    """Write ``failures/<id>.json`` with the variant, its overrides, the error and traceback."""
    return atomic_write_json(
        failures_dir(directory) / f"{variant.id}.json",
        {
            "variant": variant.id,
            "overrides": variant.overrides,
            "error": error,
            "traceback": trace,
        },
    )


def prepare_directory(
    directory: str | Path, variants: Sequence[Variant], sweep_text: str | None = None
) -> Path:
    """Create the sweep directory (or reopen it), drop leftover temporary runs, and write
    sweep.yaml and variants.json."""
    d = Path(directory)
    runs_dir(d).mkdir(parents=True, exist_ok=True)
    failures_dir(d).mkdir(parents=True, exist_ok=True)
    for p in runs_dir(d).iterdir():
        if p.name.startswith(TMP_PREFIX):
            shutil.rmtree(p, ignore_errors=True)
    if sweep_text is not None:
        atomic_write_text(d / "sweep.yaml", sweep_text)
    atomic_write_json(
        d / "variants.json",
        [{"id": v.id, "overrides": v.overrides, "error": v.error} for v in variants],
    )
    return d


# -- running ----------------------------------------------------------------------------------


class _Log:
    def __init__(self, stream: TextIO | None, quiet: bool) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.quiet = quiet

    def __call__(self, text: str) -> None:
        if not self.quiet:
            self.stream.write(f"sweep: {text}\n")
            self.stream.flush()


#: Dask settings of the local cluster (measured with benchmarks/sweep.py: a task
#: ran 9 % slower in a default worker than in a plain process, 3 % with these). The worker's
#: statistical profiler samples the running thread every 10 ms, taking the GIL each time; the
#: nanny's MALLOC_TRIM_THRESHOLD_ turns off glibc's adaptive mmap threshold, so every large
#: numpy temporary is mapped and faulted in afresh. The BLAS thread caps stay.
#: The scheduler sends a worker its next run only when it is free (saturation 1.0, not 1.1
#: which keeps one queued per worker): with runs of equal length a queued run could leave the
#: other worker idle for a whole run at the tail.
LOCAL_WORKER_CONFIG = {
    "distributed.worker.profile.enabled": False,
    "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": None,
    "distributed.scheduler.worker-saturation": 1.0,
}


def _open_client(scheduler: str | None, workers: int | None) -> tuple[Any, Any]:
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        return Client(scheduler, timeout="30s"), None
    # The nannies copy the configuration when they are created, so restarted workers keep it.
    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = LocalCluster(
            n_workers=workers or os.cpu_count() or 1,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # No dashboard; the scheduler's small HTTP server on a free port, not 8787, so that
            # several sweeps (or a test beside a sweep) can run at once.
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        )
    return Client(cluster), cluster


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

    Ctrl-C cancels the pending tasks and returns with ``interrupted`` set; finished runs stay.
    """
    d = prepare_directory(directory, variants, sweep_text)
    log = _Log(stream, quiet)
    report = SweepReport(directory=d, total=len(variants))
    done = done_ids(d)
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
                except Exception as exc:
                    arrived(v, None, f"{type(exc).__name__}: {exc}", traceback.format_exc())
                else:
                    arrived(v, payload, "", "")
        elif pending:
            _run_dask(pending, scheduler, workers, arrived, log, report)
    except KeyboardInterrupt:
        report.interrupted = True
        log(
            f"interrupted: {len(report.ran)} runs finished in this start are kept; start the "
            "sweep again to run the rest"
        )
        return report
    from robotarium_experiments.sweep.stats import write_summary

    summary_start = time.perf_counter()
    report.summary = write_summary(d, spec, variants)
    report.summary_seconds = time.perf_counter() - summary_start
    log(
        f"finished: {len(report.ran)} ran, {len(report.skipped)} skipped, "
        f"{len(report.failed)} failed; summary in {d / 'summary.md'}"
    )
    return report


def _run_dask(
    pending: Sequence[Variant],
    scheduler: str | None,
    workers: int | None,
    arrived: Callable[[Variant, dict[str, Any] | None, str, str], None],
    log: Callable[[str], None],
    report: SweepReport,
) -> None:
    from distributed import as_completed

    opened = time.perf_counter()
    client, cluster = _open_client(scheduler, workers)
    if scheduler is None:
        client.wait_for_workers(workers or os.cpu_count() or 1, timeout=120)
    report.startup_seconds = time.perf_counter() - opened
    futures: dict[Any, Variant] = {}
    try:
        n = len(client.scheduler_info().get("workers", {}))
        log(f"dask scheduler {client.scheduler.address}, {n} workers")
        # Fresh keys, never a result cached from an earlier start; one key prefix, so that the
        # scheduler sees one task group and queues it (it hands out queued root tasks only as
        # workers free up; a task group per run would be assigned to workers all at once).
        token = uuid.uuid4().hex[:8]
        for v in pending:
            key = f"{TASK_PREFIX}-{v.id}-{token}"
            futures[client.submit(run_variant, v.data, key=key)] = v
        for future in as_completed(futures):
            v = futures[future]
            if future.status == "finished":
                arrived(v, future.result(), "", "")
            else:
                exc = future.exception()
                tb = future.traceback()
                trace = "".join(traceback.format_tb(tb)) if tb is not None else ""
                arrived(v, None, f"{type(exc).__name__}: {exc}", trace)
            future.release()
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
