"""Deadlock breaking for barrier-certified unicycles: stall detection and a right-hand detour.

A barrier certificate only removes the part of a command that would break a constraint. When
a robot's goal lies straight behind another robot (head-on movers, a robot parked on the
line, a symmetric crossing), the blocked direction is the whole command: the QP is collinear,
has no sideways term, and the robots sit there for ever. This is the response phase's rule
(:mod:`coverage_policies.response`) moved into the certificate, where it needs no goals:

Intent
    A command ``[v; omega]`` moves the point ``l`` ahead of the robot (``l`` =
    ``intent_distance``, the SI-to-unicycle mapping's 0.05 m) at ``p' = v e + l omega
    e_perp``: for commands from ``create_si_to_uni_mapping`` that is the single-integrator
    velocity the robot was asked for, its *intent*.

Yield (the rule, part 1)
    Each robot keeps a *pressure* ``p_i`` in ``[0, 1]``: the fraction of its asked intent that
    the certificate removed while a pair row was active for it, smoothed by a first-order
    filter of time constant ``pressure_time`` (1 s). Its intent is turned ``yield_angle p_i``
    (up to 1.4 rad) to its right. A robot pressed by a neighbour starts to slide past it on
    the neighbour's left before it stops; the pressure fades once it moves freely.

Stall and detour (the rule, part 2)
    A robot is *blocked* in a step when its nominal intent is faster than ``min_speed``
    (0.01 m/s), the certified command moves the point along that intent by less than
    ``progress_fraction`` (0.25) of its speed, and a pair row of the QP is active for it (a
    robot held back by a wall only, or braking on its own, is not blocked). A robot blocked in
    ``stall_time`` (1 s) of consecutive steps turns its intent ``detour_angle`` (60 degrees)
    to its right for ``detour_time`` (1.5 s) (or its yield angle, if larger), then follows the
    rule's part 1 again (and may stall and detour again).

Why it breaks symmetric deadlocks: two robots meeting head-on are pressed alike and both turn
right, so they pass each other left side to left side; a robot blocked by one that is parked
is led round it on that robot's left; robots crossing at a point all turn right, which makes
them circle round it the same way instead of pushing at its centre. Without the rule the
head-on pair stops for ever on its line (tests/test_body_safe.py). The rule is a function of
the calls only (no randomness): the same calls give the same commands.

The certificate still certifies the shaped command, so the rule changes where the robots go,
never whether they are safe.
"""

from __future__ import annotations

import math

import numpy as np

#: Default rule parameters (module docstring).
STALL_TIME = 1.0
DETOUR_TIME = 1.5
DETOUR_ANGLE = math.pi / 3
PROGRESS_FRACTION = 0.25
MIN_SPEED = 0.01
INTENT_DISTANCE = 0.05
YIELD_ANGLE = 1.4
PRESSURE_TIME = 1.0


def intent(dxu: np.ndarray, poses: np.ndarray, distance: float) -> np.ndarray:
    """Velocity ``(2, N)`` of the points ``distance`` ahead under commands ``dxu`` ``(2, N)``."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack((c * dxu[0] - distance * s * dxu[1], s * dxu[0] + distance * c * dxu[1]))


class DeadlockBreaker:
    """The stall-and-detour rule of the module docstring, for one certificate.

    Parameters
    ----------
    time_step : float
        Seconds between calls (the testbed's 0.033).
    stall_time, detour_time : float
        Seconds blocked before a detour; seconds a detour lasts.
    yield_angle, pressure_time : float
        Largest turn of the intent under pressure, rad; the pressure's time constant, s.
    detour_angle : float
        Rotation of the intent to the right during a detour, rad (in ``(0, pi)``).
    progress_fraction, min_speed, intent_distance : float
        See the module docstring.

    Attributes
    ----------
    blocked_steps : numpy.ndarray of int, shape (N,)
        Consecutive blocked steps of each robot so far.
    detour_steps_left : numpy.ndarray of int, shape (N,)
        Steps left on each robot's detour (0: none).
    detours : numpy.ndarray of int, shape (N,)
        Detours started by each robot.
    pressure : numpy.ndarray, shape (N,)
        Each robot's smoothed pressure in ``[0, 1]``.
    """

    def __init__(
        self,
        *,
        time_step: float,
        stall_time: float = STALL_TIME,
        detour_time: float = DETOUR_TIME,
        detour_angle: float = DETOUR_ANGLE,
        progress_fraction: float = PROGRESS_FRACTION,
        min_speed: float = MIN_SPEED,
        intent_distance: float = INTENT_DISTANCE,
        yield_angle: float = YIELD_ANGLE,
        pressure_time: float = PRESSURE_TIME,
    ) -> None:
        for name, value in (
            ("time_step", time_step),
            ("stall_time", stall_time),
            ("detour_time", detour_time),
            ("intent_distance", intent_distance),
        ):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be finite and positive; got {value!r}")
        if not 0.0 < detour_angle < math.pi:
            raise ValueError(f"detour_angle must lie in (0, pi); got {detour_angle!r}")
        if not 0.0 < progress_fraction < 1.0:
            raise ValueError(f"progress_fraction must lie in (0, 1); got {progress_fraction!r}")
        if not 0.0 <= yield_angle < math.pi:
            raise ValueError(f"yield_angle must lie in [0, pi); got {yield_angle!r}")
        if not (math.isfinite(pressure_time) and pressure_time > 0.0):
            raise ValueError(f"pressure_time must be finite and positive; got {pressure_time!r}")
        if not (math.isfinite(min_speed) and min_speed >= 0.0):
            raise ValueError(f"min_speed must be finite and non-negative; got {min_speed!r}")
        self.time_step = float(time_step)
        self.stall_steps = max(1, round(stall_time / time_step))
        self.detour_length = max(1, round(detour_time / time_step))
        self.detour_angle = float(detour_angle)
        self.progress_fraction = float(progress_fraction)
        self.min_speed = float(min_speed)
        self.intent_distance = float(intent_distance)
        self.yield_angle = float(yield_angle)
        self.pressure_rate = min(1.0, time_step / pressure_time)
        self.pressure = np.zeros(0)
        self.blocked_steps = np.zeros(0, dtype=np.int64)
        self.detour_steps_left = np.zeros(0, dtype=np.int64)
        self.detours = np.zeros(0, dtype=np.int64)

    def reset(self, n: int = 0) -> None:
        """Forget every robot's state (for ``n`` robots)."""
        self.blocked_steps = np.zeros(n, dtype=np.int64)
        self.detour_steps_left = np.zeros(n, dtype=np.int64)
        self.detours = np.zeros(n, dtype=np.int64)
        self.pressure = np.zeros(n)

    def angles(self) -> np.ndarray:
        """Rotation of each robot's intent to its right, rad ``(N,)``."""
        pressed = self.yield_angle * self.pressure
        return np.where(self.detour_steps_left > 0, np.maximum(self.detour_angle, pressed), pressed)

    def shape(self, dxu: np.ndarray, poses: np.ndarray) -> np.ndarray:
        """The nominal commands ``(2, N)`` with each robot's intent turned right by its angle.

        A new array; robots not on a detour keep their command bit for bit.
        """
        n = dxu.shape[1]
        if self.blocked_steps.size != n:
            self.reset(n)
        angle = self.angles()
        on = np.flatnonzero(angle > 0.0)
        if on.size == 0:
            return dxu.copy()
        shaped = dxu.copy()
        p = intent(dxu[:, on], poses[:, on], self.intent_distance)
        c, s = np.cos(-angle[on]), np.sin(-angle[on])
        turned = np.vstack((c * p[0] - s * p[1], s * p[0] + c * p[1]))
        heading_c, heading_s = np.cos(poses[2, on]), np.sin(poses[2, on])
        shaped[0, on] = heading_c * turned[0] + heading_s * turned[1]
        shaped[1, on] = (-heading_s * turned[0] + heading_c * turned[1]) / self.intent_distance
        return shaped

    def update(
        self,
        nominal: np.ndarray,
        shaped: np.ndarray,
        certified: np.ndarray,
        poses: np.ndarray,
        pair_active: np.ndarray,
    ) -> None:
        """Advance the rule by one step.

        Parameters
        ----------
        nominal : numpy.ndarray, shape (2, N)
            The commands as given to the certificate (before :meth:`shape`).
        shaped : numpy.ndarray, shape (2, N)
            The commands :meth:`shape` made of them (what the QP was asked).
        certified : numpy.ndarray, shape (2, N)
            The certificate's answer.
        poses : numpy.ndarray, shape (3, N)
        pair_active : numpy.ndarray of bool, shape (N,)
            Robots with an active pair row in the QP.
        """
        n = nominal.shape[1]
        if self.blocked_steps.size != n:
            self.reset(n)
        on = self.detour_steps_left > 0
        self.detour_steps_left[on] -= 1
        got = intent(certified, poses, self.intent_distance)
        asked = intent(shaped, poses, self.intent_distance)
        asked_speed = np.hypot(asked[0], asked[1])
        kept = np.einsum("kn,kn->n", asked, got) / np.maximum(asked_speed, 1e-300)
        cut = np.where(
            pair_active & (asked_speed > self.min_speed),
            np.clip(1.0 - kept / np.maximum(asked_speed, 1e-300), 0.0, 1.0),
            0.0,
        )
        self.pressure += self.pressure_rate * (cut - self.pressure)
        wanted = intent(nominal, poses, self.intent_distance)
        speed = np.hypot(wanted[0], wanted[1])
        along = np.einsum("kn,kn->n", wanted, got) / np.maximum(speed, 1e-300)
        blocked = (
            (speed > self.min_speed) & (along < self.progress_fraction * speed) & pair_active & ~on
        )
        self.blocked_steps = np.where(blocked, self.blocked_steps + 1, 0)
        stalled = self.blocked_steps >= self.stall_steps
        self.detour_steps_left[stalled] = self.detour_length
        self.detours[stalled] += 1
        self.blocked_steps[stalled] = 0
