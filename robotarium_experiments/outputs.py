"""Writing a run's files so that a crash never leaves a half-written one, and the tables
(made by `robotarium_experiments.tables`, whose names are re-exported here).

Every file goes to a temporary name in its own directory, is flushed and fsynced, and then
renamed over the final name with `os.replace` (atomic on POSIX and Windows); the directory is
fsynced after the rename where the platform allows. A reader therefore sees either no file or
a complete one.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import secrets
from collections.abc import Iterator, Mapping
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from robotarium_experiments.tables import (
    PUBLISHED_TABLE1,
    PUBLISHED_TABLE2,
    RESPONSE_COLUMNS,
    TABLE_POLICIES,
    render_tables,
    response_rows,
    rows_to_csv,
    table1_rows,
    table2_rows,
)

__all__ = [
    "PUBLISHED_TABLE1",
    "PUBLISHED_TABLE2",
    "RESPONSE_COLUMNS",
    "TABLE_POLICIES",
    "atomic_path",
    "atomic_write_bytes",
    "atomic_write_json",
    "atomic_write_npz",
    "atomic_write_text",
    "check_out_dir",
    "create_run_dir",
    "render_tables",
    "response_rows",
    "rows_to_csv",
    "table1_rows",
    "table2_rows",
    "to_jsonable",
    "write_tables",
]


# -- atomic files -----------------------------------------------------------------------------


def _fsync_directory(directory: Path) -> None:
    if os.name != "posix":
        return  # directories cannot be opened for fsync on Windows
    fd = os.open(directory, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path`` (same suffix); on success it replaces ``path``.

    For writers that want a file name (matplotlib, imageio, numpy): they write the temporary
    file, which is then fsynced and renamed over ``path``. On an exception the temporary file
    is removed and ``path`` is untouched.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = final.with_name(f".{final.stem}.tmp-{os.getpid()}-{secrets.token_hex(4)}{final.suffix}")
    try:
        yield tmp
        with open(tmp, "rb+") as handle:
            os.fsync(handle.fileno())
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    _fsync_directory(final.parent)


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically; returns the path."""
    with atomic_path(path) as tmp, open(tmp, "wb") as handle:
        handle.write(data)
        handle.flush()
    return Path(path)


def atomic_write_text(path: str | Path, text: str) -> Path:
    """Write UTF-8 ``text`` to ``path`` atomically (``\\n`` line ends)."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def to_jsonable(value: Any) -> Any:
    """numpy scalars and arrays, tuples and Paths as plain JSON values."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, (np.floating, float)):
        f = float(value)
        if not math.isfinite(f):
            raise ValueError(f"not a finite number: {f!r} (JSON has no NaN or inf)")
        return f
    if isinstance(value, Path):
        return value.as_posix()
    return value


def atomic_write_json(path: str | Path, data: Any) -> Path:
    """Write ``data`` as indented JSON (strict: no NaN or inf) atomically."""
    text = json.dumps(to_jsonable(data), indent=2, allow_nan=False)
    return atomic_write_text(path, text + "\n")


def atomic_write_npz(path: str | Path, arrays: Mapping[str, np.ndarray]) -> Path:
    """Write ``arrays`` as a compressed ``.npz`` atomically."""
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **{k: np.asarray(v) for k, v in arrays.items()})
    return atomic_write_bytes(path, buffer.getvalue())


# -- the run directory ------------------------------------------------------------------------


def check_out_dir(path: str | Path) -> list[str]:
    """Problems with ``--out`` as a run directory (it may exist only if empty, and it or the
    nearest existing folder above it must be writable)."""
    p = Path(path)
    if p.exists() and not p.is_dir():
        return [f"--out {path}: exists and is not a directory"]
    existing = p
    while not existing.exists() and existing != existing.parent:
        existing = existing.parent
    if not os.access(existing, os.W_OK | os.X_OK):
        return [f"--out {path}: {existing} is not writable"]
    if p.is_dir() and any(p.iterdir()):
        if (p / "results.json").is_file():
            from robotarium_experiments.run_directory import inspect_run

            found = inspect_run(p).describe()
            return [f"--out {path}: exists and is not empty: it holds a run ({found})"]
        return [f"--out {path}: exists and is not empty"]
    return []


def create_run_dir(
    name: str,
    *,
    out: str | Path | None = None,
    base: str | Path = "runs",
    now: datetime | None = None,
) -> Path:
    """Create the run directory: ``out`` if given, else ``base/<name>-<YYYYmmdd-HHMMSS>``
    (``-2``, ``-3``, ... appended if that exists already)."""
    if out is not None:
        p = Path(out)
        p.mkdir(parents=True, exist_ok=True)
        return p
    stamp = (now or datetime.now()).strftime("%Y%m%d-%H%M%S")
    root = Path(base)
    root.mkdir(parents=True, exist_ok=True)
    for attempt in range(1, 1000):
        suffix = "" if attempt == 1 else f"-{attempt}"
        p = root / f"{name}-{stamp}{suffix}"
        try:
            p.mkdir()
        except FileExistsError:
            continue
        return p
    raise FileExistsError(f"no free run directory name for {name}-{stamp} under {root}")


def write_tables(directory: str | Path, results: Mapping[str, Any]) -> list[Path]:
    """Write tables.md, table1.csv and table2.csv into ``directory``, and response.csv when
    the results have a ``response`` section; returns their paths."""
    d = Path(directory)
    paths = [
        atomic_write_text(d / "tables.md", render_tables(results)),
        atomic_write_text(d / "table1.csv", rows_to_csv(table1_rows(results))),
        atomic_write_text(d / "table2.csv", rows_to_csv(table2_rows(results))),
    ]
    if results.get("response") is not None:
        rows = response_rows(results)
        text = rows_to_csv(rows) if rows else ",".join(RESPONSE_COLUMNS) + "\n"
        paths.append(atomic_write_text(d / "response.csv", text))
    return paths
