"""The records a response run updates every control step, and its phases as their methods.

`FleetState` holds the robots (N): state, task, service clock, stall window and detour;
`EventLog` holds the events (M): release, dispatch, capture or abandonment, and what the
responder met on its way. Each control step, the loop of
`coverage_policies.response.run_response` reads the poses and calls, in this order,
`EventLog.release`, `FleetState.arrive`, `FleetState.finish_service`, `FleetState.settle`,
`EventLog.dispatch_waiting` and, the run not over, `FleetState.command` (goals,
`FleetState.detect_stalls`, the go-to-point law), the certificate, `FleetState.advance_detours`
and `EventLog.record_travel`. The rules themselves are in the docstring of
`coverage_policies.response`.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.response_motion import (
    DETOUR_REACH,
    DETOUR_SLACK,
    DWELL,
    IDLE,
    RETURN,
    STALL_FRACTION,
    STALL_TIME,
    STATION_TOLERANCE,
    TRAVEL,
    detour_point,
    go_to_point,
)
from coverage_policies.response_result import ResponseResult
from robotarium_sim.constants import MAX_LINEAR_VELOCITY, TIME_STEP

if TYPE_CHECKING:
    from robotarium_sim.safety import SafetyReport


@dataclass(frozen=True)
class ResponseRules:
    """The fixed settings of one response run (see `run_response` for their meaning).

    Attributes
    ----------
    capture_radius : arrival distance, m.
    dwell : service time, s.
    give_up : ``(factor, extra)`` of the abandonment time ``factor * predicted + extra``, s.
    bounds : (4,) walls ``[xmin, xmax, ymin, ymax]``, m.
    detour_margin : how far inside the walls detour points are kept, m.
    drive_angle, turn_gain : the go-to-point law (`go_to_point`).
    projection_distance : the certificate's projection distance, m (the command's projected
        point is capped at `MAX_LINEAR_VELOCITY`).
    """

    capture_radius: float
    dwell: float
    give_up: tuple[float, float]
    bounds: FloatArray
    detour_margin: float
    drive_angle: float
    turn_gain: float
    projection_distance: float


@dataclass(eq=False)
class FleetState:
    """Per-robot state of a response run (N robots), updated in place by its phase methods.

    Attributes
    ----------
    stations : (2, N) station positions, m.
    speeds : (N,) top speeds v_i, m/s.
    rules : the run's settings.
    state : (N,) `IDLE`, `TRAVEL`, `DWELL` or `RETURN`.
    task : (N,) event being travelled to or serviced (-1: none).
    dwell_end : (N,) when the service ends, s.
    window_start : (N,) step the stall window began (-1: none).
    window_distance : (N,) distance to the goal then, m.
    detour_left : (N,) steps left on a detour (0: none).
    detour_goal : (2, N) the detour points, m.
    detour_steps : (N,) length of a detour, ``ceil((DETOUR_REACH / v_i + DETOUR_SLACK) / dt)``.
    return_detours : steps spent on detours while returning (all robots).
    """

    stations: FloatArray
    speeds: FloatArray
    rules: ResponseRules
    state: IntArray
    task: IntArray
    dwell_end: FloatArray
    window_start: IntArray
    window_distance: FloatArray
    detour_left: IntArray
    detour_goal: FloatArray
    detour_steps: IntArray
    return_detours: int = 0

    @classmethod
    def at_stations(
        cls, stations: FloatArray, speeds: FloatArray, rules: ResponseRules
    ) -> FleetState:
        """Every robot idle on its station ``stations`` ``(2, N)`` (or ``(3, N)`` poses)."""
        n = speeds.shape[0]
        return cls(
            stations=stations[:2],
            speeds=speeds,
            rules=rules,
            state=np.full(n, IDLE),
            task=np.full(n, -1, dtype=np.intp),
            dwell_end=np.zeros(n),
            window_start=np.full(n, -1, dtype=np.intp),
            window_distance=np.zeros(n),
            detour_left=np.zeros(n, dtype=np.intp),
            detour_goal=np.zeros((2, n)),
            detour_steps=np.ceil((DETOUR_REACH / speeds + DETOUR_SLACK) / TIME_STEP).astype(
                np.intp
            ),
        )

    def all_idle(self) -> bool:
        """True when every robot is idle."""
        return bool(np.all(self.state == IDLE))

    def free(self) -> IntArray:
        """Robots that may be sent: idle, or returning and not on a detour."""
        return np.flatnonzero(
            (self.state == IDLE) | ((self.state == RETURN) & (self.detour_left == 0))
        )

    def arrive(
        self,
        x: FloatArray,
        t: float,
        log: EventLog,
        on_event: Callable[[int, int], None] | None = None,
    ) -> None:
        """Travellers at ``t`` with poses ``x`` ``(3, N)``: capture (start the service) or,
        after the give-up time, abandon (return); ``on_event(served, M)`` after each."""
        capture_radius, give_up = self.rules.capture_radius, self.rules.give_up
        q = log.points
        for i in np.flatnonzero(self.state == TRAVEL):
            j = self.task[i]
            if math.hypot(q[j, 0] - x[0, i], q[j, 1] - x[1, i]) <= capture_radius:
                log.capture[j] = t
                self.state[i], self.dwell_end[i] = DWELL, t + self.rules.dwell
                log.served += 1
            elif t - log.dispatch[j] > give_up[0] * log.predicted[j] + give_up[1]:
                log.abandoned[j], log.abandon_times[j] = True, t
                self.state[i], self.task[i] = RETURN, -1
                log.served += 1
            else:
                continue
            self.window_start[i], self.detour_left[i] = -1, 0  # a new goal: any detour is over
            if on_event is not None:
                on_event(log.served, log.points.shape[0])

    def finish_service(self, t: float) -> None:
        """Robots whose service ended by ``t`` return to their stations."""
        for i in np.flatnonzero((self.state == DWELL) & (self.dwell_end <= t + 1e-12)):
            self.state[i], self.task[i] = RETURN, -1

    def settle(self, x: FloatArray) -> FloatArray:
        """Returning robots home are idle; idle ones pushed off their stations return.

        Returns the ``(N,)`` distances of the robots at ``x`` ``(3, N)`` to their stations.
        """
        dist_station = np.hypot(x[0] - self.stations[0], x[1] - self.stations[1])
        home = (self.state == RETURN) & (dist_station <= STATION_TOLERANCE)
        self.state[home] = IDLE
        self.window_start[home], self.detour_left[home] = -1, 0
        # An idle robot pushed off its station (by the barrier, for a passing robot) is
        # returning: it may stall and detour like any mover, and the run is not over (nor the
        # next single event released) until it is home.
        self.state[(self.state == IDLE) & (dist_station > STATION_TOLERANCE)] = RETURN
        return dist_station

    def send(self, r: int, j: int) -> None:
        """Robot ``r`` travels to event ``j`` (a new goal: a fresh stall window, no detour)."""
        self.state[r], self.task[r] = TRAVEL, j
        self.window_start[r], self.detour_left[r] = -1, 0

    def goals(self, points: FloatArray) -> tuple[FloatArray, NDArray[np.bool_]]:
        """Goals ``(2, N)``: the events ``points`` ``(M, 2)`` for travellers, the stations for
        the rest; and the ``(N,)`` travellers."""
        goals = self.stations.copy()
        on_task = self.state == TRAVEL
        goals[:, on_task] = points[self.task[on_task]].T
        return goals, on_task

    def detect_stalls(
        self, x: FloatArray, goals: FloatArray, on_task: NDArray[np.bool_], step: int
    ) -> None:
        """At control step ``step``, a mover (travelling or returning, not on a detour) whose
        stall window of `STALL_TIME` is over starts a detour to `detour_point` if it came
        nearer its goal ``goals`` ``(2, N)`` by less than `STALL_FRACTION` of what its speed
        allowed; otherwise its window starts again. Non-movers have no window."""
        mover = (on_task | (self.state == RETURN)) & ~(self.detour_left > 0)
        left = np.hypot(goals[0] - x[0], goals[1] - x[1])
        tolerance = np.where(on_task, self.rules.capture_radius, STATION_TOLERANCE)
        stall_steps = round(STALL_TIME / TIME_STEP)
        self.window_start[~mover] = -1
        for i in np.flatnonzero(mover):
            if self.window_start[i] < 0:
                self.window_start[i], self.window_distance[i] = step, left[i]
            elif step - self.window_start[i] >= stall_steps:
                start = self.window_distance[i]
                reach = min(self.speeds[i] * STALL_TIME, max(start - tolerance[i], 0.0))
                if start - left[i] < STALL_FRACTION * reach:
                    self.detour_goal[:, i] = detour_point(
                        x[:2, i], goals[:, i].copy(), self.rules.bounds, self.rules.detour_margin
                    )
                    self.detour_left[i], self.window_start[i] = self.detour_steps[i], -1
                else:
                    self.window_start[i], self.window_distance[i] = step, left[i]

    def command(
        self, x: FloatArray, points: FloatArray, step: int, dist_station: FloatArray
    ) -> FloatArray:
        """Unicycle commands ``(2, N)`` at step ``step`` before the certificate: events
        ``points`` ``(M, 2)`` for travellers, detour points for robots on a detour (after
        `detect_stalls`), stations for the rest (held gently), zero while servicing or idle
        within `STATION_TOLERANCE` (``dist_station`` ``(N,)`` from `settle`); the projected
        point capped at `MAX_LINEAR_VELOCITY` (curvature kept)."""
        rules = self.rules
        goals, on_task = self.goals(points)
        self.detect_stalls(x, goals, on_task, step)
        on_detour = self.detour_left > 0
        goals[:, on_detour] = self.detour_goal[:, on_detour]
        # Travel and detours at full speed; hold (and return) gently.
        slow = np.where(on_task | on_detour, 0.0, np.inf)
        dxu = go_to_point(
            x,
            goals,
            self.speeds,
            drive_angle=rules.drive_angle,
            turn_gain=rules.turn_gain,
            slow_radius=slow,
        )
        dxu[:, self.state == DWELL] = 0.0
        dxu[:, (self.state == IDLE) & (dist_station <= STATION_TOLERANCE)] = 0.0
        # The certificate caps the projected point's speed at its magnitude limit; doing it
        # here first (curvature kept) leaves only real constraint changes to the barrier.
        point_speed = np.hypot(dxu[0], rules.projection_distance * dxu[1])
        dxu *= MAX_LINEAR_VELOCITY / np.maximum(point_speed, MAX_LINEAR_VELOCITY)
        return dxu

    def advance_detours(self, x: FloatArray, log: EventLog) -> None:
        """Count one detour step for each robot on a detour (on its event's ``detours``, or
        `return_detours`), and end a detour whose point is within the capture radius of the
        robot at ``x`` ``(3, N)`` or whose time is up."""
        for i in np.flatnonzero(self.detour_left > 0):
            if self.state[i] == TRAVEL:
                log.detours[self.task[i]] += 1
            else:
                self.return_detours += 1
            near = math.hypot(*(self.detour_goal[:, i] - x[:2, i])) <= self.rules.capture_radius
            self.detour_left[i] = 0 if near else self.detour_left[i] - 1


@dataclass(eq=False)
class EventLog:
    """Per-event log of a response run (M events), filled in place by its phase methods.

    Attributes
    ----------
    points : (M, 2) event points, m.
    arrivals : (M,) appearance times of a stream, s (None: single-event mode).
    cell_owner : (M,) owner of each event's cell (None: the fastest robot owns it).
    released, dispatch, capture, abandon_times : (M,) when each event appeared, was sent,
        captured, given up, s (NaN: not yet).
    responders, owners : (M,) robot sent and robot the rule names (-1: none).
    predicted, from_station : (M,) ``||q - p_r|| / v_r`` from the responder's position at
        dispatch and from its station, s.
    heading : (M,) |heading error| of the responder at dispatch, rad.
    barrier_steps, detours : (M,) travel steps the barrier changed the responder's command,
        and spent on a detour.
    abandoned : (M,) True when the responder gave up.
    clearance : (M,) least centre distance from the responder to another robot, m.
    queue : released events waiting for a robot, first in first out.
    next_event : first event not yet released.
    served : events captured or abandoned.
    """

    points: FloatArray
    arrivals: FloatArray | None
    cell_owner: IntArray | None
    released: FloatArray
    dispatch: FloatArray
    capture: FloatArray
    abandon_times: FloatArray
    responders: IntArray
    owners: IntArray
    predicted: FloatArray
    from_station: FloatArray
    heading: FloatArray
    barrier_steps: IntArray
    detours: IntArray
    abandoned: NDArray[np.bool_]
    clearance: FloatArray
    queue: deque[int] = field(default_factory=deque)
    next_event: int = 0
    served: int = 0

    @classmethod
    def empty(
        cls, points: FloatArray, arrivals: FloatArray | None, cell_owner: IntArray | None
    ) -> EventLog:
        """Nothing released yet for the events ``points`` ``(M, 2)``."""
        m = points.shape[0]
        nan = np.full(m, np.nan)
        return cls(
            points=points,
            arrivals=arrivals,
            cell_owner=cell_owner,
            released=np.full(m, np.nan) if arrivals is None else arrivals.copy(),
            dispatch=nan.copy(),
            capture=nan.copy(),
            abandon_times=nan.copy(),
            responders=np.full(m, -1, dtype=np.intp),
            owners=np.full(m, -1, dtype=np.intp),
            predicted=nan.copy(),
            from_station=nan.copy(),
            heading=nan.copy(),
            barrier_steps=np.zeros(m, dtype=np.intp),
            detours=np.zeros(m, dtype=np.intp),
            abandoned=np.zeros(m, dtype=bool),
            clearance=np.full(m, np.inf),
        )

    def release(self, t: float, all_idle: bool) -> None:
        """Queue the events due at ``t``: a stream by its clock; in single-event mode the
        next one when nothing waits and every robot is idle (``all_idle``)."""
        m = self.points.shape[0]
        if self.arrivals is not None:
            while self.next_event < m and self.arrivals[self.next_event] <= t:
                self.queue.append(self.next_event)
                self.next_event += 1
        elif self.next_event < m and not self.queue and all_idle:
            self.released[self.next_event] = t
            self.queue.append(self.next_event)
            self.next_event += 1

    def dispatch_waiting(self, fleet: FleetState, x: FloatArray, t: float) -> None:
        """Send robots at ``t`` (poses ``x`` ``(3, N)``) to the waiting events, first in first
        out, while any is free: the owner if free, else the free robot with the least
        ``||q - p_i|| / v_i``."""
        q, v, station_xy = self.points, fleet.speeds, fleet.stations
        while self.queue:
            free = fleet.free()
            if free.size == 0:
                break
            j = self.queue.popleft()
            travel = np.hypot(q[j, 0] - x[0], q[j, 1] - x[1]) / v
            owner = (
                int(self.cell_owner[j]) if self.cell_owner is not None else int(np.argmin(travel))
            )
            r = owner if owner in free else int(free[np.argmin(travel[free])])
            self.owners[j], self.responders[j], self.dispatch[j] = owner, r, t
            self.predicted[j] = travel[r]
            self.from_station[j] = (
                math.hypot(q[j, 0] - station_xy[0, r], q[j, 1] - station_xy[1, r]) / v[r]
            )
            bearing = math.atan2(q[j, 1] - x[1, r], q[j, 0] - x[0, r]) - x[2, r]
            self.heading[j] = abs((bearing + math.pi) % (2 * math.pi) - math.pi)
            fleet.send(r, j)

    def finished(self) -> bool:
        """True when every event was released, none waits, and every one was served."""
        m = self.points.shape[0]
        return self.next_event == m and not self.queue and self.served == m

    def record_travel(
        self, fleet: FleetState, x: FloatArray, dxu: FloatArray, safe: FloatArray
    ) -> None:
        """For each traveller at ``x`` ``(3, N)``: a barrier step on its event when the
        certified ``safe`` ``(2, N)`` differs from the command ``dxu`` by over 1e-6, and its
        least distance to another robot."""
        n = x.shape[1]
        for i in np.flatnonzero(fleet.state == TRAVEL):
            j = fleet.task[i]
            if np.max(np.abs(safe[:, i] - dxu[:, i])) > 1e-6:
                self.barrier_steps[j] += 1
            if n > 1:
                others = np.hypot(x[0] - x[0, i], x[1] - x[1, i])
                others[i] = np.inf
                self.clearance[j] = min(self.clearance[j], float(others.min()))

    def result(
        self,
        fleet: FleetState,
        stations: FloatArray,
        poses: FloatArray,
        *,
        steps: int,
        completed: bool,
        safety: SafetyReport,
        barrier_failures: int,
    ) -> ResponseResult:
        """The `ResponseResult` of the run that filled this log and ``fleet``, from the
        stations ``(3, N)`` and every pose read ``(steps + 1, 3, N)``."""
        q, v, bounds = self.points, fleet.speeds, fleet.rules.bounds
        capture_radius = fleet.rules.capture_radius
        v_at = np.where(self.responders >= 0, v[np.maximum(self.responders, 0)], np.nan)
        gaps = [q[:, 0] - bounds[0], bounds[1] - q[:, 0], q[:, 1] - bounds[2], bounds[3] - q[:, 1]]
        return ResponseResult(
            events=q,
            arrival_times=self.released,
            dispatch_times=self.dispatch,
            capture_times=self.capture,
            responders=self.responders,
            owners=self.owners,
            handed_over=(self.responders >= 0) & (self.responders != self.owners),
            abandoned=self.abandoned,
            predicted=self.predicted,
            predicted_from_station=self.from_station,
            predicted_to_capture=np.maximum(self.predicted - capture_radius / v_at, 0.0),
            measured=self.capture - self.dispatch,
            waiting=self.dispatch - self.released,
            heading_error=self.heading,
            barrier_steps=self.barrier_steps,
            min_clearance=self.clearance,
            wall_distance=np.min(np.abs(np.stack(gaps)), axis=0),
            stations=stations,
            speeds=v,
            poses=poses,
            steps=steps,
            dt=TIME_STEP,
            completed=completed,
            safety=safety,
            barrier_failures=barrier_failures,
            capture_radius=capture_radius,
            abandon_times=self.abandon_times,
            detours=self.detours,
            return_detours=fleet.return_detours,
        )
