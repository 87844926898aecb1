"""The testbed's own safety checks, counted per simulator instance.

Definitions follow the Robotarium: a robot whose centre leaves the arena is a boundary
violation; two robots whose points ``COLLISION_CHECK_OFFSET`` ahead of their centres are
closer than ``COLLISION_DIAMETER`` collide; a commanded wheel speed over the limit is an
actuator violation (the command is then clipped). We add two physics-level counts the
reference cannot have: bodies touching in the physics engine, and barrier certificates that
had to brake, and starting violations: robots placed overlapping (by the release's collision
rule), at the same point, or outside the arena, found when the simulator is made
(:func:`starting_violations`; :class:`StartingPosesWarning` names them).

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
    starting_violations : int
        Pairs of robots that start overlapping by the release's collision rule (coinciding
        ones among them) plus robots that start outside the arena (:func:`starting_violations`).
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
    starting_violations: int = 0

    @property
    def ok(self) -> bool:
        """True when nothing the testbed would reject happened."""
        return not (
            self.boundary_violations
            or self.collisions
            or self.actuator_violations
            or self.body_contacts
            or self.barrier_failures
            or self.starting_violations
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

    def record_start(self, poses: np.ndarray, release: str = "v1") -> StartingViolations:
        """Check where the robots start, ``(3, N)``, by ``release``'s collision rule; count
        what is wrong in ``report.starting_violations`` and return it."""
        found = starting_violations(poses, release, self._arena)
        self.report.starting_violations += found.count
        return found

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


class StartingPosesWarning(RuntimeWarning):
    """Robots start where the testbed would not place them: two overlapping by the release's
    collision rule (or at the same point), or one outside the arena.

    Raised once when a simulator is made, naming the robots; the safety report counts them
    as ``starting_violations``.
    """


#: Centres closer than this (m) are at the same point.
COINCIDENT_DISTANCE = 1e-9


@dataclass(frozen=True)
class StartingViolations:
    """What is wrong with the poses robots start from.

    Attributes
    ----------
    coinciding : numpy.ndarray of int, shape (K, 2)
        Pairs ``i < j`` whose centres are at the same point.
    overlapping : numpy.ndarray of int, shape (L, 2)
        The other pairs in collision by the release's rule.
    outside : numpy.ndarray of int, shape (M,)
        Robots whose centre is outside the arena.
    rule : str
        The collision rule, in words.
    """

    coinciding: np.ndarray
    overlapping: np.ndarray
    outside: np.ndarray
    rule: str

    @property
    def count(self) -> int:
        """Violating pairs plus robots outside."""
        return len(self.coinciding) + len(self.overlapping) + len(self.outside)

    def message(self) -> str:
        """One line naming the robots (the first few of each kind)."""
        parts = []
        if len(self.coinciding):
            parts.append(f"robots {_pairs(self.coinciding)} start at the same point")
        if len(self.overlapping):
            parts.append(f"robots {_pairs(self.overlapping)} start overlapping ({self.rule})")
        if len(self.outside) == 1:
            parts.append(f"robot {int(self.outside[0])} starts outside the arena")
        elif len(self.outside):
            shown = ", ".join(str(i) for i in self.outside[:5].tolist())
            more = f" and {len(self.outside) - 5} more" if len(self.outside) > 5 else ""
            parts.append(f"robots {shown}{more} start outside the arena")
        return f"{'; '.join(parts)}; the safety report counts {self.count} starting violation(s)"


def starting_violations(
    poses: np.ndarray,
    release: str = "v1",
    arena: tuple[float, float, float, float] = ARENA,
) -> StartingViolations:
    """Pairs that start coinciding or overlapping and robots that start outside the arena.

    Parameters
    ----------
    poses : numpy.ndarray, shape (3, N)
    release : {"classic", "v1", "v2"}
        Whose collision rule: the classic simulator's (centres at most ``ROBOT_DIAMETER``
        apart) or the later releases' (:func:`colliding_pairs`).
    arena : tuple of float
        ``(xmin, xmax, ymin, ymax)``.
    """
    if release == "classic":
        pairs = cKDTree(poses[:2].T).query_pairs(ROBOT_DIAMETER, output_type="ndarray")
        rule = f"centres within {ROBOT_DIAMETER} m"
    else:
        pairs = colliding_pairs(poses)
        rule = f"points {COLLISION_CHECK_OFFSET} m ahead closer than {COLLISION_DIAMETER} m"
    pairs = pairs[np.lexsort((pairs[:, 1], pairs[:, 0]))] if len(pairs) else pairs.reshape(0, 2)
    gaps = np.hypot(*(poses[:2, pairs[:, 0]] - poses[:2, pairs[:, 1]]))
    same = gaps <= COINCIDENT_DISTANCE
    xmin, xmax, ymin, ymax = arena
    x, y = poses[0], poses[1]
    outside = np.flatnonzero((x < xmin) | (x > xmax) | (y < ymin) | (y > ymax))
    return StartingViolations(
        coinciding=pairs[same].astype(np.int64),
        overlapping=pairs[~same].astype(np.int64),
        outside=outside.astype(np.int64),
        rule=rule,
    )


def _pairs(pairs: np.ndarray, most: int = 5) -> str:
    """``"0 and 1, 2 and 5"`` for the first ``most`` pairs ``(K, 2)``, and how many more."""
    text = ", ".join(f"{i} and {j}" for i, j in pairs[:most].tolist())
    return text + (f", and {len(pairs) - most} more pair(s)" if len(pairs) > most else "")
