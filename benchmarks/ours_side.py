"""The ours side of compare_reference.py: one script through the rps shim, recorded.

Runs in its own interpreter as ``compare_reference.py --run-ours SPEC`` and writes the result
file :func:`side_results.load_side` reads.
"""

from __future__ import annotations

import json
import traceback
from pathlib import Path

import numpy as np
from side_results import load_side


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
