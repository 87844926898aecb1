"""NumPy names that NumPy 2 removed and the Robotarium's legacy scripts still use.

The classic simulator's examples (5f4b290) build their poses with ``np.mat('1 0.5; ...')``;
NumPy 2.0 removed ``np.mat`` (v1.0.0's examples use ``np.asmatrix``, which remains, as does
``np.matrix``). No other removed name occurs in any release's examples. Inside
:func:`legacy_numpy_names` the removed names resolve again; afterwards numpy is as it was.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numpy as np

#: Removed name -> what it was an alias of.
LEGACY_NUMPY_NAMES = {"mat": np.asmatrix}


@contextlib.contextmanager
def legacy_numpy_names() -> Iterator[list[str]]:
    """Restore :data:`LEGACY_NUMPY_NAMES` on the numpy module for the block.

    Yields
    ------
    list of str
        The names added (empty on a NumPy that still has them all).
    """
    added = []
    for name, value in LEGACY_NUMPY_NAMES.items():
        if name not in vars(np):
            setattr(np, name, value)
            added.append(name)
    try:
        yield added
    finally:
        for name in added:
            vars(np).pop(name, None)
