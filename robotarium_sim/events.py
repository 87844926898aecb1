"""Hand-off of barrier-certificate failures to the testbed's safety report.

The rps API keeps certificates and the simulator apart (a certificate is a plain function of
``(dxi, x)``), yet the testbed must count a failed QP in its report. A certificate reports the
event here, and the :class:`~robotarium_sim.robotarium.Robotarium` that last handed out its
poses (`get_poses`) listens: a script calls its certificate between ``get_poses()`` and
``step()``, so with two simulators in one process each failure is counted by the one being
stepped (until the first ``get_poses``, by the one created last). Counts live on that
instance, never in this module.
"""

from __future__ import annotations

import weakref
from collections.abc import Callable

_listener: weakref.WeakMethod[Callable[[str], None]] | None = None


def set_listener(callback: Callable[[str], None] | None) -> None:
    """Make ``callback`` (a bound method) receive every later failure; ``None`` detaches."""
    global _listener
    _listener = None if callback is None else weakref.WeakMethod(callback)  # type: ignore[arg-type]


def report_barrier_failure(message: str) -> None:
    """Tell the listening testbed, if one is still alive, that a certificate braked."""
    callback = _listener() if _listener is not None else None
    if callback is not None:
        callback(message)
