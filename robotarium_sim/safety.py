"""The testbed's own safety checks, counted per simulator instance.

Definitions follow the Robotarium: a robot whose centre leaves the arena is a boundary
violation; two robots whose points ``COLLISION_CHECK_OFFSET`` ahead of their centres are
closer than ``COLLISION_DIAMETER`` collide; a commanded wheel speed over the limit is an
actuator violation (the command is then clipped). We add two physics-level counts the
reference cannot have: bodies touching in the physics engine, and barrier certificates that
had to brake.

The releases count the same events differently (classic 5f4b290: (robot, step) and
(pair, step) totals, its collision check the centres closer than ``ROBOT_DIAMETER``; v1.0.0:
the worst robot's events; V2.0.0: steps with a robot outside, (pair, step) collisions), so
the report keeps each figure; :mod:`robotarium_sim.report_text` prints the ones a release
prints.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.spatial import cKDTree

from robotarium_sim import report_text
from robotarium_sim.constants import (
    ARENA,
    COLLISION_CHECK_OFFSET,
    COLLISION_DIAMETER,
    ROBOT_DIAMETER,
    TIME_STEP,
)


@dataclass
class SafetyReport:
    """What the end-of-run report says, as data.

    Attributes
    ----------
    steps : int
        Control steps taken.
    boundary_violations : int
        (robot, step) events with the robot's centre outside the arena.
    collisions : int
        (pair, step) events closer than the testbed's collision diameter.
    actuator_violations : int
        Steps in which at least one commanded wheel speed exceeded the limit.
    body_contacts : int
        (pair, step) events with two robot bodies touching in the physics engine.
    barrier_failures : int
        Certificate calls that found no safe input and braked.
    worst_robot_boundary_steps, worst_robot_collision_steps : int
        The most steps any single robot spent outside the arena, or in collision.
    boundary_steps : int
        Steps with at least one robot outside the arena (V2.0.0 prints this).
    worst_robot_collision_events : int
        The most (pair, step) collision events any single robot took part in (v1.0.0
        prints this).
    diameter_collisions : int
        (pair, step) events with the robots' centres at most ``ROBOT_DIAMETER`` apart, the
        classic (5f4b290) simulator's collision check.
    robot_violation_seconds : list of float, length N
        Time each robot spent in violation, s: steps in which it was outside the arena, in a
        colliding pair or in a touching pair, times the time step.
    """

    steps: int = 0
    boundary_violations: int = 0
    collisions: int = 0
    actuator_violations: int = 0
    body_contacts: int = 0
    barrier_failures: int = 0
    worst_robot_boundary_steps: int = 0
    worst_robot_collision_steps: int = 0
    barrier_failure_messages: list[str] = field(default_factory=list)
    boundary_steps: int = 0
    worst_robot_collision_events: int = 0
    diameter_collisions: int = 0
    robot_violation_seconds: list[float] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """True when nothing the testbed would reject happened."""
        return not (
            self.boundary_violations
            or self.collisions
            or self.actuator_violations
            or self.body_contacts
            or self.barrier_failures
        )

    def to_dict(self) -> dict[str, object]:
        """Plain-JSON form (ints, strings, a bool)."""
        data = asdict(self)
        data["ok"] = self.ok
        return data

    def format(self, time_step: float = TIME_STEP, release: str = "v1") -> str:
        """The report as the classic API's ``call_at_scripts_end()`` prints it.

        Parameters
        ----------
        time_step : float
        release : {"classic", "v1", "v2"}
            Whose words and figures: see :mod:`robotarium_sim.report_text`.
        """
        if release == "v2":
            return report_text.v2_report(self, time_step)
        return report_text.classic_report(self, release, time_step)


class SafetyMonitor:
    """Counts the testbed's safety events for one simulator instance.

    Parameters
    ----------
    number_of_robots : int
    arena : tuple of float
        ``(xmin, xmax, ymin, ymax)``.
    time_step : float
        Seconds per step (for ``robot_violation_seconds``).

    Attributes
    ----------
    paused : bool
        While True, steps are counted but no event is (V2.0.0's initialization phase, in
        which robots drive onto the testbed, is not checked).
    """

    def __init__(
        self,
        number_of_robots: int,
        arena: tuple[float, float, float, float] = ARENA,
        time_step: float = TIME_STEP,
    ):
        self.report = SafetyReport(robot_violation_seconds=[0.0] * number_of_robots)
        self.paused = False
        self._arena = arena
        self._time_step = time_step
        self._outside_steps = np.zeros(number_of_robots, dtype=np.int64)
        self._collision_steps = np.zeros(number_of_robots, dtype=np.int64)
        self._collision_events = np.zeros(number_of_robots, dtype=np.int64)
        self._violation_steps = np.zeros(number_of_robots, dtype=np.int64)

    def record_command(self, wheel_limit_exceeded: np.ndarray) -> None:
        """Count an actuator violation if any robot's command was over the limit, shape ``(N,)``."""
        if np.any(wheel_limit_exceeded) and not self.paused:
            self.report.actuator_violations += 1

    def record_poses(self, poses: np.ndarray, touching_pairs: np.ndarray) -> None:
        """Check the poses after a step.

        Parameters
        ----------
        poses : numpy.ndarray, shape (3, N)
        touching_pairs : numpy.ndarray, shape (K, 2)
            Robot pairs whose bodies touch, from the backend.
        """
        report = self.report
        report.steps += 1
        if self.paused:
            return
        xmin, xmax, ymin, ymax = self._arena
        x, y = poses[0], poses[1]
        outside = (x < xmin) | (x > xmax) | (y < ymin) | (y > ymax)
        self._outside_steps += outside
        report.boundary_violations += int(outside.sum())
        report.boundary_steps += bool(outside.any())

        n = poses.shape[1]
        pairs = colliding_pairs(poses)
        violating = outside.copy()
        if len(pairs):
            report.collisions += len(pairs)
            events = np.bincount(pairs.ravel(), minlength=n)
            colliding = events > 0
            self._collision_steps += colliding
            self._collision_events += events
            violating |= colliding
        report.diameter_collisions += len(
            cKDTree(poses[:2].T).query_pairs(ROBOT_DIAMETER, output_type="ndarray")
        )
        touching = np.asarray(touching_pairs, dtype=np.int64).reshape(-1)
        if touching.size:
            violating |= np.bincount(touching, minlength=n) > 0
        report.body_contacts += len(touching_pairs)
        report.worst_robot_boundary_steps = int(self._outside_steps.max(initial=0))
        report.worst_robot_collision_steps = int(self._collision_steps.max(initial=0))
        report.worst_robot_collision_events = int(self._collision_events.max(initial=0))
        if np.any(violating):
            self._violation_steps += violating
            report.robot_violation_seconds = (self._violation_steps * self._time_step).tolist()

    def record_barrier_failure(self, message: str) -> None:
        """Count a certificate that braked; keep its first few messages."""
        if self.paused:
            return
        self.report.barrier_failures += 1
        if len(self.report.barrier_failure_messages) < 10:
            self.report.barrier_failure_messages.append(message)


def colliding_pairs(poses: np.ndarray) -> np.ndarray:
    """Pairs in collision by the testbed's definition.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)

    Returns
    -------
    numpy.ndarray of int, shape (K, 2)
        ``i < j`` for each pair whose check points are closer than ``COLLISION_DIAMETER``.
    """
    heading = np.vstack((np.cos(poses[2]), np.sin(poses[2])))
    points = (poses[:2] + COLLISION_CHECK_OFFSET * heading).T
    # The reference counts "closer or equal"; keep that edge.
    return cKDTree(points).query_pairs(COLLISION_DIAMETER, output_type="ndarray")
