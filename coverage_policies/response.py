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
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coverage_policies.array_types import FloatArray, IntArray
from coverage_policies.kinds import PartitionKind
from coverage_policies.partitions import owners_of_points, score_coefficients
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
    from robotarium_sim.safety import SafetyReport


#: Keys of `summarize`.
SUMMARY_KEYS = ("count", "mean", "median", "p5", "p95", "min", "max")
Summary = dict[str, float]

#: Robot states.
IDLE, TRAVEL, DWELL, RETURN = 0, 1, 2, 3

#: Default capture radius (m): the robot's centre this close to the event counts as arrived.
DEFAULT_CAPTURE_RADIUS = 0.05
#: Default service time at an event, s.
DEFAULT_DWELL = 1.0
#: A returning robot this close to its station (m) is idle again; an idle one pushed farther
#: than this is returning again and drives back.
STATION_TOLERANCE = 0.02
#: Heading error (rad) beyond which the robot turns in place instead of driving.
DEFAULT_DRIVE_ANGLE = math.pi / 8
#: Turn-rate gain of the go-to-point law, 1/s (saturates at the turn limit above ~0.9 rad).
DEFAULT_TURN_GAIN = 4.0
#: A responder gives up after ``factor * predicted + extra`` seconds of travel.
DEFAULT_GIVE_UP = (3.0, 10.0)
#: Speed gain near a station (holding), 1/s.
HOLD_GAIN = 2.0
#: A mover is stalled when, over a window of `STALL_TIME`, it came nearer its goal by less
#: than this fraction of ``min(v_i STALL_TIME, distance left)`` (head-on, the certificate lets
#: it creep at a few percent; a turn in place (at most 0.86 s) still leaves over half).
STALL_FRACTION = 0.25
#: The stall window, s: longer than the barrier's slowing while two robots pass each other,
#: short against the travel times (seconds to tens of seconds).
STALL_TIME = 2.0
#: Detour heading: this far right of the goal's direction, rad (steep enough to leave the line
#: of the blocker, shallow enough to keep most of the progress).
DETOUR_ANGLE = math.pi / 3
#: Distance of the detour point, m: about one safety diameter of the projected points
#: (2 x 0.085 m), so the robot gets beside the blocker, not just off the line.
DETOUR_REACH = 0.25
#: Extra detour time on top of ``DETOUR_REACH / v_i``, s: the turn in place towards the detour
#: point (at most pi / 3.64 rad/s) and the wheel spin-up.
DETOUR_SLACK = 1.0


@dataclass(frozen=True, eq=False)
class ResponseResult:
    """Per-event log of a response run (M events, N robots).

    Attributes
    ----------
    events : (M, 2) event points, m.
    arrival_times : (M,) when each event appeared, s (single-event mode: when it was released).
    dispatch_times : (M,) when a robot was sent, s (NaN if never).
    capture_times : (M,) when the responder's centre came within ``capture_radius``, s (NaN if
        never).
    responders : (M,) robot sent (-1 if none).
    owners : (M,) the robot the rule names first (owner of the cell, or fastest overall).
    handed_over : (M,) True when the responder is not the owner (the owner was busy).
    abandoned : (M,) True when the responder gave up (see ``give_up`` of `run_response`).
    predicted : (M,) ``||q - p_r|| / v_r`` from the responder's position at dispatch, s.
    predicted_from_station : (M,) the same from the responder's station, s.
    predicted_to_capture : (M,) ``max(||q - p_r|| - capture_radius, 0) / v_r`` from the
        position at dispatch: the straight drive at top speed to the capture circle, s.
    measured : (M,) capture minus dispatch time, s.
    waiting : (M,) dispatch minus arrival time, s.
    heading_error : (M,) |heading error| of the responder towards the event at dispatch, rad.
    barrier_steps : (M,) travel steps in which the barrier changed the responder's command.
    min_clearance : (M,) least centre distance from the responder to another robot during
        travel, m (inf for one robot).
    wall_distance : (M,) distance of the event to the nearest wall of ``boundary``, m.
    stations : (3, N) the stations (starting poses).
    speeds : (N,) top speeds used, m/s.
    poses : (steps + 1, 3, N) every pose read.
    steps, dt : control steps taken and their length, s.
    completed : True when every event was served and every robot is idle on its station again.
    safety : the testbed's `SafetyReport` at the end.
    barrier_failures : certificate calls that braked.
    capture_radius : the capture radius used, m.
    abandon_times : (M,) when the responder gave up, s (NaN if it did not).
    detours : (M,) steps the responder spent on a deadlock detour while travelling to the event
        (see the module docstring).
    return_detours : steps spent on detours while returning to a station (all robots).
    """

    events: FloatArray
    arrival_times: FloatArray
    dispatch_times: FloatArray
    capture_times: FloatArray
    responders: IntArray
    owners: IntArray
    handed_over: NDArray[np.bool_]
    abandoned: NDArray[np.bool_]
    predicted: FloatArray
    predicted_from_station: FloatArray
    predicted_to_capture: FloatArray
    measured: FloatArray
    waiting: FloatArray
    heading_error: FloatArray
    barrier_steps: IntArray
    min_clearance: FloatArray
    wall_distance: FloatArray
    stations: FloatArray
    speeds: FloatArray
    poses: FloatArray
    steps: int
    dt: float
    completed: bool
    safety: SafetyReport
    barrier_failures: int
    capture_radius: float
    abandon_times: FloatArray
    detours: IntArray
    return_detours: int

    @property
    def captured(self) -> NDArray[np.bool_]:
        """(M,) events a robot reached."""
        return np.isfinite(self.capture_times)

    @property
    def ratios(self) -> FloatArray:
        """(M,) measured / predicted travel time (NaN where not captured or predicted is 0)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.predicted > 0, self.measured / self.predicted, np.nan)

    @property
    def capture_ratios(self) -> FloatArray:
        """(M,) measured / `predicted_to_capture` (NaN where not captured or that is 0): the
        excess over a straight drive at top speed, the capture radius taken off."""
        with np.errstate(divide="ignore", invalid="ignore"):
            p = self.predicted_to_capture
            return np.where(p > 0, self.measured / p, np.nan)

    def ratio_summary(self, which: Literal["ratios", "capture_ratios"] = "ratios") -> Summary:
        """`summarize` of the finite `ratios` (or `capture_ratios`)."""
        if which not in ("ratios", "capture_ratios"):
            raise ValueError(f"which must be 'ratios' or 'capture_ratios', got {which!r}")
        return summarize(getattr(self, which))

    def departures(
        self,
        *,
        turn_angle: float = math.pi / 2,
        barrier_steps: int = 10,
        wall_distance: float = 0.2,
    ) -> dict[str, Summary]:
        """Where measured departs from predicted: `summarize` of the ratios by group.

        Groups (an event can be in several): ``"turn"`` heading error at dispatch above
        ``turn_angle`` and ``"ahead"`` below ``turn_angle / 2``; ``"barrier"`` the barrier
        changed the responder's command in more than ``barrier_steps`` steps and
        ``"clear"`` in none; ``"wall"`` the event within ``wall_distance`` of a wall;
        ``"detour"`` the responder took a deadlock detour on its way; ``"all"``.
        """
        r = self.ratios
        groups = {
            "all": np.ones(r.shape, dtype=bool),
            "ahead": self.heading_error < turn_angle / 2,
            "turn": self.heading_error > turn_angle,
            "clear": self.barrier_steps == 0,
            "barrier": self.barrier_steps > barrier_steps,
            "wall": self.wall_distance < wall_distance,
            "detour": self.detours > 0,
        }
        return {name: summarize(r[mask]) for name, mask in groups.items()}


def summarize(values: ArrayLike) -> Summary:
    """Count, mean, median, 5th and 95th percentile, min and max of the finite ``values``
    (NaN statistics, count 0, when there are none)."""
    a = np.asarray(values, dtype=float).reshape(-1)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {k: (0.0 if k == "count" else math.nan) for k in SUMMARY_KEYS}
    return {
        "count": float(a.size),
        "mean": float(a.mean()),
        "median": float(np.median(a)),
        "p5": float(np.percentile(a, 5)),
        "p95": float(np.percentile(a, 95)),
        "min": float(a.min()),
        "max": float(a.max()),
    }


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


def go_to_point(
    poses: FloatArray,
    goals: FloatArray,
    speeds: FloatArray,
    *,
    drive_angle: float = DEFAULT_DRIVE_ANGLE,
    turn_gain: float = DEFAULT_TURN_GAIN,
    slow_radius: FloatArray | None = None,
) -> FloatArray:
    """Turn-then-drive unicycle law ``[v; w]`` ``(2, N)`` towards ``goals`` ``(2, N)``.

    ``w = clip(turn_gain * e, +-MAX_ANGULAR_VELOCITY)`` with ``e`` the heading error; ``v = 0``
    while ``|e| > drive_angle`` (turn in place), else ``v = s_i cos(e)`` with
    ``s_i = speeds_i``, or ``min(speeds_i, HOLD_GAIN d_i)`` within ``slow_radius_i`` of the
    goal (used for holding stations). Forward only: a goal behind costs the turn.
    """
    error = goals - poses[:2]
    d = np.hypot(error[0], error[1])
    e = np.arctan2(error[1], error[0]) - poses[2]
    e = (e + np.pi) % (2 * np.pi) - np.pi
    w = np.clip(turn_gain * e, -MAX_ANGULAR_VELOCITY, MAX_ANGULAR_VELOCITY)
    s = speeds.copy()
    if slow_radius is not None:
        s = np.where(d < slow_radius, np.minimum(speeds, HOLD_GAIN * d), speeds)
    v = np.where(np.abs(e) > drive_angle, 0.0, s * np.cos(e))
    return np.vstack((v, w))


def detour_point(
    position: FloatArray,
    goal: FloatArray,
    bounds: FloatArray,
    margin: float,
    *,
    angle: float = DETOUR_ANGLE,
    reach: float = DETOUR_REACH,
) -> FloatArray:
    """The right-hand-rule detour point ``(2,)`` of a robot at ``position`` ``(2,)`` blocked on
    its way to ``goal`` ``(2,)``.

    ``reach`` metres from ``position`` in the goal's direction turned ``angle`` clockwise,
    clipped to the walls ``bounds`` ``[xmin, xmax, ymin, ymax]`` moved ``margin`` inwards. If
    clipping leaves less than half its sideways offset ``reach sin(angle)`` (a wall on the
    right), the mirror point on the left is taken instead (or, both cut, the one farther off
    the line).
    """
    d = goal - position
    base = math.atan2(d[1], d[0])
    lo = np.array([bounds[0] + margin, bounds[2] + margin])
    hi = np.array([bounds[1] - margin, bounds[3] - margin])
    points, offsets = [], []
    for side in (-1.0, 1.0):  # right first, then left
        a = base + side * angle
        point = np.clip(position + reach * np.array([math.cos(a), math.sin(a)]), lo, hi)
        e = point - position
        offset = side * (math.cos(base) * e[1] - math.sin(base) * e[0])  # off the line, m
        if offset >= 0.5 * reach * math.sin(angle):
            return point
        points.append(point)
        offsets.append(offset)
    return points[int(np.argmax(offsets))]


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
    from robotarium_sim.barriers.body_safe import scale_to_limits
    from robotarium_sim.drive import scale_to_wheel_limit
    from robotarium_sim.robotarium import Robotarium
    from robotarium_sim.utilities.barrier_certificates import (
        create_body_safe_unicycle_certificate,
        create_unicycle_barrier_certificate_with_boundary,
    )

    if rate is not None:
        if arrival_times is not None:
            raise ValueError("give either arrival_times or rate (a Poisson stream), not both")
        if rng is None:
            raise ValueError("rng is required with rate (seeded Poisson arrivals)")
        arrival_times = poisson_arrivals(rate, np.shape(events)[0], rng)
    stations, v, q, arrivals = _check_inputs(poses, speeds, events, arrival_times)
    n, m = stations.shape[1], q.shape[0]
    capture_radius = _positive("capture_radius", capture_radius)
    dwell = _positive("dwell", dwell, allow_zero=True)
    max_time = _positive("max_time", max_time)
    if len(give_up) != 2:
        raise ValueError(f"give_up must be (factor, extra), got {give_up!r}")
    give_up = (_positive("give_up factor", give_up[0]), _positive("give_up extra", give_up[1]))
    if rule not in ("owner", "fastest"):
        raise ValueError(f"rule must be 'owner' or 'fastest', got {rule!r}")
    bounds = np.asarray(boundary_points, dtype=float)
    if bounds.shape != (4,):
        raise ValueError(f"boundary_points must be [xmin, xmax, ymin, ymax], got {bounds!r}")
    cell_owner = np.empty(0, dtype=np.intp)
    if rule == "owner":
        a, b = score_coefficients(kind, n, v if (kind == "mw" and weights is None) else weights)
        cell_owner = owners_of_points(q, stations[:2].T, a, b)
    if barrier_kind not in ("unicycle_with_boundary", "body_safe"):
        raise ValueError(
            f"barrier_kind must be 'unicycle_with_boundary' or 'body_safe', got {barrier_kind!r}"
        )
    body_safe = barrier_kind == "body_safe"
    barrier: Any
    if body_safe:
        barrier = create_body_safe_unicycle_certificate(
            barrier_gain=barrier_gain,
            boundary_points=tuple(bounds),
            **dict(body_safe_options or {}),
        )
        # Where no wall row can bind whatever the command: the covering centre (ahead of the
        # centre) is farther inside than the boundary margin plus the reach of one gain.
        detour_margin = (
            barrier.boundary_margin
            + barrier.covering_offset
            + 2.0 * barrier.rim_limit / barrier.barrier_gain
        )
    else:
        barrier = create_unicycle_barrier_certificate_with_boundary(
            barrier_gain=barrier_gain,
            safety_radius=safety_radius,
            projection_distance=projection_distance,
            magnitude_limit=MAX_LINEAR_VELOCITY,
            boundary_points=tuple(bounds),
            solver="osqp",  # the verified optimum, not the reference's early stop
        )
        # rps clips the certified turn rate to pi; the robots may turn at the testbed's limit,
        # and the barrier should not be charged with slowing every turn in place.
        barrier.angular_velocity_limit = MAX_ANGULAR_VELOCITY
        # Where the walls' barrier (projected points (safety_radius + projection_distance) / 2
        # inside) cannot stop a robot whose centre is heading there from any direction.
        detour_margin = 0.5 * (safety_radius + projection_distance) + projection_distance

    nan = np.full(m, np.nan)
    dispatch, capture, predicted, from_station = nan.copy(), nan.copy(), nan.copy(), nan.copy()
    heading = nan.copy()
    released = np.full(m, np.nan) if arrivals is None else arrivals.copy()
    responders = np.full(m, -1, dtype=np.intp)
    owners = np.full(m, -1, dtype=np.intp)
    barrier_steps = np.zeros(m, dtype=np.intp)
    abandoned = np.zeros(m, dtype=bool)
    clearance = np.full(m, np.inf)
    abandon_times = nan.copy()
    detours = np.zeros(m, dtype=np.intp)
    return_detours = 0
    gaps = [q[:, 0] - bounds[0], bounds[1] - q[:, 0], q[:, 1] - bounds[2], bounds[3] - q[:, 1]]
    wall = np.min(np.abs(np.stack(gaps)), axis=0)

    state = np.full(n, IDLE)
    task = np.full(n, -1, dtype=np.intp)  # event being travelled to or serviced
    dwell_end = np.zeros(n)
    queue: deque[int] = deque()
    next_event = 0  # first event not yet released
    served = 0
    station_xy = stations[:2]
    log: list[FloatArray] = []
    steps = 0
    ids = np.arange(n)
    max_steps = math.ceil(max_time / TIME_STEP)
    window_start = np.full(n, -1, dtype=np.intp)  # step the stall window began (-1: none)
    window_distance = np.zeros(n)  # distance to the goal then
    detour_left = np.zeros(n, dtype=np.intp)  # steps left on a detour (0: none)
    detour_goal = np.zeros((2, n))
    stall_steps = round(STALL_TIME / TIME_STEP)
    detour_steps = np.ceil((DETOUR_REACH / v + DETOUR_SLACK) / TIME_STEP).astype(np.intp)

    robotarium = Robotarium(
        n,
        show_figure=False,
        sim_in_real_time=False,
        initial_conditions=stations,
        backend=backend,
        backend_options=backend_options,
    )
    with robotarium:
        while True:
            x = robotarium.get_poses()
            log.append(x)
            t = steps * TIME_STEP
            # Release: a stream by its clock; single-event mode when all is quiet.
            if arrivals is not None:
                while next_event < m and arrivals[next_event] <= t:
                    queue.append(next_event)
                    next_event += 1
            elif next_event < m and not queue and np.all(state == IDLE):
                released[next_event] = t
                queue.append(next_event)
                next_event += 1
            # Captures, end of service, return home.
            travelling = np.flatnonzero(state == TRAVEL)
            for i in travelling:
                j = task[i]
                if math.hypot(q[j, 0] - x[0, i], q[j, 1] - x[1, i]) <= capture_radius:
                    capture[j] = t
                    state[i], dwell_end[i] = DWELL, t + dwell
                    served += 1
                elif t - dispatch[j] > give_up[0] * predicted[j] + give_up[1]:
                    abandoned[j], abandon_times[j] = True, t
                    state[i], task[i] = RETURN, -1
                    served += 1
                else:
                    continue
                window_start[i], detour_left[i] = -1, 0  # a new goal: any detour is over
                if on_event is not None:
                    on_event(served, m)
            for i in np.flatnonzero((state == DWELL) & (dwell_end <= t + 1e-12)):
                state[i], task[i] = RETURN, -1
            dist_station = np.hypot(x[0] - station_xy[0], x[1] - station_xy[1])
            home = (state == RETURN) & (dist_station <= STATION_TOLERANCE)
            state[home] = IDLE
            window_start[home], detour_left[home] = -1, 0
            # An idle robot pushed off its station (by the barrier, for a passing robot) is
            # returning: it may stall and detour like any mover, and the run is not over (nor
            # the next single event released) until it is home.
            state[(state == IDLE) & (dist_station > STATION_TOLERANCE)] = RETURN
            # Dispatch, first in first out; a returning robot on a detour cannot reach anything.
            while queue:
                free = np.flatnonzero((state == IDLE) | ((state == RETURN) & (detour_left == 0)))
                if free.size == 0:
                    break
                j = queue.popleft()
                travel = np.hypot(q[j, 0] - x[0], q[j, 1] - x[1]) / v
                owner = int(cell_owner[j]) if rule == "owner" else int(np.argmin(travel))
                r = owner if owner in free else int(free[np.argmin(travel[free])])
                owners[j], responders[j], dispatch[j] = owner, r, t
                predicted[j] = travel[r]
                from_station[j] = (
                    math.hypot(q[j, 0] - station_xy[0, r], q[j, 1] - station_xy[1, r]) / v[r]
                )
                bearing = math.atan2(q[j, 1] - x[1, r], q[j, 0] - x[0, r]) - x[2, r]
                heading[j] = abs((bearing + math.pi) % (2 * math.pi) - math.pi)
                state[r], task[r] = TRAVEL, j
                window_start[r], detour_left[r] = -1, 0
            done = next_event == m and not queue and served == m and np.all(state == IDLE)
            if done or steps >= max_steps:
                break
            # Commands: events for travellers, stations for the rest, zero while servicing.
            goals = station_xy.copy()
            on_task = state == TRAVEL
            goals[:, on_task] = q[task[on_task]].T
            on_detour = detour_left > 0
            # Deadlocks: a mover far from its goal that made too little progress over the
            # stall window starts a detour (right-hand rule) from here.
            mover = (on_task | (state == RETURN)) & ~on_detour
            left = np.hypot(goals[0] - x[0], goals[1] - x[1])
            tolerance = np.where(on_task, capture_radius, STATION_TOLERANCE)
            window_start[~mover] = -1
            for i in np.flatnonzero(mover):
                if window_start[i] < 0:
                    window_start[i], window_distance[i] = steps, left[i]
                elif steps - window_start[i] >= stall_steps:
                    reach = min(v[i] * STALL_TIME, max(window_distance[i] - tolerance[i], 0.0))
                    if window_distance[i] - left[i] < STALL_FRACTION * reach:
                        aim = goals[:, i].copy()
                        detour_goal[:, i] = detour_point(x[:2, i], aim, bounds, detour_margin)
                        detour_left[i], window_start[i] = detour_steps[i], -1
                    else:
                        window_start[i], window_distance[i] = steps, left[i]
            on_detour = detour_left > 0
            goals[:, on_detour] = detour_goal[:, on_detour]
            # Travel and detours at full speed; hold (and return) gently.
            slow = np.where(on_task | on_detour, 0.0, np.inf)
            dxu = go_to_point(
                x, goals, v, drive_angle=drive_angle, turn_gain=turn_gain, slow_radius=slow
            )
            dxu[:, state == DWELL] = 0.0
            dxu[:, (state == IDLE) & (dist_station <= STATION_TOLERANCE)] = 0.0
            # The certificate caps the projected point's speed at its magnitude limit; doing
            # it here first (curvature kept) leaves only real constraint changes to the barrier.
            point_speed = np.hypot(dxu[0], projection_distance * dxu[1])
            dxu *= MAX_LINEAR_VELOCITY / np.maximum(point_speed, MAX_LINEAR_VELOCITY)
            if body_safe:
                # Into the limits first, so that the certificate's changes are its own.
                dxu = scale_to_limits(
                    dxu, BASE_LENGTH, WHEEL_RADIUS * MAX_WHEEL_SPEED, MAX_ANGULAR_VELOCITY
                )
            safe = barrier(dxu, x)
            for i in np.flatnonzero(on_detour):
                if state[i] == TRAVEL:
                    detours[task[i]] += 1
                else:
                    return_detours += 1
                near = math.hypot(*(detour_goal[:, i] - x[:2, i])) <= capture_radius
                detour_left[i] = 0 if near else detour_left[i] - 1
            for i in np.flatnonzero(on_task):
                j = task[i]
                if np.max(np.abs(safe[:, i] - dxu[:, i])) > 1e-6:
                    barrier_steps[j] += 1
                if n > 1:
                    others = np.hypot(x[0] - x[0, i], x[1] - x[1, i])
                    others[i] = np.inf
                    clearance[j] = min(clearance[j], float(others.min()))
            # The body-safe certificate's answer is within the wheel limits by its constraints
            # (scaling it would void its guarantee); the rps one is scaled to them.
            robotarium.set_velocities(ids, safe if body_safe else scale_to_wheel_limit(safe))
            robotarium.step()
            steps += 1
        report = robotarium.safety_report

    v_at = np.where(responders >= 0, v[np.maximum(responders, 0)], np.nan)
    return ResponseResult(
        events=q,
        arrival_times=released,
        dispatch_times=dispatch,
        capture_times=capture,
        responders=responders,
        owners=owners,
        handed_over=(responders >= 0) & (responders != owners),
        abandoned=abandoned,
        predicted=predicted,
        predicted_from_station=from_station,
        predicted_to_capture=np.maximum(predicted - capture_radius / v_at, 0.0),
        measured=capture - dispatch,
        waiting=dispatch - released,
        heading_error=heading,
        barrier_steps=barrier_steps,
        min_clearance=clearance,
        wall_distance=wall,
        stations=stations,
        speeds=v,
        poses=np.array(log),
        steps=steps,
        dt=TIME_STEP,
        completed=bool(done),
        safety=report,
        barrier_failures=barrier.failures,
        capture_radius=capture_radius,
        abandon_times=abandon_times,
        detours=detours,
        return_detours=return_detours,
    )
