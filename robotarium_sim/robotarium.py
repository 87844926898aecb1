"""The simulator scripts talk to: the classic ``rps.robotarium.Robotarium`` API on our backends.

One control step: run the testbed's safety checks on the poses the script last read and on
the commanded unicycle velocities (every release checks before it moves the robots), convert
the commands to wheel speeds, clip them to the actuator limit, let the backend advance
``TIME_STEP`` seconds, read the new poses and the sensors (:mod:`robotarium_sim.sensors`).
"""

from __future__ import annotations

import copy
import inspect
import time
import warnings
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from robotarium_sim import constants, events, report_text, validation
from robotarium_sim.backends import create_backend
from robotarium_sim.backends.base import Backend
from robotarium_sim.drive import clip_wheel_speeds, unicycle_to_wheels, wheels_to_unicycle
from robotarium_sim.robots import RobotSpec, robot_spec
from robotarium_sim.safety import SafetyMonitor, SafetyReport, StartingPosesWarning
from robotarium_sim.sensors import models as sensor_models
from robotarium_sim.sensors.models import SensorModel
from robotarium_sim.sensors.suite import SensorSuite, noise_generator, v1_attributes


class Robotarium:
    """An emulated Robotarium.

    Parameters
    ----------
    number_of_robots : int
        Robots to deploy; ``-1`` takes the count from ``initial_conditions``.
    show_figure : bool
        Draw the arena with matplotlib (off-screen when there is no display).
    sim_in_real_time : bool
        Pace each :meth:`step` to ``time_step`` seconds of wall time.
    initial_conditions : numpy.ndarray, shape (3, N), optional
        Poses ``[x; y; theta]``; empty draws them with
        :func:`~robotarium_sim.utilities.misc.generate_initial_conditions`.
    backend : {"pybullet", "kinematic", "euler"}
        Physics: PyBullet (headless DIRECT mode), exact unicycle integration, or the
        reference simulators' own forward-Euler unicycle step.
    seed : int or numpy.random.Generator, optional
        Seeds the generated initial conditions and, through a Generator of their own, all
        sensor noise.
    gui : bool
        Open PyBullet's window (pybullet backend only, when a display exists).
    backend_options : mapping, optional
        Passed to the backend, e.g. ``{"substeps": 4, "solver_iterations": 10}``.
    release : {"v1", "classic"}
        Whose end-of-run report :meth:`call_at_scripts_end` prints: v1.0.0's (8f00bdc, the
        worst robot's figures) or the classic simulator's (5f4b290, totals, its collision
        check the centres within one robot diameter); see :mod:`robotarium_sim.report_text`.
        With ``"v1"`` a step keeps the wheel-clipped command, as v1.0.0 does; with
        ``"classic"`` no wheel is clipped (counted only), as the classic simulator.
    robot : {"gritsbot", "gternal"} or RobotSpec
        The robot: the classic GRITSbot (base length 0.105 m) or V2.0.0's GTernal (0.11 m,
        collider 0.01 m ahead of the axle). Sets the physics model, the unicycle-to-wheel
        conversion and the wheel-speed check.
    use_distance_sensors : bool
        Read the 7 distance sensors each step (v1.0.0 and V2.0.0); they cast rays in the
        physics against robots and obstacles.
    obstacles : numpy.ndarray, shape (M, 2, 2), optional
        Line segments, written as ``sensor_model`` says (v1: ``[[x1, x2], [y1, y2]]`` each).
        The distance sensors see them; robots pass through them, as in the reference, unless
        ``solid_obstacles``. :attr:`obstacle_contacts` counts the steps each robot spends on
        one.
    solid_obstacles : bool
        Opt-in: on PyBullet the obstacles become walls (boxes 1 cm thick) that robots hit.
        (V2's own sensor example starts its robot outside its walled area, so the reference
        behaviour is the default.)
    sensor_model : {"v1", "v2"} or SensorModel
        Which release's readings to reproduce: obstacle layout, distance noise, units and
        quirks (:mod:`robotarium_sim.sensors.models`).
    """

    #: Words of the call-order errors (the release's own assertion text).
    _POSES_TWICE = "Can only call get_poses() once per call of step()."
    _STEP_WITHOUT_POSES = "Make sure to call get_poses before calling step() again."

    def __init__(
        self,
        number_of_robots: int = -1,
        show_figure: bool = True,
        sim_in_real_time: bool = True,
        initial_conditions: np.ndarray = np.array([]),  # noqa: B008 - never mutated
        *,
        backend: str = "pybullet",
        seed: int | np.random.Generator | None = None,
        gui: bool = False,
        backend_options: Mapping[str, Any] | None = None,
        release: str = "v1",
        robot: str | RobotSpec = "gritsbot",
        use_distance_sensors: bool = False,
        obstacles: np.ndarray | None = None,
        sensor_model: str | SensorModel = "v1",
        solid_obstacles: bool = False,
    ) -> None:
        if release not in ("classic", "v1"):
            raise ValueError(f"release must be 'classic' or 'v1', got {release!r}")
        self.release = release
        self.robot = robot_spec(robot)
        poses = _initial_poses(number_of_robots, initial_conditions, seed)
        self.number_of_robots = poses.shape[1]
        self.show_figure = bool(show_figure)
        self.sim_in_real_time = bool(sim_in_real_time)
        self.initial_conditions = poses.copy()
        # Checked before the backend exists, so a warning turned into an error leaks nothing.
        self._monitor = SafetyMonitor(self.number_of_robots)
        starts = self._monitor.record_start(self._starting_poses(), release)
        if starts.count:
            warnings.warn(
                f"{type(self).__name__}: {starts.message()}",
                StartingPosesWarning,
                stacklevel=_caller_stacklevel(),
            )

        self._set_reference_attributes()

        options = dict(backend_options or {})
        if backend == "pybullet":
            options.setdefault("gui", gui)
        elif gui:
            raise ValueError(f"gui=True needs backend='pybullet', got backend={backend!r}")
        self.backend_name = backend
        self._backend: Backend = create_backend(backend, poses, robot=self.robot, **options)
        self._closed = False
        self.poses = self._backend.poses()
        model = sensor_models.sensor_model(sensor_model)
        self._sensors = SensorSuite(
            self._backend,
            robot=self.robot,
            model=model,
            poses=self.poses,
            use_distance_sensors=use_distance_sensors,
            obstacles=obstacles,
            solid_obstacles=solid_obstacles,
            rng=noise_generator(seed, model),
        )
        # v1.0.0's sensor constants, which its scripts read (r.encoder_counts_per_revolution).
        self.__dict__.update(v1_attributes(self._sensors, obstacles))
        self.velocities = np.zeros((2, self.number_of_robots))
        #: LED colours ``(3, N)`` rows ``[r; g; b]``, as v1.0.0 keeps them (state only).
        self.leds = np.zeros((3, self.number_of_robots))
        events.set_listener(self._monitor.record_barrier_failure)

        # The testbed alternates get_poses() and step(); scripts that break the rhythm
        # would fail there, so they fail here too.
        self._poses_read = False
        self._last_step_wall_time = time.perf_counter()

        self._open_view()

    def _set_reference_attributes(self) -> None:
        """The reference simulator's attributes, which scripts read."""
        self.boundaries = list(constants.ARENA_BOUNDARIES_XYWH)
        self.time_step = constants.TIME_STEP
        self.robot_diameter = constants.ROBOT_DIAMETER
        self.robot_radius = constants.ROBOT_RADIUS
        self.wheel_radius = self.robot.wheel_radius
        self.base_length = self.robot.base_length
        self.max_linear_velocity = constants.MAX_LINEAR_VELOCITY
        self.max_angular_velocity = constants.MAX_ANGULAR_VELOCITY
        self.max_wheel_velocity = self.robot.max_wheel_speed
        self.collision_offset = constants.COLLISION_CHECK_OFFSET
        self.collision_diameter = constants.COLLISION_DIAMETER

    def _open_view(self) -> None:
        """The matplotlib view (``figure``, ``axes``) when ``show_figure``; ``None`` otherwise."""
        self.figure = None
        self.axes = None
        self._view = None
        if self.show_figure:
            from robotarium_sim.figure import ArenaFigure

            self._view = ArenaFigure(self.poses)
            self._view.draw_obstacles(self._sensors.segments)
            self.figure, self.axes = self._view.figure, self._view.axes

    # -- the rps API ---------------------------------------------------------------------------

    def get_poses(self) -> np.ndarray:
        """Return a copy of the poses, shape ``(3, N)`` ``[x; y; theta]``.

        Raises
        ------
        RuntimeError
            If called twice without :meth:`step` in between, as on the testbed.
        """
        if self._poses_read:
            raise RuntimeError(self._POSES_TWICE)
        self._poses_read = True
        # The certificates a script calls now, before this step, are this testbed's.
        events.set_listener(self._monitor.record_barrier_failure)
        return self.poses.copy()

    def set_velocities(self, ids: Sequence[int] | np.ndarray, velocities: np.ndarray) -> None:
        """Command unicycle velocities ``(2, len(ids))`` ``[v; w]`` to robots ``ids``.

        Speeds beyond ``max_linear_velocity`` or ``max_angular_velocity`` are cut to the limit,
        as the testbed does; the wheel-speed check in :meth:`step` still sees the result.
        Column ``k`` goes to robot ``ids[k]``.

        Raises
        ------
        TypeError
            If an id is not an integer (a bool, a float, ...) or ``velocities`` holds
            anything but real numbers (see :func:`robotarium_sim.validation.robot_ids`).
        ValueError
            If ids repeat or are out of range, or ``velocities`` is not ``(2, len(ids))`` or
            holds NaN or inf.
        RuntimeError
            After :meth:`close`.
        """
        self._require_open("set_velocities")
        index = self._robot_ids(ids)
        commands = validation.real_array("velocities", velocities)
        if commands.ndim == 1 and index.size == 1:
            commands = commands.reshape(2, 1) if commands.size == 2 else commands
        if commands.shape != (2, index.size):
            raise ValueError(
                f"velocities must have shape (2, {index.size}) for {index.size} ids; "
                f"got {commands.shape}"
            )
        v = np.clip(commands[0], -self.max_linear_velocity, self.max_linear_velocity)
        w = np.clip(commands[1], -self.max_angular_velocity, self.max_angular_velocity)
        self.velocities[:, index] = np.vstack((v, w))

    def step(self) -> None:
        """Advance the testbed by one ``time_step`` with the commanded velocities.

        Raises
        ------
        RuntimeError
            If :meth:`get_poses` was not called since the last step, as on the testbed, or
            after :meth:`close`.
        """
        self._require_open("step")
        if not self._poses_read:
            raise RuntimeError(self._STEP_WITHOUT_POSES)
        self._poses_read = False

        self._monitor.record_poses(self.poses, self._backend.touching_pairs())
        wheel_speeds, exceeded = self._threshold()
        self._monitor.record_command(exceeded)
        self._backend.step(wheel_speeds)
        self.poses = self._backend.poses()
        self._sensors.update(self.poses)

        if self._view is not None:
            self._view.update(self.poses)
        if self.sim_in_real_time:
            self._pace()

    def call_at_scripts_end(self) -> None:
        """Print the testbed's end-of-run report in the words of :attr:`release`."""
        print(report_text.classic_report(self._monitor.report, self.release, self.time_step))

    #: The V2 name of :meth:`call_at_scripts_end`.
    debug = call_at_scripts_end

    def set_leds(self, ids: Sequence[int] | np.ndarray, leds: np.ndarray) -> None:
        """Set the LED colours ``(3, len(ids))`` ``[r; g; b]`` of robots ``ids`` (v1.0.0).

        Raises
        ------
        TypeError, ValueError
            As :meth:`set_velocities` for ``ids``; ValueError if ``leds`` is not
            ``(3, len(ids))`` of finite numbers.
        """
        index = self._robot_ids(ids)
        colours = validation.real_array("leds", leds)
        if colours.shape != (3, index.size):
            raise ValueError(
                f"leds must have shape (3, {index.size}) for {index.size} ids; got {colours.shape}"
            )
        self.leds[:, index] = colours

    # -- sensors (v1.0.0 and V2.0.0) -----------------------------------------------------------

    def get_distances(self) -> np.ndarray:
        """The distance sensors' last readings, ``(7, N)``; -1 where nothing was read.

        Before the first step, and always with the sensors off, every entry is the sensor
        model's ``initial_distance`` (v1: -1, V2: NaN). v1 readings are fractions of the
        1.2 m range, as v1.0.0 reports them; V2 readings are metres.
        """
        return self._sensors.distances.copy()

    def get_distance_endpoints(self) -> np.ndarray:
        """World ``(x, y)`` of the last readings' end points, ``(2, 7, N)`` (V2); NaN where
        there was no reading.

        Raises
        ------
        RuntimeError
            If the distance sensors are off.
        """
        return self._sensors.distance_endpoints()

    def transform_distance_readings(self) -> np.ndarray:
        """v1.0.0's end points: ``(2, 7 N)``, robot after robot; NaN where nothing was read.

        Raises
        ------
        RuntimeError
            If the distance sensors are off.
        """
        return self._sensors.distance_end_points()

    @property
    def distance_end_points(self) -> np.ndarray:
        """v1.0.0's attribute behind :meth:`transform_distance_readings`, ``(2, 7 N)``; like
        v1.0.0, it exists only with the distance sensors on (AttributeError otherwise)."""
        if not self._sensors.enabled:
            raise AttributeError(
                "distance_end_points exists only with use_distance_sensors=True, as in v1.0.0"
            )
        return self._sensors.distance_end_points()

    def get_encoders(self) -> np.ndarray:
        """Wheel encoder counts since the start, int32 ``(2, N)`` ``[left; right]``."""
        return self._sensors.encoders.counts()

    def get_accelerations(self) -> np.ndarray:
        """Accelerometer, robot frame (x forward, y left, z up), m/s^2, ``(3, N)``."""
        return self._sensors.imu.accelerations.copy()

    def get_gyros(self) -> np.ndarray:
        """Gyro, robot frame, rad/s, ``(3, N)``."""
        return self._sensors.imu.gyros.copy()

    def get_magnetic_fields(self) -> np.ndarray:
        """Magnetometer, robot frame, uT, ``(3, N)`` (zero under the v1 model, as v1.0.0)."""
        return self._sensors.imu.magnetic_fields.copy()

    def get_orientations(self) -> np.ndarray:
        """Fused heading in degrees, ``[0, 360)``, ``(N,)``."""
        return self._sensors.imu.orientations.copy()

    # -- beyond the rps API --------------------------------------------------------------------

    @property
    def safety_report(self) -> SafetyReport:
        """The counts so far (a snapshot; later steps do not change it)."""
        return copy.deepcopy(self._monitor.report)

    @property
    def obstacle_contacts(self) -> np.ndarray:
        """Control steps in which each robot touched (solid obstacles) or overlapped an
        obstacle so far, int ``(N,)``."""
        return self._sensors.obstacle_contact_steps

    @property
    def backend(self) -> Backend:
        """The physics backend (for tests and tools: PyBullet client, contacts)."""
        return self._backend

    def close(self) -> None:
        """Release the physics server and the figure. Safe to call twice; :meth:`step` and
        :meth:`set_velocities` refuse to run afterwards (the reports and getters still work)."""
        self._closed = True
        self._backend.close()
        if self._view is not None:
            self._view.close()
            self._view = None

    def __enter__(self) -> Robotarium:
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.close()

    def _threshold(self) -> tuple[np.ndarray, np.ndarray]:
        """The commanded velocities as wheel speeds, clipped to the actuator limit (v1).

        Returns
        -------
        wheel_speeds : numpy.ndarray, shape (2, N)
            ``[left; right]`` rad/s for the backend.
        exceeded : numpy.ndarray of bool, shape (N,)
            Robots whose command asked a wheel for more than the limit.
        """
        wheels = unicycle_to_wheels(self.velocities, self.wheel_radius, self.base_length)
        wheel_speeds, exceeded = clip_wheel_speeds(wheels, self.max_wheel_velocity)
        if self.release == "classic":
            # The classic simulator integrates the command as thresholded (v and w apart) and
            # only counts a wheel over the limit; it never clips one.
            return wheels, exceeded
        if exceeded.any():
            # v1.0.0 keeps the clipped command: a script that stops setting velocities drives
            # on with it, and the actuator check does not fire again.
            clipped = wheels_to_unicycle(wheel_speeds, self.wheel_radius, self.base_length)
            self.velocities[:, exceeded] = clipped[:, exceeded]
        return wheel_speeds, exceeded

    def _robot_ids(self, ids: Sequence[int] | np.ndarray) -> np.ndarray:
        """``ids`` as int64 ``(K,)``: unique integers in ``[0, N)``, by
        :func:`robotarium_sim.validation.robot_ids` (TypeError or ValueError naming ``ids``)."""
        return validation.robot_ids(ids, self.number_of_robots)

    def _starting_poses(self) -> np.ndarray:
        """The poses the checked run starts from, ``(3, N)``: here the initial conditions
        (V2's ``Robotarium`` first drives elsewhere and names its own)."""
        return self.initial_conditions

    def _require_open(self, call: str) -> None:
        """RuntimeError naming the backend if :meth:`close` was called."""
        if self._closed:
            raise RuntimeError(
                f"{call}() after close(): this {type(self).__name__} and its "
                f"{self.backend_name} backend are closed"
            )

    def _pace(self) -> None:
        remaining = self.time_step - (time.perf_counter() - self._last_step_wall_time)
        if remaining > 0:
            time.sleep(remaining)
        self._last_step_wall_time = time.perf_counter()


def _caller_stacklevel() -> int:
    """The ``stacklevel`` that points a warning at the first caller outside this package."""
    package = Path(__file__).resolve().parent
    frame = inspect.currentframe()
    frame = frame.f_back if frame is not None else None  # the function that warns
    level = 1
    while frame is not None and package in Path(frame.f_code.co_filename).resolve().parents:
        frame = frame.f_back
        level += 1
    return level


def _initial_poses(
    number_of_robots: int,
    initial_conditions: np.ndarray,
    seed: int | np.random.Generator | None,
) -> np.ndarray:
    """Validated float64 initial poses ``(3, N)``."""
    number_of_robots = validation.integer("number_of_robots", number_of_robots)
    given = validation.real_array("initial_conditions", initial_conditions, finite=False)
    if given.size == 0:
        if number_of_robots <= 0:
            raise ValueError(f"number_of_robots must be positive; got {number_of_robots}")
        return _default_placement(int(number_of_robots), seed)
    if number_of_robots == -1:
        number_of_robots = given.shape[-1] if given.ndim == 2 else 0
    if number_of_robots <= 0:
        raise ValueError(f"number_of_robots must be positive; got {number_of_robots}")
    if given.shape != (3, number_of_robots):
        raise ValueError(
            f"initial_conditions must have shape (3, {number_of_robots}) for "
            f"number_of_robots={number_of_robots}, got {given.shape}"
        )
    if not np.all(np.isfinite(given)):
        raise ValueError("initial_conditions contain NaN or inf")
    return given.copy()


def _default_placement(n: int, seed: int | np.random.Generator | None) -> np.ndarray:
    """The reference's placement (spacing 0.2 m in 2.5 x 1.5 m) while it holds ``n`` robots;
    beyond that (it holds 104) the widest spacing that fits ``n`` in the arena less 0.1 m."""
    from robotarium_sim.utilities.misc import generate_initial_conditions

    xmin, xmax, ymin, ymax = constants.ARENA
    width, height = xmax - xmin - 0.2, ymax - ymin - 0.2
    layouts = [(0.2, 2.5, 1.5)] + [
        (spacing, width, height) for spacing in np.arange(0.2, constants.ROBOT_DIAMETER, -0.005)
    ]
    for spacing, w, h in layouts:
        columns, rows = int(w / spacing + 1e-9) + 1, int(h / spacing + 1e-9) + 1
        if columns * rows >= n:
            return generate_initial_conditions(n, spacing=spacing, width=w, height=h, rng=seed)
    raise ValueError(
        f"number_of_robots={n} do not fit in the arena at a spacing of more than "
        f"{constants.ROBOT_DIAMETER} m; pass initial_conditions"
    )
