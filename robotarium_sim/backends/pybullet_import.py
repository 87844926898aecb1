"""PyBullet, imported without the banner its C module prints.

``import pybullet`` prints "pybullet build time: ..." from C, straight to file descriptor 2
and past ``sys.stderr``, so ``--quiet`` runs and scripts that keep stderr for errors would
show it. Importing through this module sends descriptor 2 to /dev/null for that import only.
(Python errors of the import are exceptions, not output, and still propagate.)
"""

from __future__ import annotations

import contextlib
import os
import sys
from collections.abc import Iterator
from types import ModuleType


@contextlib.contextmanager
def _stderr_descriptor_silenced() -> Iterator[None]:
    try:
        saved = os.dup(2)
    except OSError:  # no descriptor 2 at all: nothing to protect
        yield
        return
    sys.stderr.flush()
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


def import_pybullet() -> ModuleType:
    """The ``pybullet`` module, imported (once) with its banner silenced."""
    if "pybullet" not in sys.modules:
        with _stderr_descriptor_silenced():
            import pybullet  # noqa: F401
    return sys.modules["pybullet"]


pybullet = import_pybullet()
