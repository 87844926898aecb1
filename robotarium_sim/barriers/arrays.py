"""Validation of the ``(rows, N)`` arrays that certificates and mappings take."""

from __future__ import annotations

import numpy as np


def checked_array(
    name: str, value: object, rows: int | tuple[int, ...], columns: int | None = None
) -> np.ndarray:
    """Return ``value`` as a float array of shape ``(rows, N)``, or raise ``ValueError``.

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
    """
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as error:
        raise ValueError(f"{name} must be a numeric array; got {type(value).__name__}") from error
    accepted = (rows,) if isinstance(rows, int) else rows
    n = "N" if columns is None else columns
    expected = " or ".join(f"({r}, {n})" for r in accepted)
    if array.ndim != 2 or array.shape[0] not in accepted:
        raise ValueError(f"{name} must have shape {expected}; got {array.shape}")
    if columns is not None and array.shape[1] != columns:
        raise ValueError(f"{name} must have shape {expected}; got {array.shape}")
    if not np.all(np.isfinite(array)):
        bad = np.flatnonzero(~np.all(np.isfinite(array), axis=0))
        raise ValueError(f"{name} contains NaN/inf (column(s) {bad[:5].tolist()})")
    return array
