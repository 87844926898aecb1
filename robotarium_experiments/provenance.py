"""What a run came from: versions, the git revision, the seed, and where the time went."""

from __future__ import annotations

import contextlib
import os
import platform
import subprocess
import sys
import time
from collections.abc import Iterator, Mapping, Sequence
from datetime import datetime, timezone
from importlib import metadata
from pathlib import Path
from typing import Any

#: Distributions whose versions a run records.
PACKAGES: tuple[str, ...] = (
    "robotarium-sim",
    "numpy",
    "scipy",
    "pybullet",
    "qpsolvers",
    "osqp",
    "matplotlib",
    "pydantic",
    "pyyaml",
    "imageio",
    "imageio-ffmpeg",
    "PyOpenGL",
)

#: The checkout this package was imported from (a git work tree in development).
SOURCE_ROOT = Path(__file__).resolve().parents[1]


def package_versions(names: Sequence[str] = PACKAGES) -> dict[str, str | None]:
    """Installed version of each distribution (None if it is not installed)."""
    out: dict[str, str | None] = {}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_revision(root: str | Path = SOURCE_ROOT) -> dict[str, Any] | None:
    """``{"revision": sha, "dirty": bool}`` if ``root`` is a git checkout, else None.

    Read-only: ``--no-optional-locks`` keeps ``git status`` from refreshing the index.
    """
    root = Path(root)
    if not (root / ".git").exists():
        return None
    base = ["git", "--no-optional-locks", "-C", str(root)]
    try:
        rev = subprocess.run(
            [*base, "rev-parse", "HEAD"], capture_output=True, text=True, timeout=10, check=True
        ).stdout.strip()
        status = subprocess.run(
            [*base, "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None
    return {"revision": rev, "dirty": bool(status.strip())}


class PhaseTimer:
    """Wall time per named phase, seconds (a phase entered twice accumulates)."""

    def __init__(self) -> None:
        self.phases: dict[str, float] = {}
        self._start = time.perf_counter()

    @contextlib.contextmanager
    def phase(self, name: str) -> Iterator[None]:
        start = time.perf_counter()
        try:
            yield
        finally:
            self.phases[name] = self.phases.get(name, 0.0) + time.perf_counter() - start

    @property
    def total(self) -> float:
        """Seconds since the timer was made."""
        return time.perf_counter() - self._start


def now_iso() -> str:
    """The current UTC time, ISO 8601 to the second."""
    return datetime.now(timezone.utc).replace(microsecond=0).isoformat()


def provenance(
    *,
    seed: int,
    scenario_name: str,
    scenario_file: str | Path | None,
    overrides: Sequence[str],
    started: str,
    phases: Mapping[str, float],
    total: float,
    status: str,
    argv: Sequence[str] | None = None,
    rendering: Mapping[str, Mapping[str, Any]] | None = None,
) -> dict[str, Any]:
    """The provenance.json record; ``rendering`` maps each video file to what drew it
    (``renderer``, and ``gl``: the OpenGL vendor, renderer and version strings, or null)."""
    return {
        "scenario": scenario_name,
        "scenario_file": None if scenario_file is None else str(Path(scenario_file).resolve()),
        "overrides": list(overrides),
        "seed": seed,
        "command": list(sys.argv if argv is None else argv),
        "status": status,
        "started": started,
        "finished": now_iso() if status != "running" else None,
        "python": sys.version.split()[0],
        "implementation": platform.python_implementation(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count(),
        "packages": package_versions(),
        "git": git_revision(),
        "rendering": {name: dict(entry) for name, entry in (rendering or {}).items()},
        "phases_s": dict(phases),
        "total_s": total,
    }
