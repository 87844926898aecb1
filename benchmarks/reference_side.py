"""The reference side of compare_reference.py: the bootstrap the reference's Python runs.

:data:`BOOTSTRAP` is written to ``reference_bootstrap.py`` in the work directory and run there
with the reference's ``rps`` first on ``PYTHONPATH``. It is text, not code of this module: it
runs on the reference's interpreter, which has any NumPy and no robotarium_sim.
"""

from __future__ import annotations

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
