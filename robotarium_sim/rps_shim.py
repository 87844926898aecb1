"""Run a script written for the ``rps`` package on this testbed.

While :func:`rps_aliases` is active, ``import rps...`` resolves to the matching
``robotarium_sim`` module (``rps.robotarium``, ``rps.utilities.barrier_certificates``, ...);
afterwards ``sys.modules`` is as it was, so no ``rps`` package ever exists outside the run.
"""

from __future__ import annotations

import contextlib
import importlib
import pkgutil
import runpy
import sys
import types
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from robotarium_sim.robotarium import Robotarium

#: Modules a script may import under the ``rps`` name.
ALIASED_PACKAGES = ("robotarium_sim", "robotarium_sim.utilities")


def _modules_to_alias() -> dict[str, types.ModuleType]:
    """``rps.*`` name -> our module, for every module in :data:`ALIASED_PACKAGES`."""
    aliases: dict[str, types.ModuleType] = {}
    for package_name in ALIASED_PACKAGES:
        package = importlib.import_module(package_name)
        aliases[package_name.replace("robotarium_sim", "rps", 1)] = package
        for info in pkgutil.iter_modules(package.__path__):
            if info.ispkg:
                continue
            module = importlib.import_module(f"{package_name}.{info.name}")
            aliases[f"{package_name}.{info.name}".replace("robotarium_sim", "rps", 1)] = module
    return aliases


def _robotarium_module(**overrides: Any) -> types.ModuleType:
    """A stand-in for ``rps.robotarium`` whose ``Robotarium`` applies ``overrides``."""
    real = importlib.import_module("robotarium_sim.robotarium")
    module = types.ModuleType("rps.robotarium", real.__doc__)
    module.__dict__.update({k: v for k, v in real.__dict__.items() if not k.startswith("__")})

    class ScriptRobotarium(Robotarium):
        __doc__ = Robotarium.__doc__

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            if "sim_in_real_time" in overrides:
                if len(args) >= 3:
                    args = (*args[:2], overrides["sim_in_real_time"], *args[3:])
                else:
                    kwargs["sim_in_real_time"] = overrides["sim_in_real_time"]
            for key in ("backend", "seed"):
                if key in overrides:
                    kwargs.setdefault(key, overrides[key])
            super().__init__(*args, **kwargs)

    ScriptRobotarium.__name__ = ScriptRobotarium.__qualname__ = "Robotarium"
    module.Robotarium = ScriptRobotarium
    return module


def _is_rps(module_name: str) -> bool:
    return module_name == "rps" or module_name.startswith("rps.")


@contextlib.contextmanager
def rps_aliases(**robotarium_overrides: Any) -> Iterator[None]:
    """Make ``rps`` importable as this package for the duration of the block.

    Keyword arguments (``backend``, ``seed``, ``sim_in_real_time``) override what the script
    passes to ``Robotarium``.
    """
    saved = {name: mod for name, mod in sys.modules.items() if _is_rps(name)}
    aliases = _modules_to_alias()
    # `import rps.robotarium as r` binds the attribute of the `rps` package, so the stand-in
    # needs a package object of its own that points at it.
    top = types.ModuleType("rps", aliases["rps"].__doc__)
    top.__dict__.update({k: v for k, v in aliases["rps"].__dict__.items() if k != "__name__"})
    top.robotarium = aliases["rps.robotarium"] = _robotarium_module(**robotarium_overrides)
    aliases["rps"] = top
    sys.modules.update(aliases)
    try:
        yield
    finally:
        for name in [n for n in sys.modules if _is_rps(n)]:
            del sys.modules[name]
        sys.modules.update(saved)


def run_script(
    path: str | Path,
    argv: Sequence[str] = (),
    *,
    on_start: Callable[[], object] | None = None,
    **robotarium_overrides: Any,
) -> None:
    """Execute an ``rps`` script as ``__main__`` with the aliases active.

    ``on_start``, if given, is called once the aliases are active and before the script runs,
    e.g. :meth:`robotarium_sim.script_recording.ScriptRecorder.install` to record the run.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    """
    script = Path(path)
    if not script.is_file():
        raise FileNotFoundError(f"script not found: {script}")
    saved_argv, saved_path = sys.argv[:], sys.path[:]
    sys.argv = [str(script), *argv]
    sys.path.insert(0, str(script.resolve().parent))
    try:
        with rps_aliases(**robotarium_overrides):
            if on_start is not None:
                on_start()
            runpy.run_path(str(script), run_name="__main__")
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
