"""V2.0.0's ``rps.robotarium_abc``: :class:`ARobotarium`, the constants and conduct every V2
simulator shares, on this package's testbed.

V2 moved the testbed's numbers to upper-case class attributes, which scripts read
(``r.BOUNDARIES``, ``r.MAX_LINEAR_VELOCITY``, ...), made the constructor keyword-only, passes
commands through ``set_velocities`` without cutting them to the speed limits (the actuator
check sees them whole; the step then clips the wheels), and draws GTernal robots. The robots
themselves are this package's :class:`robotarium_sim.robotarium.Robotarium`, whose backends,
safety checks and keyword-only extras (``backend``, ``seed``, ``gui``, ``backend_options``)
it keeps.
"""

from __future__ import annotations

import inspect
import math
from abc import ABCMeta, abstractmethod
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from matplotlib.colors import Colormap

from robotarium_sim import robotarium as testbed
from robotarium_sim import validation
from robotarium_sim.drive import clip_wheel_speeds, unicycle_to_wheels, wheels_to_unicycle
from robotarium_sim.v2.figure import GTernalFigure

#: The robot each release ships (``robot=`` of the testbed, once it takes one).
DEFAULT_ROBOT = "gternal"


class ARobotarium(testbed.Robotarium, metaclass=ABCMeta):
    """The V2.0.0 simulator's base: class constants, V2 ``set_velocities``, the GTernal view.

    Parameters
    ----------
    number_of_robots : int
        Robots to deploy, 0 to 50 in V2 (we take more); ``-1`` takes the count from
        ``initial_conditions``.
    show_figure : bool
        Draw the arena (V2's default is False).
    initial_conditions : numpy.ndarray, shape (3, N)
        Where the robots are created.
    use_distance_sensors : bool
    obstacles : numpy.ndarray, shape (M, 2, 2), optional
        Segments ``obstacles[m, k] = (x, y)`` of end ``k``.
    show_obstacles, show_arena_boundaries, show_robot_patches : bool
    show_distance_endpoints, show_distance_rays : bool
        What the figure draws.
    sim_in_real_time : bool
        Pace each step to ``TIME_STEP`` seconds of wall time.
    backend, seed, gui, backend_options
        As :class:`robotarium_sim.robotarium.Robotarium`.
    robot : str
        The robot model, ``"gternal"`` for V2; passed to the testbed when it takes ``robot=``.

    Notes
    -----
    ``use_distance_sensors``, ``obstacles`` and ``robot`` reach the testbed when its
    constructor takes them (the sensors and GTernal model live there), with
    ``sensor_model="v2"``; until then they are kept as attributes only.
    """

    TIME_STEP = 0.033  # s
    MAX_LINEAR_VELOCITY = 0.2  # m/s
    ROBOT_DIAMETER = 0.11  # m
    WHEEL_RADIUS = 0.016  # m
    BASE_LENGTH = 0.11  # m, V2's figure for the GTernal (the classic GRITSbot's is 0.105)
    COLLISION_DIAMETER = 0.135  # m
    COLLISION_OFFSET = 0.025  # m
    BOUNDARIES = np.array([-1.6, 1.6, -1.0, 1.0])  # m, [xmin, xmax, ymin, ymax]
    CENTER_OFFSET = 0.01  # m, how far ahead of the axle the robot's collider sits

    DISTANCE_SENSOR_ERROR = 0.03  # fraction of the distance
    DISTANCE_SENSOR_DROPOUT_PROB = 0.035
    DISTANCE_SENSOR_OUTLIER_PROB = 0.014
    DISTANCE_SENSOR_RANGE = 1.2  # m
    #: Mounting of the 7 sensors in the robot frame: rows x (m), y (m), heading (rad).
    DISTANCE_SENSORS_ORIENTATION = np.array(
        [
            [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
            [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
            [math.pi, math.pi / 2, math.pi / 4, 0.0, -math.pi / 4, -math.pi / 2, -math.pi],
        ]
    )

    ENCODER_COUNTS_PER_REVOLUTION = 28
    MOTOR_GEAR_RATIO = 100.37
    #: IMU position (x, y, m) ahead of and beside the axle centre, and its heading (rad).
    IMU_ORIENTATION = np.array([0.0594 - 0.00319, 0.0344628 - 0.0475, 0.0])

    ENCODER_NOISE_STD = 0.25  # counts
    ACCELEROMETER_NOISE_STDS = np.array([0.012929, 0.012127, 0.052979])  # m/s^2
    GYRO_NOISE_STDS = np.array([0.001663, 0.001216, 0.002372])  # rad/s
    MAGNETOMETER_NOISE_STDS = np.array([3.275843, 2.365798, 5.232685])  # uT
    MAGNETOMETER_Z_AVG = -39.8594  # uT
    MAGNETOMETER_XY_AVG = 6.0712  # uT
    ORIENTATION_NOISE_STD = 0.310830  # degrees

    MAX_WHEEL_VELOCITY = MAX_LINEAR_VELOCITY / WHEEL_RADIUS  # rad/s
    # V2 derives the turn-rate limit from the diameter, as the classic simulator did.
    MAX_ANGULAR_VELOCITY = 2.0 * (WHEEL_RADIUS / ROBOT_DIAMETER) * MAX_WHEEL_VELOCITY

    _POSES_TWICE = "Can only call get_poses() once per call of step()!"
    _STEP_WITHOUT_POSES = "Make sure you call get_poses before calling step()!"

    def __init__(
        self,
        *,
        number_of_robots: int = -1,
        show_figure: bool = False,
        initial_conditions: np.ndarray = np.array([]),  # noqa: B008 - never mutated
        use_distance_sensors: bool = False,
        obstacles: np.ndarray | None = None,
        show_obstacles: bool = True,
        show_arena_boundaries: bool = True,
        show_robot_patches: bool = True,
        show_distance_endpoints: bool = True,
        show_distance_rays: bool = False,
        sim_in_real_time: bool = True,
        backend: str = "pybullet",
        seed: int | np.random.Generator | None = None,
        gui: bool = False,
        backend_options: Mapping[str, Any] | None = None,
        robot: str = DEFAULT_ROBOT,
    ) -> None:
        for name, value in (
            ("show_figure", show_figure),
            ("sim_in_real_time", sim_in_real_time),
            ("use_distance_sensors", use_distance_sensors),
        ):
            if not isinstance(value, (bool, np.bool_)):
                raise TypeError(f"{name} must be a bool, got {type(value).__name__}")
        extras = _accepted(
            testbed.Robotarium.__init__,
            robot=robot,
            use_distance_sensors=bool(use_distance_sensors),
            obstacles=obstacles,
            sensor_model="v2",  # V2's readings and obstacle layout (M, end, coordinate)
        )
        super().__init__(
            number_of_robots,
            show_figure=False,  # V2 draws its own view
            sim_in_real_time=bool(sim_in_real_time),
            initial_conditions=initial_conditions,
            backend=backend,
            seed=seed,
            gui=gui,
            backend_options=backend_options,
            **extras,
        )
        self.release = "v2"
        self.show_figure = bool(show_figure)
        self.robot = robot
        self.obstacles = obstacles
        self.show_obstacles = show_obstacles
        self.show_arena_boundaries = show_arena_boundaries
        self.show_robot_patches = show_robot_patches
        self.show_distance_endpoints = show_distance_endpoints
        self.show_distance_rays = show_distance_rays
        self._distance_sensors_enabled = bool(use_distance_sensors)
        #: LED colours ``(3, N)``, 0-255, drawn on each robot (V2 keeps them as state).
        self._leds = np.zeros((3, self.number_of_robots))
        #: True while the robots drive onto the testbed; its steps are not checked.
        self.initializing = True
        self._monitor.paused = True
        self._v2_view: GTernalFigure | None = None
        if self.show_figure:
            self._v2_view = GTernalFigure(
                self.poses,
                self.BOUNDARIES,
                obstacles=obstacles,
                show_arena_boundaries=show_arena_boundaries,
                show_robot_patches=show_robot_patches,
                show_obstacles=show_obstacles,
                show_distance_endpoints=show_distance_endpoints,
                show_distance_rays=show_distance_rays,
                distance_sensors=self._distance_sensors_enabled,
            )
            self._fig, self._axes_handle = self._v2_view.figure, self._v2_view.axes
            self.figure, self.axes = self._fig, self._axes_handle

    # -- V2's abstract interface ---------------------------------------------------------------

    @abstractmethod
    def initialize(self, initial_conditions: np.ndarray) -> None:
        """Drive the robots onto the testbed, to ``initial_conditions`` ``(3, N)``."""

    @abstractmethod
    def debug(self) -> None:  # type: ignore[override]
        """Print the end-of-run report."""

    # -- the V2 API ----------------------------------------------------------------------------

    def set_velocities(self, ids: Sequence[int] | np.ndarray, velocities: np.ndarray) -> None:
        """Command unicycle velocities ``(2, K)`` ``[v; w]`` to robots ``ids``, as given.

        Unlike the classic API, V2 does not cut the commands to ``MAX_LINEAR_VELOCITY`` and
        ``MAX_ANGULAR_VELOCITY``: the actuator check sees them whole, and :meth:`step` clips
        the wheels. Column ``k`` goes to robot ``ids[k]``; one column goes to every id (V2's
        assignment broadcasts).

        Raises
        ------
        TypeError
            If an id is not an integer (a bool, a float, ...) or ``velocities`` holds
            anything but real numbers (see :func:`robotarium_sim.validation.robot_ids`).
        ValueError
            If ids repeat or are out of range, or ``velocities`` does not fit
            ``(2, len(ids))`` or holds NaN or inf.
        RuntimeError
            After :meth:`close`.
        """
        self._require_open("set_velocities")
        index = self._robot_ids(ids)
        commands = validation.real_array("velocities", velocities)
        if (
            commands.ndim != 2
            or commands.shape[0] != 2
            or commands.shape[1] > self.number_of_robots
        ):
            raise ValueError(
                f"velocities must have shape (2, K) with K <= {self.number_of_robots}; "
                f"got {commands.shape}"
            )
        if commands.shape[1] not in (1, index.size):
            raise ValueError(f"velocities of shape {commands.shape} do not fit {index.size} ids")
        self.velocities[:, index] = commands

    def step(self) -> None:
        """Advance one ``TIME_STEP`` (see :meth:`robotarium_sim.robotarium.Robotarium.step`)."""
        super().step()
        self._draw()

    def robot_colormap(self) -> Colormap:
        """The robots' colours, matplotlib's ``tab20`` (robot ``i`` has colour ``i % 20``)."""
        from matplotlib import colormaps

        return colormaps["tab20"]

    def close(self) -> None:
        """Release the physics server and the figure. Safe to call twice."""
        super().close()
        if self._v2_view is not None:
            self._v2_view.close()
            self._v2_view = None

    # -- internals -----------------------------------------------------------------------------

    def _threshold(self) -> tuple[np.ndarray, np.ndarray]:
        """Clip the commands' wheel speeds by V2's geometry (``WHEEL_RADIUS``, ``BASE_LENGTH``)
        and keep the clipped command, as V2 does; then realise it on the robot model's wheels
        (its own radius and wheel base), so the motion is V2's whatever the model."""
        wheels = unicycle_to_wheels(self.velocities, self.WHEEL_RADIUS, self.BASE_LENGTH)
        clipped, exceeded = clip_wheel_speeds(wheels, self.MAX_WHEEL_VELOCITY)
        if exceeded.any():
            command = wheels_to_unicycle(clipped, self.WHEEL_RADIUS, self.BASE_LENGTH)
            self.velocities[:, exceeded] = command[:, exceeded]
        robot_wheels = unicycle_to_wheels(self.velocities, self.wheel_radius, self.base_length)
        # A narrower wheel base never asks more of a wheel; the clip only guards round-off.
        return clip_wheel_speeds(robot_wheels, self.max_wheel_velocity)[0], exceeded

    def _draw(self) -> None:
        view = self._v2_view
        if view is None:
            return
        starts = endpoints = None
        getter = getattr(self, "get_distance_endpoints", None)
        if self._distance_sensors_enabled and not self.initializing and callable(getter):
            endpoints = getter()
            starts = sensor_origins(self.poses, self.DISTANCE_SENSORS_ORIENTATION)
        view.update(self.poses, self._leds, starts, endpoints)


def sensor_origins(poses: np.ndarray, mounting: np.ndarray) -> np.ndarray:
    """World positions ``(2, 7, N)`` of the distance sensors mounted at ``mounting`` ``(3, 7)``
    on robots at ``poses`` ``(3, N)``."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    x = poses[0] + c * mounting[0][:, None] - s * mounting[1][:, None]
    y = poses[1] + s * mounting[0][:, None] + c * mounting[1][:, None]
    return np.stack((x, y))


def _accepted(function: Any, **candidates: Any) -> dict[str, Any]:
    """The ``candidates`` that ``function`` takes as keyword arguments."""
    parameters = inspect.signature(function).parameters
    return {name: value for name, value in candidates.items() if name in parameters}
