"""The testbed's argument checks: one rule and one message form for each kind of argument.

Every public function of ``robotarium_sim`` checks its arguments here, so the same input gets
the same answer everywhere. A wrong type raises ``TypeError``, a wrong value ``ValueError``;
each message names the argument and quotes what it got, ``"<name> must be ...; got
<value>"`` (long values shortened, so a message stays a line whatever the input).

The rules:

- A bool is never a number (``True`` is no gain, count, id or velocity), though Python
  counts it as an ``int``.
- Real scalars (:func:`real`) are ints or floats (numpy's too, and 0-d arrays of them),
  finite unless the caller allows ``inf``.
- Integers (:func:`integer`, :func:`count`, :func:`index`) are ints or numpy integers; a float
  is refused even when it is whole (``2.0``).
- Real arrays (:func:`real_array`, :func:`real_matrix`) hold ints or floats: complex values
  are refused rather than cut to their real part, and strings rather than parsed.
- Robot ids (:func:`robot_ids`) are integer indices (a list, a range, an integer array or
  one integer): unique and in ``[0, N)``. Booleans (a mask), floats (``0.7`` would become
  robot 0), complex numbers and strings are refused, as are repeated ids (with an index the
  last would win) and out-of-range ones (``-1`` would be the last robot).
"""

from __future__ import annotations

import numbers
import operator
import reprlib
from typing import Any

import numpy as np

__all__ = [
    "count",
    "index",
    "integer",
    "real",
    "real_array",
    "real_matrix",
    "robot_ids",
    "shown",
]

_SHORT = reprlib.Repr()
_SHORT.maxstring = 40
_SHORT.maxother = 60
_SHORT.maxlist = _SHORT.maxtuple = _SHORT.maxdict = _SHORT.maxset = 8
_SHORT.maxlevel = 3
#: The longest quoted value in a message, characters.
_LONGEST = 120

#: What a numpy array of each dtype kind holds, in words, for the messages.
_KIND_WORDS = {
    "b": "booleans",
    "c": "complex numbers",
    "U": "strings",
    "S": "bytes",
    "V": "structured records",
    "M": "datetimes",
    "m": "timedeltas",
    "f": "floats",
    "O": "objects",
}


def shown(value: object) -> str:
    """``repr(value)`` on one line, shortened to at most 120 characters (for messages)."""
    if isinstance(value, np.ndarray):
        with np.printoptions(threshold=8, edgeitems=3, precision=6):
            text = repr(value)
    else:
        text = _SHORT.repr(value)
    if "\n" in text:
        text = " ".join(text.split())
    return text if len(text) <= _LONGEST else text[: _LONGEST - 3] + "..."


def _is_bool(value: object) -> bool:
    return isinstance(value, (bool, np.bool_))


def _real_scalar(value: object) -> float | None:
    """``value`` as a float if it is a real number (bools excluded), else None."""
    if _is_bool(value):
        return None
    if isinstance(value, numbers.Real):
        return float(value)
    if isinstance(value, np.ndarray) and value.ndim == 0 and value.dtype.kind in "iuf":
        return float(value)
    return None


def real(
    name: str,
    value: Any,
    *,
    positive: bool = False,
    nonnegative: bool = False,
    allow_inf: bool = False,
) -> float:
    """A real scalar argument as a float.

    Parameters
    ----------
    name : str
        The argument's name, for the messages.
    value : object
    positive, nonnegative : bool
        Require ``value > 0`` or ``value >= 0``.
    allow_inf : bool
        Accept ``+inf`` (and ``-inf`` when no sign is required); NaN is always refused.

    Raises
    ------
    TypeError
        If ``value`` is not a real number (a bool, a string, a complex number, None ...).
    ValueError
        If it is NaN, infinite (unless allowed) or of the wrong sign.
    """
    number = _real_scalar(value)
    if number is None:
        raise TypeError(f"{name} must be a real number; got {shown(value)}")
    bound = "positive" if positive else "non-negative" if nonnegative else ""
    bad_sign = (positive and not number > 0.0) or (nonnegative and not number >= 0.0)
    bad_size = not (np.isfinite(number) or (allow_inf and not np.isnan(number)))
    if bad_sign or bad_size:
        if allow_inf:
            what = f"{bound} (inf allowed)" if bound else "a number (inf allowed)"
        else:
            what = f"finite and {bound}" if bound else "finite"
        raise ValueError(f"{name} must be {what}; got {shown(value)}")
    return number


def integer(name: str, value: Any) -> int:
    """An integer argument (Python or numpy integer; bools and floats refused) as an int.

    Raises
    ------
    TypeError
        If ``value`` is not an integer.
    """
    if not _is_bool(value):
        try:
            return operator.index(value)
        except TypeError:
            pass
    raise TypeError(f"{name} must be an integer; got {shown(value)}")


def count(name: str, value: Any, *, positive: bool = False) -> int:
    """A count: an integer ``>= 0`` (``> 0`` if ``positive``).

    Raises
    ------
    TypeError
        If ``value`` is not an integer.
    ValueError
        If it is negative (or zero when ``positive``).
    """
    number = integer(name, value)
    if number < (1 if positive else 0):
        what = "positive" if positive else "non-negative"
        raise ValueError(f"{name} must be {what}; got {shown(value)}")
    return number


def index(name: str, value: Any, size: int) -> int:
    """An integer index into ``range(size)``.

    Raises
    ------
    TypeError
        If ``value`` is not an integer.
    ValueError
        If it is outside ``[0, size - 1]``.
    """
    number = integer(name, value)
    if not 0 <= number < size:
        raise ValueError(f"{name} must be in [0, {size - 1}]; got {shown(value)}")
    return number


def _object_reals(name: str, array: np.ndarray) -> np.ndarray:
    """An object array whose every element is a real number, as float64."""
    for item in array.flat:
        if _real_scalar(item) is None:
            raise TypeError(f"{name} must hold real numbers; got {shown(item)} among them")
    return array.astype(np.float64)


def real_array(name: str, value: Any, *, finite: bool = True) -> np.ndarray:
    """``value`` as a float64 array of any shape, holding real numbers only.

    Parameters
    ----------
    name : str
    value : array_like
        Ints and floats (nested lists, numpy arrays, scalars).
    finite : bool
        Refuse NaN and inf.

    Returns
    -------
    numpy.ndarray, float64
        ``value`` itself when it was a float64 array already; callers never write into it.

    Raises
    ------
    TypeError
        If ``value`` holds anything but real numbers: booleans, complex numbers, strings,
        None, ...
    ValueError
        If it is ragged, or (``finite``) holds NaN or inf.
    """
    if isinstance(value, (str, bytes)) or _is_bool(value):
        raise TypeError(f"{name} must be an array of real numbers; got {shown(value)}")
    try:
        array = np.asarray(value)
    except ValueError as error:  # ragged nesting
        raise ValueError(
            f"{name} must be a rectangular array of real numbers; got {shown(value)}"
        ) from error
    kind = array.dtype.kind
    if kind == "O":
        array = _object_reals(name, array)
    elif kind not in "iuf":
        words = _KIND_WORDS.get(kind, str(array.dtype))
        raise TypeError(f"{name} must be an array of real numbers; got {words} {shown(value)}")
    array = array.astype(np.float64, copy=False)
    if finite and not np.all(np.isfinite(array)):
        raise ValueError(f"{name} must be finite; got NaN or inf in {shown(value)}")
    return array


def real_matrix(
    name: str,
    value: Any,
    rows: int | tuple[int, ...],
    columns: int | None = None,
    *,
    finite: bool = True,
    largest: float | None = None,
) -> np.ndarray:
    """``value`` as a float64 array ``(rows, N)`` of real numbers (one column per robot).

    Parameters
    ----------
    name : str
    value : array_like
    rows : int or tuple of int
        The number of rows, or the numbers accepted.
    columns : int, optional
        The number of columns (``N`` of an argument checked before).
    finite : bool
        Refuse NaN and inf, naming the columns that hold them.
    largest : float, optional
        Refuse entries of larger magnitude, naming their columns.

    Raises
    ------
    TypeError
        As :func:`real_array`.
    ValueError
        If the shape is wrong, or an entry is not finite or too large.
    """
    array = real_array(name, value, finite=False)
    accepted = (rows,) if isinstance(rows, int) else rows
    n = "N" if columns is None else columns
    expected = " or ".join(f"({r}, {n})" for r in accepted)
    if array.ndim != 2 or array.shape[0] not in accepted:
        raise ValueError(f"{name} must have shape {expected}; got {array.shape}")
    if columns is not None and array.shape[1] != columns:
        raise ValueError(f"{name} must have shape {expected}; got {array.shape}")
    if finite:
        bad = ~np.all(np.isfinite(array), axis=0)
        if bad.any():
            raise ValueError(f"{name} contains NaN/inf (column(s) {_columns(bad)})")
    if largest is not None:
        with np.errstate(invalid="ignore"):
            big = np.any(np.abs(array) > largest, axis=0)
        if big.any():
            raise ValueError(
                f"{name} holds values too large to compute with: |value| > {largest:g} "
                f"(column(s) {_columns(big)})"
            )
    return array


def _columns(mask: np.ndarray) -> str:
    """The first few columns where ``mask`` ``(N,)`` holds, as a list's text."""
    return _listed(np.flatnonzero(mask), 5)


def _listed(values: np.ndarray, most: int = 8) -> str:
    """The first ``most`` of ``values`` ``(K,)`` as a list's text, and how many more."""
    more = f" and {values.size - most} more" if values.size > most else ""
    return f"{values[:most].tolist()}{more}"


def robot_ids(ids: Any, number_of_robots: int, *, name: str = "ids") -> np.ndarray:
    """Robot ids as int64 ``(K,)``, in the order given: unique integers in ``[0, N)``.

    Parameters
    ----------
    ids : int, sequence of int, range or integer array
        Indices of robots (any nesting is flattened, as numpy flattens an index).
    number_of_robots : int
        ``N``.
    name : str
        The argument's name, for the messages.

    Raises
    ------
    TypeError
        If an id is not an integer: a bool (a mask: give ``numpy.flatnonzero(mask)``), a
        float, a complex number, a string, None, ...
    ValueError
        If ids are ragged, repeated, or outside ``[0, N - 1]``; the message lists them.
    """
    if _is_bool(ids) or isinstance(ids, (str, bytes)):
        raise TypeError(f"{name} must be integer robot indices; got {shown(ids)}")
    try:
        array = np.asarray(ids)
    except ValueError as error:  # ragged nesting
        raise ValueError(
            f"{name} must be a flat sequence of robot indices; got {shown(ids)}"
        ) from error
    if array.size == 0:
        return np.zeros(0, dtype=np.int64)
    kind = array.dtype.kind
    flat = array.reshape(-1)
    if kind == "O" or (kind in "iu" and not isinstance(ids, np.ndarray)):
        # A list may mix bools in among ints ([True, 1] becomes an int array): look at each.
        items = np.asarray(ids, dtype=object).reshape(-1) if kind != "O" else flat
        for item in items:
            if _is_bool(item) or not isinstance(item, (numbers.Integral, np.integer)):
                raise TypeError(
                    f"{name} must be integer robot indices; got {shown(item)} among them"
                )
        values = [int(item) for item in items]
    elif kind in "iu":
        values = None
    else:
        words = _KIND_WORDS.get(kind, str(array.dtype))
        hint = " (for a mask give numpy.flatnonzero(mask))" if kind == "b" else ""
        raise TypeError(f"{name} must be integer robot indices{hint}; got {words} {shown(ids)}")
    index_array = np.asarray(flat if values is None else values)
    outside = (index_array < 0) | (index_array >= number_of_robots)
    if outside.any():
        raise ValueError(
            f"{name} must lie in [0, {number_of_robots - 1}]; got {_listed(index_array[outside])}"
        )
    index_array = index_array.astype(np.int64)
    unique, counts = np.unique(index_array, return_counts=True)
    if unique.size != index_array.size:
        raise ValueError(f"{name} must be unique; got {_listed(unique[counts > 1])} more than once")
    return index_array
