"""The sweep directory: where each run and failure goes, what a restart finds done, and the
check that a directory holds (a start of) this sweep.

Layout of a sweep directory::

    sweep.yaml              the sweep file as given
    variants.json           every variant: id, overrides, validation error
    runs/<variant-id>/      one complete run (results.json, scenario.yaml, ...); present = done
    incomplete/<variant-id>/   a run found incomplete on a start (its results.json is not
                            final or a file it lists is missing), set aside and run again
    failures/<variant-id>.json   {variant, overrides, error, traceback} of a failed variant
    summary.md, summary.csv, summary.png, runs.csv   the statistics (`stats.write_summary`)

A run is written into ``runs/.tmp-<id>-<pid>/`` and renamed into place when every file is on
disk, so a crash leaves either the whole run or a temporary directory that the next start
removes (`prepare_directory`). Failed variants are tried again when the sweep is started again.
A directory that holds another sweep (variants that are not this sweep's) is refused before
anything is written (`check_directory`); the same sweep, or one that only adds variants,
resumes.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from robotarium_experiments.outputs import atomic_write_json, atomic_write_text, to_jsonable
from robotarium_experiments.run_directory import RunInspection, inspect_run
from robotarium_experiments.sweep.expand import Variant

#: Prefix of the temporary directories of runs being written, under runs/.
TMP_PREFIX = ".tmp-"
#: What a sweep directory holds (besides the temporary files of interrupted writes).
SWEEP_ENTRIES = frozenset(
    {"sweep.yaml", "variants.json", "runs", "failures", "incomplete"}
    | {"summary.md", "summary.csv", "summary.png", "runs.csv"}
)


class SweepDirectoryError(ValueError):
    """A sweep directory that holds something other than (a start of) this sweep.

    Attributes
    ----------
    directory : the directory.
    reason : what it holds, e.g. ``holds runs of another sweep (...)``.
    """

    def __init__(self, directory: Path, reason: str) -> None:
        self.directory = directory
        self.reason = reason
        super().__init__(f"{directory} {reason}; choose another directory or remove it")


def runs_dir(directory: str | Path) -> Path:
    return Path(directory) / "runs"


def failures_dir(directory: str | Path) -> Path:
    return Path(directory) / "failures"


def _stored_runs(directory: str | Path) -> list[Path]:
    d = runs_dir(directory)
    if not d.is_dir():
        return []
    return [p for p in d.iterdir() if p.is_dir() and not p.name.startswith(TMP_PREFIX)]


def done_ids(directory: str | Path) -> set[str]:
    """Ids of the complete runs in a sweep directory (by their results.json marker)."""
    return {p.name for p in _stored_runs(directory) if inspect_run(p).complete}


def set_aside_incomplete(directory: str | Path) -> list[RunInspection]:
    """Move every run of ``runs/`` that is not complete into ``incomplete/`` (nothing is
    deleted; a later run of the same variant replaces it in ``runs/``); returns what each
    was."""
    found = []
    for p in _stored_runs(directory):
        inspection = inspect_run(p)
        if inspection.complete:
            continue
        target = Path(directory) / "incomplete" / p.name
        n = 1
        while target.exists():
            n += 1
            target = target.with_name(f"{p.name}-{n}")
        target.parent.mkdir(exist_ok=True)
        os.rename(p, target)
        found.append(inspection)
    return found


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


def _interrupted_write(name: str) -> bool:
    """A temporary file of `outputs.atomic_path` (``.<stem>.tmp-<pid>-<hex><suffix>``)."""
    return name.startswith(".") and ".tmp-" in name


def _plain(value: Any) -> Any:
    """``value`` as it reads back from JSON, for comparing with variants.json."""
    return json.loads(json.dumps(to_jsonable(value)))


def check_directory(
    directory: str | Path, variants: Sequence[Variant], sweep_text: str | None = None
) -> list[str]:
    """Check, writing nothing, that ``directory`` is missing, empty, or holds this sweep.

    It holds this sweep when every variant its variants.json lists, and every run under
    runs/, is one of ``variants`` with the same overrides; ``variants`` may add more (more
    seeds, say). sweep.yaml may differ (a comment, or an added seed).

    Returns
    -------
    notes : for the progress log, e.g. that sweep.yaml changed but every run stays valid.

    Raises
    ------
    SweepDirectoryError
        The directory holds another sweep, files that are not a sweep's, or an unreadable
        variants.json; or it is not a directory.
    """
    d = Path(directory)
    if not d.exists():
        return []
    if not d.is_dir():
        raise SweepDirectoryError(d, "exists and is not a directory")
    entries = sorted(p.name for p in d.iterdir() if not _interrupted_write(p.name))
    if not entries:
        return []
    ours = {v.id: _plain(v.overrides) for v in variants}
    listed = _listed_variants(d, entries)
    done = done_ids(d)
    foreign = [i for i in listed if i not in ours]
    changed = [i for i in listed if i in ours and _plain(listed[i]) != ours[i]]
    stray = sorted(done - ours.keys() - set(foreign))
    yaml_path = d / "sweep.yaml"
    yaml_differs = (
        sweep_text is not None
        and yaml_path.is_file()
        and yaml_path.read_text(encoding="utf-8") != sweep_text
    )
    if foreign or changed or stray:
        raise _another_sweep(d, listed, ours, done, foreign, changed, stray, yaml_differs)
    notes = []
    if yaml_differs:
        notes.append(
            "sweep.yaml differs from the one saved there, but every variant it lists is one "
            "of this sweep: its runs are kept"
        )
    added = len(ours.keys() - listed.keys())
    if listed and added:
        notes.append(f"{added} variants are new since the last start")
    return notes


def _listed_variants(d: Path, entries: list[str]) -> dict[str, Any]:
    """The overrides by variant id of the sweep in ``d`` (its variants.json; none without one,
    where the directory may hold only a sweep's entries)."""
    listed: dict[str, Any] = {}
    if (d / "variants.json").is_file():
        try:
            saved = json.loads((d / "variants.json").read_text(encoding="utf-8"))
            listed = {str(entry["id"]): entry.get("overrides", {}) for entry in saved}
        except (OSError, ValueError, TypeError, KeyError, AttributeError) as error:
            raise SweepDirectoryError(
                d, f"holds a variants.json that cannot be read ({type(error).__name__}: {error})"
            ) from None
    else:
        strangers = [name for name in entries if name not in SWEEP_ENTRIES]
        if strangers:
            more = f" and {len(strangers) - 1} more" if len(strangers) > 1 else ""
            raise SweepDirectoryError(
                d, f"is not empty and holds no sweep (no variants.json; {strangers[0]!r}{more})"
            )
    return listed


def _another_sweep(
    d: Path,
    listed: dict[str, Any],
    ours: dict[str, Any],
    done: set[str],
    foreign: list[str],
    changed: list[str],
    stray: list[str],
    yaml_differs: bool,
) -> SweepDirectoryError:
    """The error saying how the sweep in ``d`` differs from this one."""
    parts = ["sweep.yaml differs"] if yaml_differs else []
    if foreign:
        n_done = sum(i in done for i in foreign)
        parts.append(
            f"{len(foreign)} of its {len(listed)} variants are not in this sweep "
            f"({n_done} of them done), e.g. {foreign[0]}"
        )
    if changed:
        i = changed[0]
        parts.append(
            f"{len(changed)} variants have other overrides, e.g. {i}: {listed[i]} there, "
            f"{ours[i]} here"
        )
    if stray:
        parts.append(
            f"runs/ holds {len(stray)} runs of variants that are not in this sweep, e.g. {stray[0]}"
        )
    theirs = done & {*foreign, *changed, *stray}
    what = "runs of another sweep" if theirs else "another sweep"
    return SweepDirectoryError(d, f"holds {what} ({'; '.join(parts)})")


def prepare_directory(
    directory: str | Path, variants: Sequence[Variant], sweep_text: str | None = None
) -> list[Path]:
    """Create the sweep directory (or reopen it), remove what interrupted writes left
    (temporary runs and files), and write sweep.yaml and variants.json.

    Returns the paths removed.
    """
    d = Path(directory)
    runs_dir(d).mkdir(parents=True, exist_ok=True)
    failures_dir(d).mkdir(parents=True, exist_ok=True)
    removed = []
    for p in runs_dir(d).iterdir():
        if p.name.startswith(TMP_PREFIX):
            shutil.rmtree(p, ignore_errors=True)
            removed.append(p)
    for folder in (d, failures_dir(d)):
        for p in folder.iterdir():
            if _interrupted_write(p.name) and p.is_file():
                p.unlink(missing_ok=True)
                removed.append(p)
    if sweep_text is not None:
        atomic_write_text(d / "sweep.yaml", sweep_text)
    atomic_write_json(
        d / "variants.json",
        [{"id": v.id, "overrides": v.overrides, "error": v.error} for v in variants],
    )
    return removed
