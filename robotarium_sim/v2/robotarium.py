"""V2.0.0's ``rps.robotarium``: :class:`Robotarium`, with its initialization phase and report.

V2 starts the robots where they come off their chargers (two rows along the long walls,
facing the arena) and, before the script's first step, drives them onto its initial
conditions with its own barrier certificate and pose controller, breaking deadlocks with
random waypoints; the verifier always runs this phase, so a script whose initial conditions
cannot be reached this way is rejected. Its steps count towards the run's duration but not
towards the safety checks. ``skip_initialization=True`` places the robots directly.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from robotarium_sim import report_text, validation
from robotarium_sim.utilities.random_draws import RandomSource, random_source
from robotarium_sim.v2.robotarium_abc import DEFAULT_ROBOT, ARobotarium

#: Keywords of V2's controller, barrier and checker in its initialization phase.
INITIALIZATION_CONTROLLER = {
    "angular_velocity_limit": np.pi / 3.0,
    "position_epsilon": 0.03,
    "position_error": 0.05,
    "rotation_error": 0.1,
}
INITIALIZATION_AT_POSE = {"position_error": 0.05, "rotation_error": 0.2}
#: Steps without 0.1 m of progress before a robot is sent to a random waypoint (5 s at 30 Hz).
DEADLOCK_STEPS = 5 * 30
DEADLOCK_DISTANCE = 0.1
#: Half-width of the square around a stuck robot its waypoint is drawn from, metres.
WAYPOINT_REACH = 0.25


class Robotarium(ARobotarium):
    """The Robotarium V2.0.0 simulator on this package's testbed.

    Every argument is keyword-only, as in V2.

    Parameters
    ----------
    number_of_robots : int
        Robots to deploy (V2 takes 1 to 50; its chargers hold 22, so without
        ``skip_initialization`` at most 22); ``-1`` takes the count from
        ``initial_conditions``.
    show_figure : bool
        Draw the arena; ``r._fig`` and ``r._axes_handle`` are its figure and axes.
    initial_conditions : numpy.ndarray, shape (3, N)
        Poses the initialization phase drives to; empty draws them with V2's
        ``generate_random_poses(N, spacing=0.5, width=2.75, height=1.75)``.
    use_distance_sensors : bool
    obstacles : numpy.ndarray, shape (M, 2, 2), optional
    sim_in_real_time : bool
        Pace each step to ``TIME_STEP`` of wall time (the initialization phase's too).
    skip_initialization : bool
        Place the robots at ``initial_conditions`` and skip the phase.
    show_arena_boundaries, show_robot_patches, show_distance_endpoints,
    show_distance_rays, show_obstacles : bool
        What the figure draws.
    backend, seed, gui, backend_options
        As :class:`robotarium_sim.robotarium.Robotarium`. ``seed`` (an int or a
        :class:`numpy.random.Generator`) is the opt-in source of the generated poses and the
        phase's waypoints; ``None`` draws them as V2 does, from numpy's global state (the
        charger slots from Python's :mod:`random`), so ``np.random.seed`` reproduces a run.
    robot : str
        Robot model for the testbed (``"gternal"``).
    max_initialization_steps : int, optional
        Raise instead of driving on once the phase has taken this many steps (V2 has no
        limit; ``None`` keeps it so).
    **ignored
        Other keywords, which V2 ignores; each draws a warning here.

    Attributes
    ----------
    initialization_steps : int
        Steps the initialization phase took (0 when skipped).
    """

    def __init__(
        self,
        *,
        number_of_robots: int = -1,
        show_figure: bool = False,
        initial_conditions: np.ndarray = np.array([]),  # noqa: B008 - never mutated
        use_distance_sensors: bool = False,
        obstacles: np.ndarray | None = None,
        sim_in_real_time: bool = True,
        skip_initialization: bool = False,
        show_arena_boundaries: bool = True,
        show_robot_patches: bool = True,
        show_distance_endpoints: bool = True,
        show_distance_rays: bool = False,
        show_obstacles: bool = True,
        backend: str = "pybullet",
        seed: int | np.random.Generator | None = None,
        gui: bool = False,
        backend_options: Mapping[str, Any] | None = None,
        robot: str = DEFAULT_ROBOT,
        max_initialization_steps: int | None = None,
        **ignored: Any,
    ) -> None:
        if ignored:
            warnings.warn(
                f"Robotarium ignores the keyword argument(s) {', '.join(sorted(ignored))}, "
                "as V2.0.0 does",
                stacklevel=2,
            )
        # One source for every draw: the seed's generator, or numpy's global state.
        self._random: RandomSource = random_source(seed)
        rng = None if seed is None else self._random
        self.max_initialization_steps = max_initialization_steps
        count, goals = _deployment(number_of_robots, initial_conditions, rng)
        self._goals = goals  # checked as the start of the run when the testbed is made
        if skip_initialization:
            start = goals
        else:
            bounds = self.BOUNDARIES
            start = _v2_utility("misc", "generate_initial_poses")(
                count,
                width=float(bounds[1] - bounds[0]) - self.ROBOT_DIAMETER,
                height=float(bounds[3] - bounds[2]) - self.ROBOT_DIAMETER,
                rng=rng,
            )
        super().__init__(
            number_of_robots=count,
            show_figure=show_figure,
            initial_conditions=start,
            use_distance_sensors=use_distance_sensors,
            obstacles=obstacles,
            show_obstacles=show_obstacles,
            show_arena_boundaries=show_arena_boundaries,
            show_robot_patches=show_robot_patches,
            show_distance_endpoints=show_distance_endpoints,
            show_distance_rays=show_distance_rays,
            sim_in_real_time=sim_in_real_time,
            backend=backend,
            seed=seed,
            gui=gui,
            backend_options=backend_options,
            robot=robot,
        )
        self.initial_conditions = goals.copy()
        self.initialization_steps = 0
        if not skip_initialization:
            self.initialize(goals)
        self.initializing = False
        self._monitor.paused = False

    def _starting_poses(self) -> np.ndarray:
        """The run starts where the initialization phase ends: the initial conditions
        (the charger poses the robots come from are V2's own)."""
        return self._goals

    def initialize(self, initial_conditions: np.ndarray) -> None:
        """Drive the robots to ``initial_conditions`` ``(3, N)`` as V2's verifier does.

        V2's hybrid pose controller (turn rate limited to pi/3) steers each robot to its pose
        through V2's unicycle barrier certificate until every robot is within 0.05 m and
        0.2 rad of it. A robot that has not made 0.1 m of progress for 150 steps while its
        controller still asks to move is sent to a random waypoint within 0.25 m in x and y
        (inside the arena) until it has moved 0.1 m, with a new waypoint every 150 steps.

        Raises
        ------
        RuntimeError
            If ``max_initialization_steps`` is set and the phase takes longer.
        """
        goals = np.asarray(initial_conditions, dtype=float)
        n = self.number_of_robots
        print(f"Initializing {n} robots to initial conditions...")
        label = None
        if self._v2_view is not None:
            label = self._axes_handle.text(
                0, -0.5, "...INITIALIZING...",
                fontsize=_v2_utility("misc", "determine_font_size")(self, 0.1),
                color="b", fontweight="bold", horizontalalignment="center",
                verticalalignment="center", zorder=999,
            )  # fmt: skip

        barrier = _v2_utility("barrier_certificates", "create_uni_barrier_certificate")()
        controller = _v2_utility("controllers", "create_pose_controller_hybrid")(
            **INITIALIZATION_CONTROLLER
        )
        at_pose = _v2_utility("misc", "create_at_pose")(**INITIALIZATION_AT_POSE)
        everyone = np.arange(n)

        x = self.get_poses()
        self.step()
        unstuck = DeadlockBreaker(x, self.BOUNDARIES, self._random)
        steps = 0
        while not at_pose(x, goals)[0]:
            if self.max_initialization_steps is not None and steps >= self.max_initialization_steps:
                raise RuntimeError(
                    f"the initialization phase did not reach the initial conditions in "
                    f"max_initialization_steps={self.max_initialization_steps} steps"
                )
            x = self.get_poses()
            dxu = controller(x, goals)
            arrived = np.asarray(at_pose(x, goals)[1], dtype=bool)
            for i in np.flatnonzero(~arrived):
                unstuck.update(i, steps, x, goals, dxu, controller)
            steps += 1
            self.set_velocities(everyone, barrier(dxu, x))
            self.step()
        self.initialization_steps = steps + 1
        print("At initial conditions... Starting Experiment")
        if label is not None:
            label.remove()

    def debug(self) -> None:
        """Print V2's end-of-run report (then our physics-level counts, if any)."""
        print(report_text.v2_report(self._monitor.report, self.TIME_STEP))

    #: V2 has no ``call_at_scripts_end``; a classic-style call prints V2's report.
    call_at_scripts_end = debug


class DeadlockBreaker:
    """The deadlock breaker of V2's initialization phase, per robot.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)
        Where the robots start; progress is measured from here.
    boundaries : numpy.ndarray, shape (4,)
    rng : RandomSource
        Where the waypoints come from.
    """

    def __init__(self, poses: np.ndarray, boundaries: np.ndarray, rng: RandomSource):
        n = poses.shape[1]
        self._since = np.zeros(n, dtype=np.int64)
        self._anchor = poses.copy()
        self._detour = np.zeros(n, dtype=bool)
        self._waypoints = np.zeros((3, n))
        self._bounds = boundaries
        self._rng = rng

    @property
    def detouring(self) -> np.ndarray:
        """Robots on their way to a waypoint, bool ``(N,)``."""
        return self._detour.copy()

    @property
    def waypoints(self) -> np.ndarray:
        """The robots' latest waypoints ``(3, N)`` (zeros for robots never detoured)."""
        return self._waypoints.copy()

    def update(
        self,
        i: int,
        step: int,
        x: np.ndarray,
        goals: np.ndarray,
        dxu: np.ndarray,
        controller: Any,
    ) -> None:
        """Robot ``i`` (not yet at its pose) at ``step``: steer it to its waypoint in ``dxu``
        ``(2, N)`` while detouring; start, renew or end a detour; or note its progress.

        The order of the tests and of the controller calls is V2's (its hybrid controller
        keeps state between calls).
        """
        progress = float(np.linalg.norm(self._anchor[:2, i] - x[:2, i]))
        waited = step - self._since[i]
        if self._detour[i]:
            dxu[:, i] = controller(x[:, i : i + 1], self._waypoints[:, i : i + 1])[:, 0]
            if progress > DEADLOCK_DISTANCE:
                self._detour[i] = False
            elif waited > DEADLOCK_STEPS:
                self._new_waypoint(i, x)
                self._since[i] = step
        elif waited > DEADLOCK_STEPS and progress < DEADLOCK_DISTANCE:
            self._detour[i] = True
            self._new_waypoint(i, x)
            self._since[i] = step
        elif (
            progress > DEADLOCK_DISTANCE
            or np.linalg.norm(controller(x[:, i : i + 1], goals[:, i : i + 1])) <= 0.1
        ):
            self._since[i] = step
            self._anchor[:, i] = x[:, i]

    def _new_waypoint(self, i: int, x: np.ndarray) -> None:
        xmin, xmax, ymin, ymax = (float(b) for b in self._bounds)
        # V2 draws uniform(low=min(x + 0.25, xmax), high=max(x - 0.25, xmin)): from the upper
        # end down, x, then y, then the heading; the same mapping of the same draws.
        self._waypoints[:, i] = (
            _between(
                self._rng, min(x[0, i] + WAYPOINT_REACH, xmax), max(x[0, i] - WAYPOINT_REACH, xmin)
            ),
            _between(
                self._rng, min(x[1, i] + WAYPOINT_REACH, ymax), max(x[1, i] - WAYPOINT_REACH, ymin)
            ),
            _between(self._rng, -np.pi, np.pi),
        )


def _between(rng: RandomSource, start: float, end: float) -> float:
    """``start + (end - start) * u`` for one uniform draw ``u`` (legacy ``uniform(start, end)``,
    which also takes ``start > end``)."""
    return start + (end - start) * float(rng.random_sample())


def _deployment(
    number_of_robots: int, initial_conditions: np.ndarray, rng: RandomSource | None
) -> tuple[int, np.ndarray]:
    """The robot count and the float64 poses ``(3, N)`` the initialization phase drives to."""
    count = validation.integer("number_of_robots", number_of_robots)
    given = validation.real_array("initial_conditions", initial_conditions, finite=False)
    if count == -1 and given.size:
        count = given.shape[-1] if given.ndim == 2 else 0
    if count <= 0:
        raise ValueError(f"number_of_robots must be positive; got {number_of_robots}")
    if given.size == 0:
        goals = _v2_utility("misc", "generate_random_poses")(
            count, spacing=0.5, width=2.75, height=1.75, rng=rng
        )
        return count, np.asarray(goals, dtype=float)
    if given.shape != (3, count):
        raise ValueError(
            f"initial_conditions must have shape (3, {count}) for number_of_robots={count}, "
            f"got {given.shape}"
        )
    if not np.all(np.isfinite(given)):
        raise ValueError("initial_conditions contain NaN or inf")
    return count, given.copy()


def _v2_utility(module: str, name: str) -> Any:
    """``name`` from V2's ``rps.utilities.<module>``: the V2 tree's module, or the classic
    tree's where V2 kept the module unchanged (as ``robotarium-sim script`` aliases them)."""
    v2_name = f"robotarium_sim.v2.utilities.{module}"
    try:
        found = importlib.import_module(v2_name)
    except ModuleNotFoundError as error:
        if error.name != v2_name:
            raise
        found = importlib.import_module(f"robotarium_sim.utilities.{module}")
    return getattr(found, name)
