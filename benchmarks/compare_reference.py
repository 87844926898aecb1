"""Run Robotarium scripts on the reference simulator and on ours from the same start; compare.

The reference (robotarium/robotarium_python_simulator, not a dependency) runs in a subprocess
with its own Python: a bootstrap this tool writes puts the reference's ``rps`` first on
``PYTHONPATH``, selects matplotlib's Agg backend (no rendering each step), seeds ``random`` and
``np.random``, forces ``sim_in_real_time=False`` and records, without editing the reference,

* the poses the script starts from (V2: after the reference's initialization phase, whose
  steps are counted apart), the poses after every later step and the steps until the script
  ends, or ``--max-steps`` ("did not end");
* the reference's own error counts (collisions / too close, boundary, actuator);
* what the script drew from ``rps.utilities.misc.generate_*`` (random goals, starts).

Then the script runs on ours, also in a subprocess, with ``robotarium-sim script`` semantics
(the rps shim) on each ``--backend``: the reference's start is injected when the script passes
no ``initial_conditions``, its draws are replayed (same name and shape, in call order), and the
same things are recorded (:mod:`robotarium_sim.script_recording`). Each script runs in a scratch
copy of its folder, so files it writes stay out of the reference tree.

Collisions are counted on both trajectories by the reference release's own rule: the points
``offset`` ahead of two robots no farther apart than ``diameter`` (V2, v1.0.0: 0.025 m,
0.135 m; classic: the centres, 0.11 m), once per pair and step, on the poses each ``step()``
starts from, as the reference checks them. The verdict says whether both runs agree on
"collided at least once".

    python benchmarks/compare_reference.py --reference /tmp/ref/5f4b290 \\
        /tmp/ref/5f4b290/rps/examples/go_to_point/si_go_to_point.py
    ROBOTARIUM_REFERENCE_PYTHON=path/to/reference-venv/bin/python \\
        python benchmarks/compare_reference.py --all /tmp/ref/b23069e --backend pybullet kinematic

Exit status 0 whatever the rows say (it is a benchmark); 2 on misuse (no reference package, a
missing script or interpreter).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from robotarium_sim.backends import BACKENDS

REPO = Path(__file__).resolve().parents[1]
#: Releases by the commit their tree was unpacked from (``/tmp/ref/<commit>``).
KNOWN_COMMITS = {"5f4b290": "classic", "8f00bdc": "v1.0.0", "b23069e": "V2.0.0"}
#: The shim's names of the releases (``run_script`` returns the one it ran a script as).
SHIM_RELEASES = {"classic": "classic", "v1.0.0": "v1", "V2.0.0": "v2"}
#: Collision rule ``(offset, diameter)`` when the reference could not report its own.
FALLBACK_RULES = {"classic": (0.0, 0.11), "v1.0.0": (0.025, 0.135), "V2.0.0": (0.025, 0.135)}

# The reference side: a standalone script for the reference's interpreter (any NumPy, no
# robotarium_sim). argv[1] is a JSON spec: script, argv, seed, max_steps, out.
BOOTSTRAP = r'''
"""Runs one rps script on the reference simulator and records it (see compare_reference.py)."""
import json
import os
import random
import runpy
import sys
import traceback

import numpy as np
import matplotlib

matplotlib.use("Agg")
import matplotlib.backend_bases

# Headless and fast: artists stay current, nothing is rendered at each step.
matplotlib.backend_bases.FigureCanvasBase.draw_idle = lambda self, *args, **kwargs: None

with open(sys.argv[1]) as handle:
    spec = json.load(handle)
random.seed(spec["seed"])
np.random.seed(spec["seed"])


class StepLimit(BaseException):
    pass


state = {"constructing": 0, "robot": None, "initial": None, "poses": [], "init_steps": 0,
         "robotariums": 0, "draws": []}


def poses_of(robot):
    poses = getattr(robot, "poses", None)
    if not isinstance(poses, np.ndarray):
        poses = robot._poses
    return np.array(poses, dtype=float)


import rps.utilities.misc as misc


def recording(name, function):
    def wrapper(*args, **kwargs):
        value = function(*args, **kwargs)
        # Draws made inside the Robotarium constructor are its own, not the script's.
        if not state["constructing"] and isinstance(value, np.ndarray):
            state["draws"].append((name, np.array(value, dtype=float)))
        return value
    wrapper.__name__ = name
    wrapper.__doc__ = function.__doc__
    return wrapper


for name in [n for n in dir(misc) if n.startswith("generate_")]:
    if callable(getattr(misc, name)):
        setattr(misc, name, recording(name, getattr(misc, name)))

import rps.robotarium as robotarium_module

Base = robotarium_module.Robotarium


class Robotarium(Base):
    __doc__ = Base.__doc__

    def __init__(self, *args, **kwargs):
        if len(args) > 2:
            args = list(args)
            args[2] = False
        else:
            kwargs["sim_in_real_time"] = False
        state["robotariums"] += 1
        state["constructing"] += 1
        try:
            Base.__init__(self, *args, **kwargs)
        finally:
            state["constructing"] -= 1
        if state["robot"] is None:
            state["robot"] = self
            state["initial"] = poses_of(self)

    def step(self, *args, **kwargs):
        result = Base.step(self, *args, **kwargs)
        if state["robot"] is None:
            state["init_steps"] += 1
        elif self is state["robot"]:
            state["poses"].append(poses_of(self))
            if len(state["poses"]) >= spec["max_steps"]:
                raise StepLimit()
        return result


Robotarium.__name__ = Robotarium.__qualname__ = "Robotarium"
robotarium_module.Robotarium = Robotarium

script = spec["script"]
sys.argv = [script] + list(spec["argv"])
sys.path.insert(0, os.path.dirname(os.path.abspath(script)))
ended, error = False, ""
try:
    runpy.run_path(script, run_name="__main__")
    ended = True
except StepLimit:
    pass
except SystemExit as exit_:
    ended = exit_.code in (None, 0)
    error = "" if ended else "SystemExit: %s" % exit_.code
except BaseException as exc:
    error = (traceback.format_exception_only(type(exc), exc)[-1].strip().splitlines() or [""])[0]
    traceback.print_exc()


def plain(value):
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (np.integer, np.floating)):
        return value.item()
    if isinstance(value, (int, float, str, bool)) or value is None:
        return value
    return str(value)


robot = state["robot"]
rule = None
if robot is not None:
    offset = getattr(robot, "COLLISION_OFFSET", getattr(robot, "collision_offset", None))
    diameter = getattr(robot, "COLLISION_DIAMETER", getattr(robot, "collision_diameter", None))
    if offset is None or diameter is None:
        # The classic check: centres within one robot diameter.
        offset, diameter = 0.0, getattr(robot, "robot_diameter", 0.11)
    rule = [float(offset), float(diameter)]
meta = {
    "ended": ended,
    "error": error,
    "init_steps": state["init_steps"],
    "robotariums": state["robotariums"],
    "rule": rule,
    "reference_errors": plain(getattr(robot, "_errors", {}) or {}),
    "draw_names": [name for name, _ in state["draws"]],
    "numpy": np.__version__,
}
if state["initial"] is None:
    trajectory = np.zeros((0, 3, 0))
else:
    trajectory = np.stack([state["initial"]] + state["poses"])
arrays = {"draw_%d" % i: value for i, (_, value) in enumerate(state["draws"])}
np.savez(spec["out"], trajectory=trajectory, meta=np.array(json.dumps(meta)), **arrays)
'''


@dataclass
class SideResult:
    """One simulator's run of one script.

    Attributes
    ----------
    trajectory : numpy.ndarray, shape (steps + 1, 3, N)
        The start, then the poses after each script step; ``(0, 3, 0)`` if no Robotarium.
    ended : bool
        The script returned (not stopped by the step cap, not failed).
    error : str
        The last line of the failure, ``""`` if none.
    init_steps : int
        Steps taken by the constructor (an initialization phase).
    own : dict of str to int or None
        The simulator's own counts: ``collisions``, ``boundary``, ``actuator``.
    seconds : float
        Wall time of the subprocess.
    """

    trajectory: np.ndarray
    ended: bool
    error: str
    init_steps: int = 0
    own: dict[str, int | None] = field(default_factory=dict)
    rule: tuple[float, float] | None = None
    draws: list[tuple[str, np.ndarray]] = field(default_factory=list)
    replay_mismatches: list[str] = field(default_factory=list)
    seconds: float = 0.0
    numpy: str = ""
    release: str | None = None

    @property
    def steps(self) -> int:
        """Script steps recorded."""
        return max(self.trajectory.shape[0] - 1, 0)

    @property
    def started(self) -> bool:
        """A Robotarium existed, so there are poses to compare."""
        return self.trajectory.shape[0] > 0


@dataclass
class Row:
    """One line of the table: a script on the reference and on one of our backends."""

    script: str
    release: str
    backend: str
    steps: tuple[int | None, int | None]
    init_steps: tuple[int, int]
    ended: tuple[str, str]
    collisions: tuple[int | None, int | None]
    closest: tuple[float, float]
    start_error: float
    final_position_error: float
    final_heading_error: float
    own_reference: dict[str, int | None]
    own_ours: dict[str, int | None]
    seconds: tuple[float, float]
    verdict: str
    numpy: tuple[str, str] = ("", "")

    def to_dict(self) -> dict[str, Any]:
        """Plain-JSON form (NaN becomes None)."""
        return _json_safe(asdict(self))


# -- metrics ----------------------------------------------------------------------------------


def collision_count(trajectory: np.ndarray, offset: float, diameter: float) -> int:
    """(pair, step) events by a reference's rule, on the poses each step starts from.

    Parameters
    ----------
    trajectory : numpy.ndarray, shape (steps + 1, 3, N)
    offset, diameter : float
        Check points ``offset`` metres ahead of each centre collide when at most ``diameter``
        apart (the reference's ``<=``).

    Returns
    -------
    int
        Summed over the first ``steps`` poses (the last pose starts no step).
    """
    checked = trajectory[:-1]
    if checked.shape[0] == 0 or checked.shape[2] < 2:
        return 0
    points = checked[:, :2, :] + offset * np.stack(
        (np.cos(checked[:, 2]), np.sin(checked[:, 2])), 1
    )
    distance = _pair_distances(points)
    return int(np.count_nonzero(distance <= diameter))


def closest_distance(trajectory: np.ndarray) -> float:
    """Smallest centre-to-centre distance over every pose of ``trajectory`` ``(S, 3, N)``.

    NaN with fewer than two robots or no poses.
    """
    if trajectory.shape[0] == 0 or trajectory.shape[2] < 2:
        return math.nan
    return float(_pair_distances(trajectory[:, :2, :]).min())


def pose_error(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Largest position error (m) and heading error (rad, wrapped) between poses ``(3, N)``.

    NaN, NaN when the shapes differ.
    """
    if a.shape != b.shape or a.size == 0:
        return math.nan, math.nan
    position = float(np.linalg.norm(a[:2] - b[:2], axis=0).max())
    heading = float(np.abs(np.angle(np.exp(1j * (a[2] - b[2])))).max())
    return position, heading


def _pair_distances(points: np.ndarray) -> np.ndarray:
    """Distances ``(S, P)`` of every pair ``i < j`` from points ``(S, 2, N)``."""
    i, j = np.triu_indices(points.shape[2], k=1)
    return np.linalg.norm(points[:, :, i] - points[:, :, j], axis=1)


def reference_counts(errors: dict[str, Any]) -> dict[str, int | None]:
    """The counts a reference prints, from its ``_errors`` dict (any of the three releases).

    v1.0.0 keeps per-robot tallies and prints the largest; classic and V2 keep totals.
    """

    def count(*keys: str) -> int:
        for key in keys:
            value = errors.get(key)
            if isinstance(value, dict):
                return int(max(value.values(), default=0))
            if isinstance(value, (int, float)):
                return int(value)
        return 0

    return {
        "collisions": count("collision", "robots_too_close"),
        "boundary": count("boundary", "robots_outside_boundaries"),
        "actuator": count("actuator", "exceeded_actuator_limits"),
    }


def compare(
    script: str, release: str, backend: str, reference: SideResult, ours: SideResult
) -> Row:
    """The table row for one script: steps, collisions by the reference's rule, pose errors."""
    offset, diameter = reference.rule or FALLBACK_RULES.get(release, FALLBACK_RULES["V2.0.0"])
    both = reference.started and ours.started
    start = pose_error(reference.trajectory[0], ours.trajectory[0]) if both else (math.nan,) * 2
    # Where a run stopped on an error is no end to compare with.
    finished = both and not (reference.error or ours.error)
    final = (
        pose_error(reference.trajectory[-1], ours.trajectory[-1]) if finished else (math.nan,) * 2
    )
    collisions = (
        collision_count(reference.trajectory, offset, diameter) if reference.started else None,
        collision_count(ours.trajectory, offset, diameter) if ours.started else None,
    )
    return Row(
        script=script,
        release=release,
        backend=backend,
        steps=(
            reference.steps if reference.started else None,
            ours.steps if ours.started else None,
        ),
        init_steps=(reference.init_steps, ours.init_steps),
        ended=(_ended_word(reference), _ended_word(ours)),
        collisions=collisions,
        closest=(closest_distance(reference.trajectory), closest_distance(ours.trajectory)),
        start_error=start[0],
        final_position_error=final[0],
        final_heading_error=final[1],
        own_reference=reference.own,
        own_ours=ours.own,
        seconds=(reference.seconds, ours.seconds),
        verdict=_verdict(reference, ours, collisions, release),
        numpy=(reference.numpy, ours.numpy),
    )


def _ended_word(side: SideResult) -> str:
    if side.error:
        return "error"
    return "yes" if side.ended else "no"


def _verdict(
    reference: SideResult,
    ours: SideResult,
    collisions: tuple[int | None, int | None],
    release: str = "",
) -> str:
    notes = []
    if ours.release and SHIM_RELEASES.get(release, ours.release) != ours.release:
        notes.append(f"ours ran it as {ours.release}")
    if reference.error:
        notes.append(f"ref: {reference.error}")
    if ours.error:
        notes.append(f"ours: {ours.error}")
    if ours.replay_mismatches:
        notes.append("unreplayed draws: " + ", ".join(ours.replay_mismatches[:3]))
    if collisions[0] is None or collisions[1] is None or reference.error or ours.error:
        return "; ".join(notes) or "no comparison"
    same = (collisions[0] > 0) == (collisions[1] > 0)
    word = "same" if same else "DIFFERENT"
    if not (reference.ended and ours.ended):
        word += " (step cap)"
    return "; ".join([word, *notes])


# -- running ----------------------------------------------------------------------------------


def detect_release(reference: Path) -> str:
    """``classic``, ``v1.0.0`` or ``V2.0.0`` for a reference tree (its folder name or files)."""
    for commit, release in KNOWN_COMMITS.items():
        if reference.name.startswith(commit):
            return release
    abc = reference / "rps" / "robotarium_abc.py"
    text = abc.read_text(errors="replace") if abc.is_file() else ""
    if "class ARobotarium" in text:
        return "V2.0.0"
    if "collision_offset" in text:
        return "v1.0.0"
    return "classic"


def find_examples(tree: Path) -> list[Path]:
    """Scripts under ``tree/rps/examples`` that create a Robotarium, sorted."""
    examples = tree / "rps" / "examples"
    return sorted(
        path
        for path in examples.rglob("*.py")
        if path.name != "__init__.py" and "Robotarium(" in path.read_text(errors="replace")
    )


def script_label(script: Path, reference: Path) -> str:
    """The script's path under ``rps/examples`` when it lies there, else its file name."""
    try:
        return str(script.resolve().relative_to((reference / "rps" / "examples").resolve()))
    except ValueError:
        return script.name


def scratch_copy(script: Path, where: Path) -> Path:
    """Copy ``script`` with what it may need into ``where``; the copy's path.

    A script inside an ``rps`` tree (``…/rps/examples/…``) gets a copy of that whole ``rps``
    tree (about 2 MB), at the same place in it: its sibling modules, data files and
    ``rps.examples`` imports are there, and a shim that tells the release by the tree the
    script sits in still sees it. Any other script gets the files of its own folder (not its
    subfolders: a script in a large folder must not copy all of it). Either way the files a
    script writes land in the copy, never in the reference tree.
    """
    resolved = script.resolve()
    tree = next(
        (
            parent
            for parent in resolved.parents
            if parent.name == "rps" and (parent / "robotarium.py").is_file()
        ),
        None,
    )
    if tree is not None:
        shutil.copytree(tree, where / "rps", ignore=shutil.ignore_patterns("__pycache__"))
        return where / "rps" / resolved.relative_to(tree)
    target = where / script.parent.name
    target.mkdir(parents=True)
    for path in script.parent.iterdir():
        if path.is_file():
            shutil.copy2(path, target / path.name)
    return target / script.name


def _run_side(
    command: list[str], spec: dict[str, Any], workdir: Path, env: dict[str, str], timeout: float
) -> SideResult:
    """Run one side's subprocess on ``spec`` and read the result file it writes."""
    spec_path = workdir / "spec.json"
    spec_path.write_text(json.dumps(spec))
    log = workdir / "log.txt"
    start = time.perf_counter()
    with log.open("w") as out:
        process = subprocess.Popen(
            [*command, str(spec_path)],
            cwd=Path(spec["script"]).parent,
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
        )  # in our process group: Ctrl-C stops it with us
        try:
            code = process.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            process.kill()
            process.wait()
            return _failed(f"timeout after {timeout:g} s", time.perf_counter() - start)
    seconds = time.perf_counter() - start
    out_path = Path(spec["out"])
    if not out_path.is_file():
        lines = [line for line in log.read_text(errors="replace").splitlines() if line.strip()]
        last = lines[-1].strip() if lines else "no output"
        return _failed(f"exit {code}: {last}", seconds)
    return load_side(out_path, seconds)


def _failed(message: str, seconds: float) -> SideResult:
    return SideResult(np.zeros((0, 3, 0)), ended=False, error=message, seconds=seconds)


def load_side(path: Path, seconds: float = 0.0) -> SideResult:
    """Read a result file written by the bootstrap or by :func:`run_ours`."""
    with np.load(path) as data:
        meta = json.loads(str(data["meta"]))
        trajectory = np.array(data["trajectory"], dtype=float)
        draws = [(name, np.array(data[f"draw_{i}"])) for i, name in enumerate(meta["draw_names"])]
    own = meta.get("own")
    if own is None:
        own = reference_counts(meta.get("reference_errors", {}))
    rule = meta.get("rule")
    return SideResult(
        trajectory=trajectory,
        ended=bool(meta["ended"]),
        error=str(meta["error"]),
        init_steps=int(meta.get("init_steps", 0)),
        own=own,
        rule=None if rule is None else (float(rule[0]), float(rule[1])),
        draws=draws,
        replay_mismatches=list(meta.get("replay_mismatches", [])),
        seconds=seconds,
        numpy=str(meta.get("numpy", "")),
        release=meta.get("release"),
    )


@dataclass
class Settings:
    """What every comparison of one invocation shares."""

    reference: Path
    reference_python: str
    ours_python: str
    release: str
    backends: Sequence[str]
    seed: int
    max_steps: int
    timeout: float
    workdir: Path
    argv: Sequence[str] = ()


def compare_script(script: Path, settings: Settings, index: int) -> list[Row]:
    """Run ``script`` on the reference, then on each backend of ours; one row per backend."""
    label = script_label(script, settings.reference)
    base = settings.workdir / f"{index:03d}_{script.stem}"
    shutil.rmtree(base, ignore_errors=True)  # a --keep directory from an earlier run
    env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(settings.reference.resolve()))
    ref_dir = base / "reference"
    ref_dir.mkdir(parents=True)
    bootstrap = settings.workdir / "reference_bootstrap.py"
    reference = _run_side(
        [settings.reference_python, str(bootstrap)],
        {
            "script": str(scratch_copy(script, ref_dir)),
            "argv": list(settings.argv),
            "seed": settings.seed,
            "max_steps": settings.max_steps,
            "out": str(ref_dir / "result.npz"),
        },
        ref_dir,
        env,
        settings.timeout,
    )
    # Ours from this checkout, installed or not; never the reference's rps.
    ours_env = dict(os.environ, MPLBACKEND="Agg", PYTHONPATH=str(REPO))
    rows = []
    for backend in settings.backends:
        ours_dir = base / f"ours_{backend}"
        ours_dir.mkdir()
        reference_file = ref_dir / "result.npz"
        ours = _run_side(
            [settings.ours_python, str(Path(__file__).resolve()), "--run-ours"],
            {
                "script": str(scratch_copy(script, ours_dir)),
                "argv": list(settings.argv),
                "seed": settings.seed,
                "max_steps": settings.max_steps,
                "backend": backend,
                "reference_result": str(reference_file) if reference.started else None,
                "out": str(ours_dir / "result.npz"),
            },
            ours_dir,
            ours_env,
            settings.timeout,
        )
        rows.append(compare(label, settings.release, backend, reference, ours))
    return rows


def run_ours(spec_path: Path) -> int:
    """The ours side (``--run-ours SPEC``): the script through the rps shim, recorded."""
    import random

    from robotarium_sim.rps_shim import run_script
    from robotarium_sim.script_recording import ScriptRecorder, StepLimitReached

    spec = json.loads(spec_path.read_text())
    # Scripts that call np.random or random themselves get the stream the reference's got.
    random.seed(spec["seed"])
    np.random.seed(spec["seed"])  # noqa: NPY002 - the scripts' global stream, not ours
    initial, draws = None, []
    if spec.get("reference_result"):
        reference = load_side(Path(spec["reference_result"]))
        initial, draws = reference.trajectory[0], reference.draws
    recorder = ScriptRecorder(initial_conditions=initial, draws=draws, max_steps=spec["max_steps"])
    ended, error, ran_as = False, "", None
    try:
        ran_as = run_script(
            spec["script"],
            spec["argv"],
            on_start=recorder.install,
            backend=spec["backend"],
            # No seed of ours: every draw then comes from np.random's global state, seeded
            # above as the reference's is, in the reference's order (V2's initialization
            # waypoints among them).
            seed=None,
            sim_in_real_time=False,
        )
        ended = True
    except StepLimitReached:
        pass
    except SystemExit as exit_:
        ended = exit_.code in (None, 0)
        error = "" if ended else f"SystemExit: {exit_.code}"
    except BaseException as exc:  # the script's failure is the result, whatever it is
        error = _last_line(exc)
        traceback.print_exc()
    safety = recorder.safety()
    own = (
        {
            "collisions": safety.get("collisions"),
            "boundary": safety.get("boundary_violations"),
            "actuator": safety.get("actuator_violations"),
        }
        if safety
        else {"collisions": None, "boundary": None, "actuator": None}
    )
    meta = {
        "ended": ended,
        "error": error,
        "init_steps": recorder.initialization_steps,
        "robotariums": recorder.robotariums,
        "rule": None,
        "own": own,
        "draw_names": [],
        "release": ran_as if isinstance(ran_as, str) else None,
        "replayed": recorder.replayed,
        "replay_mismatches": recorder.replay_mismatches,
        "numpy": np.__version__,
    }
    np.savez(spec["out"], trajectory=recorder.trajectory, meta=np.array(json.dumps(meta)))
    return 0


def _last_line(exc: BaseException) -> str:
    """``Type: message`` as a traceback ends, its first line if the message has several."""
    text = traceback.format_exception_only(type(exc), exc)[-1].strip()
    return (text.splitlines() or [""])[0]


# -- the table --------------------------------------------------------------------------------


def format_table(rows: Sequence[Row]) -> str:
    """The rows as a markdown table."""
    header = [
        "script",
        "release",
        "backend",
        "steps ref/ours",
        "ended ref/ours",
        "collisions ref/ours",
        "closest m ref/ours",
        "start Δ m",
        "final Δ m",
        "final Δθ rad",
        "own c/b/a ref; ours",
        "verdict",
    ]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for row in rows:
        steps = f"{_int(row.steps[0])}/{_int(row.steps[1])}"
        if any(row.init_steps):
            steps += f" (init {row.init_steps[0]}/{row.init_steps[1]})"
        cells = [
            row.script,
            row.release,
            row.backend,
            steps,
            f"{row.ended[0]}/{row.ended[1]}",
            f"{_int(row.collisions[0])}/{_int(row.collisions[1])}",
            f"{_num(row.closest[0])}/{_num(row.closest[1])}",
            _num(row.start_error),
            _num(row.final_position_error),
            _num(row.final_heading_error),
            f"{_counts(row.own_reference)}; {_counts(row.own_ours)}",
            row.verdict.replace("|", "/"),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def _int(value: int | None) -> str:
    return "-" if value is None else str(value)


def _num(value: float) -> str:
    return "-" if value is None or math.isnan(value) else f"{value:.3f}"


def _counts(own: dict[str, int | None]) -> str:
    if not own or all(v is None for v in own.values()):
        return "-"
    return "/".join(_int(own.get(key)) for key in ("collisions", "boundary", "actuator"))


def _json_safe(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


# -- command line -----------------------------------------------------------------------------


def build_parser() -> argparse.ArgumentParser:
    """The command line."""
    parser = argparse.ArgumentParser(
        description="Run rps scripts on the reference simulator and on ours from the same "
        "start; print steps, collisions and final pose differences.",
    )
    parser.add_argument("scripts", nargs="*", type=Path, help="scripts to compare")
    parser.add_argument(
        "--all",
        type=Path,
        metavar="DIR",
        help="compare every example under DIR/rps/examples (DIR is the reference by default)",
    )
    parser.add_argument(
        "--reference", type=Path, metavar="PATH", help="directory holding the reference's rps"
    )
    parser.add_argument(
        "--reference-python",
        default=os.environ.get("ROBOTARIUM_REFERENCE_PYTHON", sys.executable),
        help="interpreter with the reference's needs, e.g. numpy<2, cvxopt, matplotlib, scipy "
        "(default: $ROBOTARIUM_REFERENCE_PYTHON, else this interpreter)",
    )
    parser.add_argument(
        "--ours-python",
        default=sys.executable,
        help="interpreter that runs ours, with robotarium-sim's dependencies (default: this "
        "one), e.g. one with numpy<2 to compare the classic examples on NumPy 1",
    )
    parser.add_argument(
        "--backend",
        nargs="+",
        default=["pybullet"],
        choices=list(BACKENDS),
        help="our backends to run (default: pybullet)",
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of random and np.random")
    parser.add_argument(
        "--max-steps", type=int, default=10000, help="stop a script after this many steps"
    )
    parser.add_argument(
        "--timeout", type=float, default=900.0, help="seconds per script and simulator"
    )
    parser.add_argument("--jobs", type=int, default=1, help="scripts compared at once")
    parser.add_argument("--json", type=Path, help="also write the rows here as JSON")
    parser.add_argument(
        "--keep", type=Path, help="keep logs, results and scratch copies in this directory"
    )
    parser.add_argument("--run-ours", type=Path, help=argparse.SUPPRESS)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point; 0 whatever the comparisons say, 2 on misuse."""
    args = build_parser().parse_args(argv)
    if args.run_ours is not None:
        return run_ours(args.run_ours)
    reference = args.reference or args.all
    if reference is None:
        print("compare_reference: give --reference PATH or --all DIR", file=sys.stderr)
        return 2
    if not (reference / "rps" / "robotarium.py").is_file():
        print(f"compare_reference: no rps package in {reference}", file=sys.stderr)
        return 2
    for option, python in (
        ("--reference-python", args.reference_python),
        ("--ours-python", args.ours_python),
    ):
        if shutil.which(python) is None:
            print(f"compare_reference: {option} not found: {python}", file=sys.stderr)
            return 2
    scripts = [Path(s) for s in args.scripts] + (find_examples(args.all) if args.all else [])
    missing = [str(s) for s in scripts if not s.is_file()]
    if missing or not scripts:
        what = f"scripts not found: {', '.join(missing)}" if missing else "no scripts given"
        print(f"compare_reference: {what}", file=sys.stderr)
        return 2
    if args.max_steps < 1 or args.jobs < 1 or args.timeout <= 0:
        print(
            "compare_reference: --max-steps, --jobs and --timeout must be positive", file=sys.stderr
        )
        return 2

    with tempfile.TemporaryDirectory(prefix="compare_reference_") as temporary:
        workdir = args.keep or Path(temporary)
        workdir.mkdir(parents=True, exist_ok=True)
        (workdir / "reference_bootstrap.py").write_text(BOOTSTRAP)
        settings = Settings(
            reference=reference,
            reference_python=args.reference_python,
            ours_python=args.ours_python,
            release=detect_release(reference),
            backends=args.backend,
            seed=args.seed,
            max_steps=args.max_steps,
            timeout=args.timeout,
            workdir=workdir,
        )

        def one(item: tuple[int, Path]) -> list[Row]:
            index, script = item
            rows = compare_script(script, settings, index)
            for row in rows:
                print(
                    f"[{index + 1}/{len(scripts)}] {row.script} ({row.backend}): "
                    f"{row.seconds[0]:.1f} s ref, {row.seconds[1]:.1f} s ours; {row.verdict}",
                    file=sys.stderr,
                    flush=True,
                )
            return rows

        with ThreadPoolExecutor(max_workers=args.jobs) as pool:
            rows = [row for rows in pool.map(one, enumerate(scripts)) for row in rows]
    versions = sorted({f"NumPy {row.numpy[0] or '?'} / {row.numpy[1] or '?'}" for row in rows})
    print(
        f"reference {reference} ({settings.release}) against ours; seed {args.seed}, "
        f"at most {args.max_steps} steps; ref / ours on {', '.join(versions)}\n"
    )
    print(format_table(rows))
    if args.json is not None:
        args.json.write_text(json.dumps([row.to_dict() for row in rows], indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
