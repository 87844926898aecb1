"""Hand-off of barrier-certificate failures to the testbed's safety report.

The rps API keeps certificates and the simulator apart (a certificate is a plain function of
``(dxi, x)``), yet the testbed must count a failed QP in its report. A certificate reports the
event here; the :class:`~robotarium_sim.robotarium.Robotarium` created most recently in this
process listens. Counts live on that instance, never in this module.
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
