"""Recording what an ``rps`` script does on this testbed, for comparisons with other simulators.

:func:`robotarium_sim.rps_shim.run_script` calls its ``on_start`` callable once the ``rps``
aliases are active and before the script's first line; :meth:`ScriptRecorder.install` is such
a callable. For that run only (nothing outside ``sys.modules["rps..."]`` changes) it puts in
place a stand-in ``rps.robotarium`` whose ``Robotarium``

* injects the recorder's ``initial_conditions`` when the script passes none;
* records the poses the script starts from, i.e. after everything the constructor does
  (an initialization phase that drives robots onto their starts included: those steps are
  counted apart, in :attr:`ScriptRecorder.initialization_steps`), and the poses after every
  later ``step()``;
* raises :class:`StepLimitReached` after ``max_steps`` such steps,

and a stand-in ``rps.utilities.misc`` whose ``generate_*`` functions return, in call order, the
draws recorded from another simulator's run of the same script (``draws``) when the function
name and the array shape match, so the script gets the same random goals here as there.

Example
-------
>>> recorder = ScriptRecorder(max_steps=500)                     # doctest: +SKIP
>>> run_script("go_to_point.py", on_start=recorder.install,      # doctest: +SKIP
...            backend="kinematic", sim_in_real_time=False)
>>> recorder.steps, recorder.trajectory.shape                    # doctest: +SKIP
(372, (373, 3, 5))
"""

from __future__ import annotations

import functools
import importlib
import numbers
import sys
import types
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

#: Functions of ``rps.utilities.misc`` whose results are replayed: the random generators.
REPLAYED_PREFIX = "generate_"


class StepLimitReached(BaseException):
    """Raised from ``step()`` once the recorder's ``max_steps`` script steps have run.

    Derives from :class:`BaseException`, like :class:`KeyboardInterrupt`, so that a script's
    own ``except Exception`` cannot swallow it and keep looping.
    """


class ScriptRecorder:
    """Records one ``rps`` script run; hand :meth:`install` to ``run_script(on_start=...)``.

    One recorder per run: its results and its place in ``draws`` carry over otherwise.

    Parameters
    ----------
    initial_conditions : numpy.ndarray, shape (3, N), optional
        Poses given to ``Robotarium`` when the script passes no ``initial_conditions``.
    draws : sequence of (str, numpy.ndarray), optional
        Results of ``rps.utilities.misc.generate_*`` calls made by the script on another
        simulator, in call order; each call here returns the next one when name and shape
        match (otherwise our own draw, noted in :attr:`replay_mismatches`).
    max_steps : int, optional
        Stop the script with :class:`StepLimitReached` after this many steps.

    Attributes
    ----------
    initial_poses : numpy.ndarray, shape (3, N), or None
        Poses when the constructor returned (None until a ``Robotarium`` exists).
    initialization_steps : int
        Steps the constructor took itself (an initialization phase).
    robotariums : int
        ``Robotarium`` instances the script created; only the first is recorded.
    replayed : int
        Draws returned from ``draws``.
    replay_mismatches : list of str
        ``generate_*`` calls that found no matching draw, e.g. ``"generate_random_poses (3, 4)"``.
    robotarium : object or None
        The recorded instance (its ``safety_report`` is read by :meth:`safety`).
    """

    def __init__(
        self,
        initial_conditions: np.ndarray | None = None,
        draws: Sequence[tuple[str, np.ndarray]] = (),
        max_steps: int | None = None,
    ) -> None:
        self.initial_conditions = _checked_poses(initial_conditions)
        self.draws = [(str(name), np.asarray(value)) for name, value in draws]
        if max_steps is not None:
            if isinstance(max_steps, bool) or not isinstance(max_steps, numbers.Integral):
                raise TypeError(f"max_steps must be an int or None, got {type(max_steps).__name__}")
            if max_steps < 1:
                raise ValueError(f"max_steps must be at least 1, got {max_steps}")
        self.max_steps = None if max_steps is None else int(max_steps)
        self.initial_poses: np.ndarray | None = None
        self.initialization_steps = 0
        self.robotariums = 0
        self.replayed = 0
        self.replay_mismatches: list[str] = []
        self.robotarium: Any = None
        self._poses: list[np.ndarray] = []
        self._next_draw = 0

    # -- results -------------------------------------------------------------------------------

    @property
    def steps(self) -> int:
        """Script steps recorded (after the constructor returned)."""
        return len(self._poses)

    @property
    def trajectory(self) -> np.ndarray:
        """Poses ``(steps + 1, 3, N)``: the start, then after each step; ``(0, 3, 0)`` if none."""
        if self.initial_poses is None:
            return np.zeros((0, 3, 0))
        return np.stack([self.initial_poses, *self._poses])

    def safety(self) -> dict[str, Any]:
        """The recorded instance's ``safety_report`` as a plain dict (empty if it has none)."""
        report = getattr(self.robotarium, "safety_report", None)
        return dict(report.to_dict()) if report is not None else {}

    # -- the hook ------------------------------------------------------------------------------

    def install(self) -> None:
        """Put the recording stand-ins for ``rps.robotarium`` and ``rps.utilities.misc`` in place.

        Raises
        ------
        RuntimeError
            If ``rps.robotarium`` cannot be imported, i.e. the ``rps`` aliases are not active.
        """
        try:
            robotarium_module = importlib.import_module("rps.robotarium")
        except ImportError as error:
            raise RuntimeError(
                "ScriptRecorder.install needs the rps aliases active: pass it as "
                "run_script(..., on_start=recorder.install)"
            ) from error
        base = robotarium_module.Robotarium
        _replace_module("rps.robotarium", {"Robotarium": self._recording_class(base)})
        try:
            misc = importlib.import_module("rps.utilities.misc")
        except ImportError:
            return
        replaying = {
            name: self._replaying(name, function)
            for name, function in vars(misc).items()
            if name.startswith(REPLAYED_PREFIX) and callable(function)
        }
        _replace_module("rps.utilities.misc", replaying)

    # -- internals -----------------------------------------------------------------------------

    def _recording_class(self, base: type) -> type:
        recorder = self

        class RecordingRobotarium(base):  # type: ignore[misc, valid-type]
            __doc__ = base.__doc__

            def __init__(self, *args: Any, **kwargs: Any) -> None:
                if recorder.initial_conditions is not None and not _passes_poses(args, kwargs):
                    kwargs["initial_conditions"] = recorder.initial_conditions.copy()
                recorder.robotariums += 1
                super().__init__(*args, **kwargs)
                if recorder.robotarium is None:
                    recorder.robotarium = self
                    recorder.initial_poses = current_poses(self)

            def step(self, *args: Any, **kwargs: Any) -> Any:
                result = super().step(*args, **kwargs)
                recorder._stepped(self)
                return result

        RecordingRobotarium.__name__ = RecordingRobotarium.__qualname__ = base.__name__
        return RecordingRobotarium

    def _stepped(self, robotarium: Any) -> None:
        if self.robotarium is None:
            self.initialization_steps += 1
            return
        if robotarium is not self.robotarium:
            return
        self._poses.append(current_poses(robotarium))
        if self.max_steps is not None and self.steps >= self.max_steps:
            raise StepLimitReached(f"stopped after {self.steps} steps (max_steps)")

    def _replaying(self, name: str, function: Callable[..., Any]) -> Callable[..., Any]:
        @functools.wraps(function)
        def replay(*args: Any, **kwargs: Any) -> Any:
            ours = function(*args, **kwargs)
            if self._next_draw < len(self.draws) and self.draws[self._next_draw][0] == name:
                _, value = self.draws[self._next_draw]
                self._next_draw += 1
                if isinstance(ours, np.ndarray) and value.shape == ours.shape:
                    self.replayed += 1
                    return value.astype(ours.dtype, copy=True)
            self.replay_mismatches.append(f"{name} {np.shape(ours)}")
            return ours

        return replay


def current_poses(robotarium: Any) -> np.ndarray:
    """A copy ``(3, N)`` of a simulator's poses without a ``get_poses()`` call.

    Reads the public ``poses`` array, else asks the physics ``backend``; ``get_poses()`` itself
    would break the testbed's one-read-per-step rhythm.
    """
    poses = getattr(robotarium, "poses", None)
    if not isinstance(poses, np.ndarray):
        poses = robotarium.backend.poses()
    return np.array(poses, dtype=np.float64, copy=True)


def _checked_poses(poses: np.ndarray | None) -> np.ndarray | None:
    if poses is None:
        return None
    array = np.array(poses, dtype=np.float64)
    if array.ndim != 2 or array.shape[0] != 3 or array.shape[1] < 1:
        raise ValueError(f"initial_conditions must have shape (3, N), got {array.shape}")
    if not np.all(np.isfinite(array)):
        raise ValueError("initial_conditions contain NaN or inf")
    return array


def _passes_poses(args: tuple[Any, ...], kwargs: dict[str, Any]) -> bool:
    """Whether a ``Robotarium(...)`` call gives non-empty ``initial_conditions``.

    The classic signature has them fourth: ``(number_of_robots, show_figure,
    sim_in_real_time, initial_conditions)``.
    """
    given = kwargs.get("initial_conditions", args[3] if len(args) > 3 else None)
    return given is not None and np.size(given) > 0


def _replace_module(name: str, attributes: dict[str, Any]) -> None:
    """Swap ``sys.modules[name]`` for a copy with ``attributes`` set, parents likewise.

    Copies rather than edits, so the module objects the aliases point at (this package's own)
    keep their attributes after the run.
    """
    original = sys.modules[name]
    copy = types.ModuleType(name, original.__doc__)
    copy.__dict__.update({k: v for k, v in vars(original).items() if k != "__name__"})
    copy.__dict__.update(attributes)
    sys.modules[name] = copy
    parent, _, child = name.rpartition(".")
    if parent and parent in sys.modules:
        _replace_module(parent, {child: copy})
