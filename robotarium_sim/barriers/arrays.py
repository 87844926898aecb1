"""Validation of the ``(rows, N)`` arrays that certificates and mappings take."""

from __future__ import annotations

import numpy as np

from robotarium_sim import validation

#: Largest magnitude of an entry (m, m/s, rad/s) that certificates and mappings compute with.
#: No robot's position or speed comes near it; beyond it the certificates' arithmetic (cubes
#: of squared distances) overflows float64 or passes the QP solvers numbers they read as
#: infinite, so such an input is refused up front rather than answered with garbage.
LARGEST_MAGNITUDE = 1e6


def checked_array(
    name: str, value: object, rows: int | tuple[int, ...], columns: int | None = None
) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(rows, N)``, or raise.

    The rule of :func:`robotarium_sim.validation.real_matrix`, with every entry finite and at
    most :data:`LARGEST_MAGNITUDE` in magnitude.

    Parameters
    ----------
    name : str
        Argument name used in the error message.
    value : array_like
        The argument.
    rows : int or tuple of int
        Required number of rows, or the numbers accepted.
    columns : int, optional
        Required number of columns (``N`` of an argument checked before).

    Returns
    -------
    numpy.ndarray, shape (rows, N), float64
        A new array when ``value`` was not float64 already, else ``value`` itself; callers
        never write into it.

    Raises
    ------
    TypeError
        If ``value`` holds anything but real numbers (complex, booleans, strings, ...).
    ValueError
        If the shape is wrong, or an entry is NaN, inf or larger than
        :data:`LARGEST_MAGNITUDE`; the message names ``name`` and the columns.
    """
    return validation.real_matrix(name, value, rows, columns, largest=LARGEST_MAGNITUDE)
