"""V2.0.0's ``rps.utilities.transformations``.

Exactly the reference module's public functions (and its ``np``, which its star import gives).
``create_uni_to_si_mapping`` is the shared one of :mod:`robotarium_sim.utilities.transformations`;
the three whose V2.0.0 behaviour differs from the classic release are defined here:

* :func:`create_si_to_uni_dynamics` measures the heading error without the linear gain (the
  classic one includes it; they agree for the default gain 1);
* :func:`create_si_to_uni_dynamics_with_backwards_motion` really reverses (the classic one is
  the forward mapping);
* :func:`create_si_to_uni_mapping` has no angular limit (the classic one clips ``w``); the
  classic call form ``create_si_to_uni_mapping(d, angular_velocity_limit)`` still works.
"""

from __future__ import annotations

import numpy as np

from robotarium_sim.utilities.transformations import (
    StateMap,
    VelocityMap,
    create_uni_to_si_mapping,
    heading_error_mapping,
)
from robotarium_sim.utilities.transformations import (
    create_si_to_uni_mapping as _classic_mapping,
)

__all__ = [
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_to_si_mapping",
    "np",
]


def create_si_to_uni_dynamics(
    linear_velocity_gain: float = 1,
    angular_velocity_limit: float = np.pi,
    *,
    clip_angular_velocity: bool = False,
) -> VelocityMap:
    """V2.0.0's heading-error mapping from single-integrator to unicycle velocities.

    ``v = gain (heading . dxi)``, ``w = limit * atan2(normal . dxi, heading . dxi) / (pi / 2)``:
    a heading error of 90 degrees turns at ``limit``, a target behind at up to twice it.

    Parameters
    ----------
    linear_velocity_gain : float
        Positive.
    angular_velocity_limit : float
        Non-negative, rad/s.
    clip_angular_velocity : bool, keyword-only
        Opt-in: clip ``w`` to ``[-limit, limit]``.

    Returns
    -------
    callable
        ``si_to_uni(dxi (2, N), states (3, N)) -> dxu (2, N)``.
    """
    return heading_error_mapping(
        linear_velocity_gain,
        angular_velocity_limit,
        clip=bool(clip_angular_velocity),
        gain_in_angle=False,
    )


def create_si_to_uni_dynamics_with_backwards_motion(
    linear_velocity_gain: float = 1,
    angular_velocity_limit: float = np.pi,
    *,
    reverse: bool = True,
    clip_angular_velocity: bool = False,
) -> VelocityMap:
    """V2.0.0's mapping that drives backwards when that needs less turning.

    With ``a = wrap(atan2(dy, dx) - theta)``: a robot with ``-pi/2 < a < pi/2`` uses the
    forward mapping of :func:`create_si_to_uni_dynamics`; any other uses its reversed heading
    ``theta + pi`` (``v = -gain (reversed heading . dxi) <= 0``,
    ``w = limit * atan2(reversed normal . dxi, gain (reversed heading . dxi)) / (pi / 2)``), so
    ``|w| <= limit``. Unlike V2.0.0's :func:`create_si_to_uni_dynamics`, both branches measure
    the angle against the gained ``v``, as the reference does.

    Parameters
    ----------
    linear_velocity_gain : float
        Positive.
    angular_velocity_limit : float
        Non-negative, rad/s.
    reverse : bool, keyword-only
        ``False`` gives the classic release's behaviour (the forward mapping).
    clip_angular_velocity : bool, keyword-only
        Opt-in clip of ``w`` to ``[-limit, limit]`` (only acts when ``reverse=False``).

    Returns
    -------
    callable
        ``si_to_uni(dxi (2, N), states (3, N)) -> dxu (2, N)``.
    """
    return heading_error_mapping(
        linear_velocity_gain,
        angular_velocity_limit,
        reverse=bool(reverse),
        clip=bool(clip_angular_velocity),
    )


def create_si_to_uni_mapping(
    projection_distance: float = 0.05, angular_velocity_limit: float | None = None
) -> tuple[VelocityMap, StateMap]:
    """V2.0.0's projection mapping: control the point ``projection_distance`` ahead.

    Parameters
    ----------
    projection_distance : float
        Positive, metres.
    angular_velocity_limit : float or None
        ``None`` (V2.0.0): no limit on ``w``. A number clips ``w`` to it, the classic release's
        second argument, so scripts written for either release run.

    Returns
    -------
    si_to_uni : callable
        ``(dxi (2, N), states (3, N)) -> dxu (2, N)``: ``v = heading . dxi``,
        ``w = (normal . dxi) / projection_distance``.
    uni_to_si : callable
        ``states (3, N) -> xi (2, N)``, the projected points.
    """
    if angular_velocity_limit is None:
        angular_velocity_limit = np.inf
    return _classic_mapping(projection_distance, angular_velocity_limit)
