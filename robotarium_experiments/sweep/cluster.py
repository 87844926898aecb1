"""The Dask side of a sweep: connecting to a given scheduler, or starting a LocalCluster tuned
for the runs, and the errors of a scheduler that does not answer or is lost part way."""

from __future__ import annotations

import logging
import os
from typing import Any

#: Seconds to wait for a given Dask scheduler to answer before giving up.
SCHEDULER_TIMEOUT = 5.0


class SchedulerError(ConnectionError):
    """The Dask scheduler given could not be reached.

    Attributes
    ----------
    address : the scheduler address as given.
    reason : what went wrong, one line.
    """

    def __init__(self, address: str, reason: str) -> None:
        self.address = address
        self.reason = reason
        super().__init__(f"scheduler {address}: {reason}")


class SchedulerLost(SchedulerError):
    """The connection to the Dask scheduler was lost part way through a sweep (its pending
    tasks were cancelled); the runs that finished are kept."""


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


def open_client(scheduler: str | None, workers: int | None, timeout: float) -> tuple[Any, Any]:
    """A client of the scheduler at ``scheduler``, or of a new LocalCluster of ``workers``
    processes (with all of them up); ``(client, cluster or None)``.

    Raises SchedulerError if ``scheduler`` does not answer within ``timeout`` seconds or is
    not an address.
    """
    import dask
    from distributed import Client, LocalCluster

    if scheduler is not None:
        reason = None
        try:
            client = Client(scheduler, timeout=timeout)
        except OSError as error:  # refused, unreachable, no answer: all end as a timeout
            reason = f"no Dask scheduler answered within {timeout:g} s"
            if "Timed out trying to connect" not in str(error):
                reason += f" ({type(error).__name__}: {_first_line(error)})"
        except (ValueError, TypeError) as error:  # not an address: scheme, port
            reason = f"not a scheduler address ({_first_line(error)})"
        if reason is not None:
            # Raised outside the except clause, so that the failed Client is not kept alive
            # by the exception's context.
            raise SchedulerError(scheduler, reason)
        return client, None
    n = workers or os.cpu_count() or 1
    # The nannies copy the configuration when they are created, so restarted workers keep it.
    with dask.config.set(LOCAL_WORKER_CONFIG):
        cluster = LocalCluster(
            n_workers=n,
            threads_per_worker=1,
            processes=True,
            host="127.0.0.1",
            dashboard_address=None,
            # No dashboard; the scheduler's small HTTP server on a free port, not 8787, so that
            # several sweeps (or a test beside a sweep) can run at once.
            scheduler_kwargs={"dashboard": False, "dashboard_address": "127.0.0.1:0"},
            silence_logs=logging.ERROR,
        )
    try:
        client = Client(cluster)
        client.wait_for_workers(n, timeout=120)
    except BaseException:
        cluster.close()
        raise
    return client, cluster


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0] if text else type(error).__name__
