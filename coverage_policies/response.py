"""Response runs: events appear, a robot drives to each on the emulated testbed, and back.

The paper measures response as ``||q - p_i|| / v_i`` (distance over top speed). Here a robot
really drives there on the chosen backend: `go_to_point` (turn in place, then drive forward at
its own top speed ``v_i``, never more), scaled so that the point ``projection_distance`` ahead
moves no faster than 0.2 m/s, through the rps 1.x unicycle barrier certificate with walls
(its turn-rate clip raised from pi to the testbed's 3.64 rad/s), scaled to the wheel limit.
Every event records the predicted time (from the responder's position at dispatch and from its
station) and the measured time to bring the robot's centre within ``capture_radius`` of the
event; `ResponseResult.ratios` is measured over predicted, `ResponseResult.departures` groups
them by cause (turning, barrier activity, walls).

The walls' barrier keeps the projected points half the safety radius (0.085 m) inside the
arena, so an event closer to a wall than about that may be out of reach: the responder then
gives up after ``give_up`` and the event is marked ``abandoned`` (never silently lost).

Robot states: *idle* (holding its station), *travelling* (to an event), *dwelling* (servicing
it for ``dwell`` seconds), *returning* (to its station, also when pushed off it while idle).
Idle and returning robots are free (a returning one not while on a deadlock detour, below).
Dispatch, at every control step, takes the waiting events first in, first out:

* ``rule="owner"``: the owner of the event's cell in the partition ``(kind, weights)`` of the
  stations goes if free; otherwise the free robot with the least ``||q - p_i|| / v_i`` from
  where it is (a hand-over).
* ``rule="fastest"``: the robot with the least ``||q - p_i|| / v_i`` over all robots from
  where they are is the owner; the least over the free robots responds.

With no free robot the event waits; ``waiting`` (dispatch minus arrival) is kept apart from
the travel time. ``arrival_times=None`` is single-event mode: each event appears only once the
previous one is served and every robot is idle on its station.

Deadlocks. A barrier certificate only removes the part of a command that would break a
constraint; when a mover's goal lies straight behind another robot (one holding its station
on the line, or a mover coming the other way), the blocked direction is the whole command and
the two sit head-on for ever, the mover creeping at a fraction of its speed (a known
equilibrium of barrier-certified navigation: the QP is collinear and has no sideways term).
Such a robot stayed *travelling* until ``give_up``, or *returning* (free) and was sent event
after event it then abandoned. The standard remedy is used: a mover (travelling or returning,
farther than ``capture_radius`` / `STATION_TOLERANCE` from its goal) that in `STALL_TIME`
came nearer its goal by less than `STALL_FRACTION` of what its speed allows (the certified
motion as driven, so a head-on creep and a mover shoving a pushed station-holder both count)
takes a detour by the right-hand rule: for ``DETOUR_REACH / v_i + DETOUR_SLACK`` seconds it
aims at the point `DETOUR_REACH` away, `DETOUR_ANGLE` to the right of its goal's direction
(`detour_point`; kept inside the walls by a margin the walls' barrier never acts in, to the
left if a wall leaves no room on the right), then heads for its goal again. Two robots meeting
head-on both turn right and pass each other; a robot holding its station is passed on its
left. No randomness: seeded runs stay bit-identical. A returning robot on a detour is not
free (it is not sent events while it cannot reach anything). ``ResponseResult.detours`` and
``return_detours`` count the steps spent on detours.

Layout: the robot states, `go_to_point` and `detour_point` are in
`coverage_policies.response_motion`, the per-robot and per-event records with one method a
phase in `coverage_policies.response_fleet`, `ResponseResult` and `summarize` in
`coverage_policies.response_result`; this module runs the loop and re-exports their public
names (`__all__`), so callers import everything from here as before.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.kinds import PartitionKind
from coverage_policies.partitions import owners_of_points, score_coefficients
from coverage_policies.response_fleet import EventLog, FleetState, ResponseRules
from coverage_policies.response_motion import (
    DEFAULT_DRIVE_ANGLE,
    DEFAULT_TURN_GAIN,
    DETOUR_ANGLE,
    DETOUR_REACH,
    DETOUR_SLACK,
    DWELL,
    HOLD_GAIN,
    IDLE,
    RETURN,
    STALL_FRACTION,
    STALL_TIME,
    STATION_TOLERANCE,
    TRAVEL,
    detour_point,
    go_to_point,
)
from coverage_policies.response_result import SUMMARY_KEYS, ResponseResult, Summary, summarize
from robotarium_sim.constants import (
    ARENA,
    BASE_LENGTH,
    MAX_ANGULAR_VELOCITY,
    MAX_LINEAR_VELOCITY,
    MAX_WHEEL_SPEED,
    TIME_STEP,
    WHEEL_RADIUS,
)
from robotarium_sim.validation import real

if TYPE_CHECKING:
    from robotarium_sim.robotarium import Robotarium
    from robotarium_sim.safety import SafetyReport

# Callers import from here also what lives in response_motion and response_result.
__all__ = [
    "DEFAULT_CAPTURE_RADIUS",
    "DEFAULT_DRIVE_ANGLE",
    "DEFAULT_DWELL",
    "DEFAULT_GIVE_UP",
    "DEFAULT_TURN_GAIN",
    "DETOUR_ANGLE",
    "DETOUR_REACH",
    "DETOUR_SLACK",
    "DWELL",
    "HOLD_GAIN",
    "IDLE",
    "RETURN",
    "STALL_FRACTION",
    "STALL_TIME",
    "STATION_TOLERANCE",
    "SUMMARY_KEYS",
    "TRAVEL",
    "ResponseResult",
    "Summary",
    "detour_point",
    "go_to_point",
    "poisson_arrivals",
    "run_response",
    "summarize",
]


#: Default capture radius (m): the robot's centre this close to the event counts as arrived.
DEFAULT_CAPTURE_RADIUS = 0.05
#: Default service time at an event, s.
DEFAULT_DWELL = 1.0
#: A responder gives up after ``factor * predicted + extra`` seconds of travel.
DEFAULT_GIVE_UP = (3.0, 10.0)


def poisson_arrivals(
    rate: float, count: int, rng: np.random.Generator | int, *, start: float = 0.0
) -> FloatArray:
    """Arrival times ``(count,)`` of a Poisson stream: seeded exponential gaps of mean 1/rate.

    Parameters
    ----------
    rate : events per second, > 0.
    count : number of events, >= 0.
    rng : Generator or integer seed.
    start : time of the stream's origin, s.
    """
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be finite and positive, got {rate!r}")
    if isinstance(count, bool) or not isinstance(count, (int, np.integer)) or count < 0:
        raise ValueError(f"count must be a nonnegative integer, got {count!r}")
    if rng is None:
        raise ValueError("rng must be a numpy.random.Generator or an integer seed, got None")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    return float(start) + np.cumsum(gen.exponential(1.0 / rate, int(count)))


def _check_inputs(
    poses: ArrayLike, speeds: ArrayLike, events: ArrayLike, arrival_times: ArrayLike | None
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
    x = np.array(poses, dtype=float)
    if x.ndim != 2 or x.shape[0] != 3 or x.shape[1] < 1 or not np.all(np.isfinite(x)):
        raise ValueError(f"poses must be finite with shape (3, N), N >= 1, got shape {x.shape}")
    n = x.shape[1]
    v = np.array(speeds, dtype=float)
    if v.shape != (n,) or not np.all(np.isfinite(v)) or np.any(v <= 0):
        raise ValueError(f"speeds must be finite and positive with shape ({n},), got {v!r}")
    if np.any(v > MAX_LINEAR_VELOCITY + 1e-12):
        raise ValueError(
            f"speeds must not exceed the GRITSbot limit {MAX_LINEAR_VELOCITY} m/s, got max "
            f"{v.max()!r}"
        )
    q = np.array(events, dtype=float)
    if q.ndim != 2 or q.shape[1] != 2 or not np.all(np.isfinite(q)):
        raise ValueError(f"events must be finite with shape (M, 2), got shape {q.shape}")
    if arrival_times is None:
        return x, v, q, None
    t = np.array(arrival_times, dtype=float)
    if t.shape != (q.shape[0],) or not np.all(np.isfinite(t)) or np.any(t < 0):
        raise ValueError(
            f"arrival_times must be finite, nonnegative, shape ({q.shape[0]},), got {t!r}"
        )
    if np.any(np.diff(t) < 0):
        raise ValueError("arrival_times must be nondecreasing")
    return x, v, q, t


def _positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    return real(name, value, positive=not allow_zero, nonnegative=allow_zero)


def _check_settings(
    capture_radius: float, dwell: float, max_time: float, give_up: tuple[float, float], rule: str
) -> tuple[float, float, float, tuple[float, float]]:
    capture_radius = _positive("capture_radius", capture_radius)
    dwell = _positive("dwell", dwell, allow_zero=True)
    max_time = _positive("max_time", max_time)
    if len(give_up) != 2:
        raise ValueError(f"give_up must be (factor, extra), got {give_up!r}")
    give_up = (_positive("give_up factor", give_up[0]), _positive("give_up extra", give_up[1]))
    if rule not in ("owner", "fastest"):
        raise ValueError(f"rule must be 'owner' or 'fastest', got {rule!r}")
    return capture_radius, dwell, max_time, give_up


def run_response(
    poses: ArrayLike,
    speeds: ArrayLike,
    events: ArrayLike,
    arrival_times: ArrayLike | None = None,
    *,
    kind: PartitionKind = "mw",
    weights: ArrayLike | None = None,
    rule: Literal["owner", "fastest"] = "owner",
    capture_radius: float = DEFAULT_CAPTURE_RADIUS,
    dwell: float = DEFAULT_DWELL,
    backend: Literal["pybullet", "kinematic"] = "pybullet",
    backend_options: Mapping[str, Any] | None = None,
    barrier_gain: float = 100.0,
    safety_radius: float = 0.12,
    projection_distance: float = 0.05,
    boundary_points: ArrayLike = ARENA,
    drive_angle: float = DEFAULT_DRIVE_ANGLE,
    turn_gain: float = DEFAULT_TURN_GAIN,
    give_up: tuple[float, float] = DEFAULT_GIVE_UP,
    max_time: float = 600.0,
    rate: float | None = None,
    rng: np.random.Generator | int | None = None,
    on_event: Callable[[int, int], None] | None = None,
    barrier_kind: Literal["unicycle_with_boundary", "body_safe"] = "unicycle_with_boundary",
    body_safe_options: Mapping[str, Any] | None = None,
) -> ResponseResult:
    """Serve ``events`` from the stations ``poses`` on the emulated Robotarium.

    Parameters
    ----------
    poses : (3, N) stations, e.g. a policy's final formation with headings.
    speeds : (N,) each robot's top speed v_i, m/s, at most 0.2 (the GRITSbot limit).
    events : (M, 2) event points.
    arrival_times : (M,) nondecreasing appearance times (a stream, see `poisson_arrivals`);
        None for single-event mode.
    kind, weights : the partition of the stations for ``rule="owner"`` (as in
        `score_coefficients`; ``kind="mw"`` defaults its weights to ``speeds``).
    rule : "owner" or "fastest", see the module docstring.
    capture_radius : arrival when the centre is this close to the event, m.
    dwell : service time at the event, s.
    backend, backend_options : the testbed's physics.
    barrier_gain, safety_radius, projection_distance, boundary_points : the unicycle barrier
        certificate with boundary (rps 1.x, ``magnitude_limit`` 0.2).
    drive_angle, turn_gain : the go-to-point law (`go_to_point`).
    give_up : ``(factor, extra)``: a responder not there after ``factor * predicted + extra``
        seconds abandons the event (``abandoned``) and returns; events the walls' barrier keeps
        out of reach (closer to a wall than about half the safety radius) end so.
    max_time : stop after this much simulated time, s; ``completed`` is then False.
    rate, rng : instead of ``arrival_times``, a Poisson stream of ``rate`` events per second
        drawn by `poisson_arrivals` from ``rng`` (required with ``rate``).
    on_event : called as ``on_event(served, M)`` each time an event is captured or abandoned
        (for progress); it does not change the run.
    barrier_kind : ``"unicycle_with_boundary"`` (default, above) or ``"body_safe"``:
        ``create_body_safe_unicycle_certificate`` with ``barrier_gain`` (its linear gain, 1/s)
        and the walls ``boundary_points`` (``safety_radius`` does not apply); the commands are
        scaled into the wheel and turn limits before it (curvature kept) and sent as
        certified.
    body_safe_options : further keywords of ``create_body_safe_unicycle_certificate``.

    The run is deterministic: same inputs, bit-identical result.
    """
    # Long for its keyword options and their documentation only: this checks them and builds
    # the records, the control loop is `_serve`, its phases are methods of `FleetState` and
    # `EventLog` (coverage_policies.response_fleet).
    from robotarium_sim.robotarium import Robotarium

    if rate is not None:
        if arrival_times is not None:
            raise ValueError("give either arrival_times or rate (a Poisson stream), not both")
        if rng is None:
            raise ValueError("rng is required with rate (seeded Poisson arrivals)")
        arrival_times = poisson_arrivals(rate, np.shape(events)[0], rng)
    stations, v, q, arrivals = _check_inputs(poses, speeds, events, arrival_times)
    n = stations.shape[1]
    capture_radius, dwell, max_time, give_up = _check_settings(
        capture_radius, dwell, max_time, give_up, rule
    )
    bounds = np.asarray(boundary_points, dtype=float)
    if bounds.shape != (4,):
        raise ValueError(f"boundary_points must be [xmin, xmax, ymin, ymax], got {bounds!r}")
    cell_owner = None
    if rule == "owner":
        a, b = score_coefficients(kind, n, v if (kind == "mw" and weights is None) else weights)
        cell_owner = owners_of_points(q, stations[:2].T, a, b)
    barrier, detour_margin = _certificate(
        barrier_kind,
        bounds,
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        projection_distance=projection_distance,
        body_safe_options=body_safe_options,
    )
    rules = ResponseRules(
        capture_radius=capture_radius,
        dwell=dwell,
        give_up=give_up,
        bounds=bounds,
        detour_margin=detour_margin,
        drive_angle=drive_angle,
        turn_gain=turn_gain,
        projection_distance=projection_distance,
    )
    fleet = FleetState.at_stations(stations, v, rules)
    log = EventLog.empty(q, arrivals, cell_owner)
    robotarium = Robotarium(
        n,
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=stations,
        backend=backend,
        backend_options=backend_options,
    )
    poses_read, steps, done, report = _serve(
        robotarium,
        fleet,
        log,
        barrier,
        body_safe=barrier_kind == "body_safe",
        max_steps=math.ceil(max_time / TIME_STEP),
        on_event=on_event,
    )
    return log.result(
        fleet,
        stations,
        poses_read,
        steps=steps,
        completed=done,
        safety=report,
        barrier_failures=barrier.failures,
    )


def _certificate(
    barrier_kind: str,
    bounds: FloatArray,
    *,
    barrier_gain: float,
    safety_radius: float,
    projection_distance: float,
    body_safe_options: Mapping[str, Any] | None,
) -> tuple[Any, float]:
    """The certificate of ``barrier_kind`` with the walls ``bounds`` ``(4,)``, and the margin
    inside the walls where no wall constraint can bind (for `detour_point`), m."""
    from robotarium_sim.utilities.barrier_certificates import (
        create_body_safe_unicycle_certificate,
        create_unicycle_barrier_certificate_with_boundary,
    )

    if barrier_kind not in ("unicycle_with_boundary", "body_safe"):
        raise ValueError(
            f"barrier_kind must be 'unicycle_with_boundary' or 'body_safe', got {barrier_kind!r}"
        )
    if barrier_kind == "body_safe":
        barrier = create_body_safe_unicycle_certificate(
            barrier_gain=barrier_gain,
            boundary_points=tuple(bounds),
            # Offline: the optimum every step, not a real-time iteration budget.
            max_iterations=None,
            **dict(body_safe_options or {}),
        )
        # Where no wall row can bind whatever the command: the covering centre (ahead of the
        # centre) is farther inside than the boundary margin plus the reach of one gain.
        margin = (
            barrier.boundary_margin
            + barrier.covering_offset
            + 2.0 * barrier.rim_limit / barrier.barrier_gain
        )
        return barrier, margin
    barrier = create_unicycle_barrier_certificate_with_boundary(
        barrier_gain=barrier_gain,
        safety_radius=safety_radius,
        projection_distance=projection_distance,
        magnitude_limit=MAX_LINEAR_VELOCITY,
        boundary_points=tuple(bounds),
        solver="osqp",  # the verified optimum, not the reference's early stop
    )
    # rps clips the certified turn rate to pi; the robots may turn at the testbed's limit, and
    # the barrier should not be charged with slowing every turn in place.
    barrier.angular_velocity_limit = MAX_ANGULAR_VELOCITY
    # Where the walls' barrier (projected points (safety_radius + projection_distance) / 2
    # inside) cannot stop a robot whose centre is heading there from any direction.
    return barrier, 0.5 * (safety_radius + projection_distance) + projection_distance


def _serve(
    robotarium: Robotarium,
    fleet: FleetState,
    log: EventLog,
    barrier: Any,
    *,
    body_safe: bool,
    max_steps: int,
    on_event: Callable[[int, int], None] | None,
) -> tuple[FloatArray, int, bool, SafetyReport]:
    """The control loop: every step read the poses, run the phases (see
    `coverage_policies.response_fleet`), certify and send the commands.

    Returns every pose read ``(steps + 1, 3, N)``, the steps taken, whether every event was
    served with every robot idle again, and the testbed's safety report.
    """
    from robotarium_sim.barriers.body_safe import scale_to_limits
    from robotarium_sim.drive import scale_to_wheel_limit

    ids = np.arange(fleet.speeds.shape[0])
    read: list[FloatArray] = []
    steps = 0
    with robotarium:
        while True:
            x = robotarium.get_poses()
            read.append(x)
            t = steps * TIME_STEP
            log.release(t, fleet.all_idle())
            fleet.arrive(x, t, log, on_event)
            fleet.finish_service(t)
            dist_station = fleet.settle(x)
            log.dispatch_waiting(fleet, x, t)
            done = log.finished() and fleet.all_idle()
            if done or steps >= max_steps:
                break
            dxu = fleet.command(x, log.points, steps, dist_station)
            if body_safe:
                # Into the limits first, so that the certificate's changes are its own.
                dxu = scale_to_limits(
                    dxu, BASE_LENGTH, WHEEL_RADIUS * MAX_WHEEL_SPEED, MAX_ANGULAR_VELOCITY
                )
            safe = barrier(dxu, x)
            fleet.advance_detours(x, log)
            log.record_travel(fleet, x, dxu, safe)
            # The body-safe certificate's answer is within the wheel limits by its constraints
            # (scaling it would void its guarantee); the rps one is scaled to them.
            robotarium.set_velocities(ids, safe if body_safe else scale_to_wheel_limit(safe))
            robotarium.step()
            steps += 1
        report = robotarium.safety_report
    return np.array(read), steps, done, report
