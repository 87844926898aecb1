"""Motion of a responding robot: its states, the go-to-point law and the deadlock detour.

`go_to_point` drives every robot (turn in place, then forward at its top speed); a mover that
stalls (see `STALL_FRACTION`, `STALL_TIME`) heads for `detour_point` for a while. The response
run itself is `coverage_policies.response.run_response`, the per-robot and per-event records
it updates are in `coverage_policies.response_fleet`.
"""

from __future__ import annotations

import math

import numpy as np

from coverage_policies.array_types import FloatArray
from robotarium_sim.constants import MAX_ANGULAR_VELOCITY

#: Robot states.
IDLE, TRAVEL, DWELL, RETURN = 0, 1, 2, 3

#: A returning robot this close to its station (m) is idle again; an idle one pushed farther
#: than this is returning again and drives back.
STATION_TOLERANCE = 0.02
#: Heading error (rad) beyond which the robot turns in place instead of driving.
DEFAULT_DRIVE_ANGLE = math.pi / 8
#: Turn-rate gain of the go-to-point law, 1/s (saturates at the turn limit above ~0.9 rad).
DEFAULT_TURN_GAIN = 4.0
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
