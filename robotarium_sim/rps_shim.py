"""Run a script written for the ``rps`` package on this testbed.

While :func:`rps_aliases` is active, ``import rps...`` resolves to the tree of the release the
script is written for: the classic tree (``robotarium_sim``: ``rps.robotarium``,
``rps.utilities.barrier_certificates``, ...) for the classic simulator and v1.0.0, the V2 tree
(``robotarium_sim.v2``: ``rps.robotarium``, ``rps.robotarium_abc``, ``rps.utilities.*``) for
V2.0.0; ``rps.examples`` resolves to the examples folder of the ``rps`` clone the script lies
in. :func:`run_script` also picks the release (:mod:`robotarium_sim.script_release`) and lets
the names NumPy 2 removed resolve (:mod:`robotarium_sim.legacy_numpy`). Afterwards
``sys.modules`` and numpy are as they were, so no ``rps`` package exists outside the run.
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import inspect
import pkgutil
import runpy
import sys
import types
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

from robotarium_sim.legacy_numpy import legacy_numpy_names
from robotarium_sim.script_release import RELEASES, detect_release

#: Packages whose modules a script may import under the ``rps`` name, per API generation.
ALIASED_PACKAGES = {
    "classic": ("robotarium_sim", "robotarium_sim.utilities"),
    "v2": ("robotarium_sim.v2", "robotarium_sim.v2.utilities"),
}
#: The robot model of each release, for the testbed's ``robot=``.
RELEASE_ROBOTS = {"classic": "gritsbot", "v1": "gritsbot", "v2": "gternal"}


def _tree(release: str) -> str:
    return "v2" if release == "v2" else "classic"


def _modules_of(package_name: str, prefix: str) -> dict[str, types.ModuleType]:
    """``rps.*`` name -> module, for ``package_name`` and its plain modules."""
    package = importlib.import_module(package_name)
    aliases = {"rps" + package_name[len(prefix) :]: package}
    for info in pkgutil.iter_modules(package.__path__):
        if not info.ispkg:
            module = importlib.import_module(f"{package_name}.{info.name}")
            aliases["rps" + f"{package_name}.{info.name}"[len(prefix) :]] = module
    return aliases


def _modules_to_alias(release: str = "v1") -> dict[str, types.ModuleType]:
    """``rps.*`` name -> our module, for the tree of ``release``.

    The V2 tree holds what V2 changed; a utilities module it lacks comes from the classic
    tree.
    """
    classic = {}
    for package_name in ALIASED_PACKAGES["classic"]:
        classic.update(_modules_of(package_name, "robotarium_sim"))
    if _tree(release) == "classic":
        return classic
    aliases = {}
    for package_name in ALIASED_PACKAGES["v2"]:
        aliases.update(_modules_of(package_name, "robotarium_sim.v2"))
    for name, module in classic.items():
        if name.startswith("rps.utilities."):
            aliases.setdefault(name, module)
    return aliases


def _takes(cls: type, keyword: str) -> bool:
    return keyword in inspect.signature(cls.__init__).parameters


def accepts_robot_choice() -> bool:
    """Whether the testbed's ``Robotarium`` offers a choice of robot model (``robot=``)."""
    from robotarium_sim.robotarium import Robotarium

    return _takes(Robotarium, "robot")


def _robotarium_module(release: str, **overrides: Any) -> types.ModuleType:
    """A stand-in for ``rps.robotarium`` whose ``Robotarium`` applies ``overrides``
    (``sim_in_real_time`` replaces the script's; ``backend``, ``seed``, ``robot`` apply when
    the script does not pass them) and, in the classic tree, reports as ``release``."""
    real_name = "robotarium_sim.v2.robotarium" if release == "v2" else "robotarium_sim.robotarium"
    real = importlib.import_module(real_name)
    base: type = real.Robotarium
    module = types.ModuleType("rps.robotarium", real.__doc__)
    module.__dict__.update({k: v for k, v in real.__dict__.items() if not k.startswith("__")})
    defaults = {k: overrides[k] for k in ("backend", "seed", "robot") if k in overrides}
    if "robot" in defaults and not _takes(base, "robot"):
        del defaults["robot"]  # the testbed has one robot model
    if release != "v2":
        defaults["release"] = release

    class ScriptRobotarium(base):  # type: ignore[misc, valid-type]
        __doc__ = base.__doc__

        def __init__(self, *args: Any, **kwargs: Any) -> None:
            if "sim_in_real_time" in overrides:
                if release != "v2" and len(args) >= 3:
                    args = (*args[:2], overrides["sim_in_real_time"], *args[3:])
                else:
                    kwargs["sim_in_real_time"] = overrides["sim_in_real_time"]
            for key, value in defaults.items():
                kwargs.setdefault(key, value)
            super().__init__(*args, **kwargs)

    ScriptRobotarium.__name__ = ScriptRobotarium.__qualname__ = "Robotarium"
    ScriptRobotarium.__module__ = "rps.robotarium"
    module.Robotarium = ScriptRobotarium
    return module


def examples_folder(script: str | Path) -> Path | None:
    """The ``rps/examples`` folder ``script`` lies in, if it lies in one."""
    for parent in Path(script).resolve().parents:
        if parent.name == "examples" and parent.parent.name == "rps":
            return parent
    return None


def _examples_package(folder: Path) -> types.ModuleType:
    """``rps.examples`` as a package over ``folder`` (running its ``__init__.py``, if any)."""
    init = folder / "__init__.py"
    if init.is_file():
        spec = importlib.util.spec_from_file_location(
            "rps.examples", init, submodule_search_locations=[str(folder)]
        )
        if spec is None or spec.loader is None:  # pragma: no cover - a file always has a spec
            raise ImportError(f"cannot load {init}")
        package = importlib.util.module_from_spec(spec)
        sys.modules["rps.examples"] = package
        spec.loader.exec_module(package)
        return package
    package = types.ModuleType("rps.examples")
    package.__path__ = [str(folder)]
    package.__package__ = "rps.examples"
    return package


def _is_rps(module_name: str) -> bool:
    return module_name == "rps" or module_name.startswith("rps.")


@contextlib.contextmanager
def rps_aliases(
    release: str = "v1", examples: str | Path | None = None, **robotarium_overrides: Any
) -> Iterator[None]:
    """Make ``rps`` importable as the tree of ``release`` for the duration of the block.

    Parameters
    ----------
    release : {"classic", "v1", "v2"}
        ``"v2"`` aliases the V2 tree; the others the classic tree, whose ``Robotarium``
        reports as that release.
    examples : path, optional
        Folder that ``rps.examples`` stands for.
    **robotarium_overrides
        ``backend``, ``seed``, ``sim_in_real_time``, ``robot``: see :func:`run_script`.

    Raises
    ------
    ValueError
        If ``release`` is not one of :data:`~robotarium_sim.script_release.RELEASES`.
    """
    if release not in RELEASES:
        raise ValueError(f"release must be one of {', '.join(RELEASES)}; got {release!r}")
    saved = {name: mod for name, mod in sys.modules.items() if _is_rps(name)}
    aliases = _modules_to_alias(release)
    # `import rps.robotarium as r` binds the attribute of the `rps` package, so the stand-in
    # needs a package object of its own that points at it. An empty search path keeps an
    # unknown `rps.x` an ImportError instead of a second copy of one of our modules.
    top = types.ModuleType("rps", aliases["rps"].__doc__)
    top.__dict__.update(
        {k: v for k, v in aliases["rps"].__dict__.items() if k not in ("__name__", "__spec__")}
    )
    top.__path__ = []
    top.robotarium = aliases["rps.robotarium"] = _robotarium_module(release, **robotarium_overrides)
    aliases["rps"] = top
    for name, module in aliases.items():
        # `import rps.utilities.misc as m` also reads the attribute of `rps.utilities`.
        parent, _, child = name.rpartition(".")
        if parent == "rps":
            setattr(top, child, module)
    sys.modules.update(aliases)
    try:
        if examples is not None:
            top.examples = _examples_package(Path(examples))
            sys.modules["rps.examples"] = top.examples
        yield
    finally:
        for name in [n for n in sys.modules if _is_rps(n)]:
            del sys.modules[name]
        sys.modules.update(saved)


@contextlib.contextmanager
def deferred_offscreen_draws() -> Iterator[None]:
    """Inside a script run on an off-screen matplotlib backend (Agg, pdf, ...), make
    ``canvas.draw_idle()`` a request that nothing acts on, as matplotlib allows ("request a
    redraw once control returns to the event loop": there is none, and no one sees the canvas).

    Scripts that redraw their own figures every step (V2's ekf_experiment: three figures,
    4,000 steps) then spend no time rendering pictures nobody looks at; ``savefig`` and an
    explicit ``canvas.draw()`` still render everything. On-screen backends are left alone.
    Restored afterwards.
    """
    from matplotlib.backend_bases import FigureCanvasBase

    from robotarium_sim.figure import is_interactive_backend

    if is_interactive_backend():
        yield
        return
    saved = FigureCanvasBase.__dict__["draw_idle"]
    FigureCanvasBase.draw_idle = _no_redraw  # type: ignore[method-assign]
    try:
        yield
    finally:
        FigureCanvasBase.draw_idle = saved  # type: ignore[method-assign]


def _no_redraw(self: object, *args: object, **kwargs: object) -> None:
    """``draw_idle`` off-screen: nothing to refresh (see `deferred_offscreen_draws`)."""


def run_script(
    path: str | Path,
    argv: Sequence[str] = (),
    *,
    release: str | None = None,
    on_start: Callable[[], object] | None = None,
    **robotarium_overrides: Any,
) -> str:
    """Execute an ``rps`` script as ``__main__`` with the aliases active.

    Parameters
    ----------
    path : path
        The script.
    argv : sequence of str
        Its ``sys.argv[1:]``.
    release : {"classic", "v1", "v2"}, optional
        The release whose API the script uses; ``None`` applies
        :func:`~robotarium_sim.script_release.detect_release`.
    on_start : callable, optional
        Called once the aliases are active and before the script runs, e.g.
        :meth:`robotarium_sim.script_recording.ScriptRecorder.install` to record the run.
    **robotarium_overrides
        ``sim_in_real_time`` replaces what the script passes; ``backend``, ``seed`` and
        ``robot`` apply where the script passes none (``robot`` defaults to the release's:
        GRITSbot for classic and v1, GTernal for V2, and reaches the testbed only when it
        takes ``robot=``).

    Returns
    -------
    str
        The release the script ran as.

    Raises
    ------
    FileNotFoundError
        If ``path`` is not a file.
    ValueError
        If ``release`` is not a release name.
    """
    script = Path(path)
    if not script.is_file():
        raise FileNotFoundError(f"script not found: {script}")
    if release is None:
        release = detect_release(script)[0]
    elif release not in RELEASES:
        raise ValueError(f"release must be one of {', '.join(RELEASES)}; got {release!r}")
    robotarium_overrides.setdefault("robot", RELEASE_ROBOTS[release])
    saved_argv, saved_path = sys.argv[:], sys.path[:]
    sys.argv = [str(script), *argv]
    sys.path.insert(0, str(script.resolve().parent))
    try:
        with (
            legacy_numpy_names(),
            deferred_offscreen_draws(),
            rps_aliases(release, examples_folder(script), **robotarium_overrides),
        ):
            if on_start is not None:
                on_start()
            runpy.run_path(str(script), run_name="__main__")
    finally:
        sys.argv, sys.path[:] = saved_argv, saved_path
    return release
