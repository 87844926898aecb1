"""What a run directory holds, told by its one marker: results.json.

results.json is rewritten at the start of every phase with ``"status": "running"`` and the
``"phase"``, and written once more last of all, after every file it lists is on disk (each
written to a temporary name, fsynced and renamed), with the run's final status: ``complete``,
``interrupted`` or ``failed``. So a directory whose results.json says ``running`` was stopped
(killed, crashed) during that phase, and one that says ``complete`` lists only files that are
there in full. `inspect_run` reads a directory and says which it is and what is missing.
"""

from __future__ import annotations

import json
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

#: Statuses of a run's results.json; only ``running`` is not final.
FINAL_STATUSES = ("complete", "interrupted", "failed")


@dataclass(frozen=True)
class RunInspection:
    """What `inspect_run` found.

    Attributes
    ----------
    directory : the run directory.
    status : results.json's status, or ``"missing"`` (no results.json: stopped before its
        first phase was marked) or ``"unreadable"``.
    phase : the phase a ``running`` run was stopped in (None otherwise).
    missing : files results.json lists that are not there.
    leftovers : temporary files of writes that never finished (``.<name>.tmp-*``).
    """

    directory: Path
    status: str
    phase: str | None = None
    missing: tuple[str, ...] = ()
    leftovers: tuple[str, ...] = field(default=())

    @property
    def complete(self) -> bool:
        """True when the run finished and every file it lists is there."""
        return self.status == "complete" and not self.missing

    def describe(self) -> str:
        """One plain sentence for a person."""
        d = self.directory
        if self.status == "missing":
            return f"{d}: no results.json: the run stopped before it wrote anything"
        if self.status == "unreadable":
            return f"{d}: results.json is not a readable results file"
        parts = []
        if self.status == "running":
            parts.append(f"incomplete: the run stopped during its {self.phase or 'first'} phase")
        elif self.status == "complete":
            parts.append("complete" if not self.missing else "says complete but files are missing")
        else:
            parts.append(f"{self.status} (see results.json's error and notes)")
        if self.missing:
            parts.append("missing " + ", ".join(self.missing))
        if self.leftovers:
            parts.append("half-written " + ", ".join(self.leftovers))
        return f"{d}: " + "; ".join(parts)


def listed_files(results: Mapping[str, Any]) -> Iterator[str]:
    """Every file (relative to the run directory) that ``results`` says was written."""
    files = results.get("files")
    if isinstance(files, Mapping):
        for value in files.values():
            if isinstance(value, str):
                yield value
            elif isinstance(value, list):
                yield from (v for v in value if isinstance(v, str))
    for key in ("figures",):
        yield from (v for v in results.get(key) or [] if isinstance(v, str))
    for video in results.get("videos") or []:
        if isinstance(video, Mapping) and isinstance(video.get("file"), str):
            yield video["file"]


def inspect_run(directory: str | Path) -> RunInspection:
    """Read the run directory ``directory`` and say what state it is in."""
    d = Path(directory)
    leftovers = tuple(sorted(str(p.relative_to(d)) for p in d.rglob(".*.tmp-*") if p.is_file()))
    path = d / "results.json"
    if not path.is_file():
        return RunInspection(d, "missing", leftovers=leftovers)
    try:
        results = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return RunInspection(d, "unreadable", leftovers=leftovers)
    if not isinstance(results, Mapping) or not isinstance(results.get("status"), str):
        return RunInspection(d, "unreadable", leftovers=leftovers)
    status = results["status"]
    missing = tuple(f for f in dict.fromkeys(listed_files(results)) if not (d / f).is_file())
    phase = results.get("phase") if status == "running" else None
    return RunInspection(d, status, phase, missing, leftovers)
