"""V2.0.0's ``rps.utilities.controllers``.

Exactly the reference module's public functions plus what its star import gives scripts (it
starts with ``from rps.utilities.transformations import *``: the V2.0.0 mappings and ``np``).
The pose and unicycle controllers are the shared ones of
:mod:`robotarium_sim.utilities.controllers_v2` (V2.0.0-only names);
:func:`create_si_position_controller` is defined here because its V2.0.0 defaults (gains 0.8)
differ from the classic ones (1).
"""

from __future__ import annotations

from robotarium_sim.utilities.controller_laws import Controller
from robotarium_sim.utilities.controllers import (
    create_si_position_controller as _classic_si_position_controller,
)
from robotarium_sim.utilities.controllers_v2 import (
    create_pose_controller_clf,
    create_pose_controller_hybrid,
    create_pose_parking_controller_clf,
    create_pose_parking_controller_hybrid,
    create_uni_position_controller,
)
from robotarium_sim.v2.utilities.transformations import (
    create_si_to_uni_dynamics,
    create_si_to_uni_dynamics_with_backwards_motion,
    create_si_to_uni_mapping,
    create_uni_to_si_mapping,
    np,
)

__all__ = [
    "create_pose_controller_clf",
    "create_pose_controller_hybrid",
    "create_pose_parking_controller_clf",
    "create_pose_parking_controller_hybrid",
    "create_si_position_controller",
    "create_si_to_uni_dynamics",
    "create_si_to_uni_dynamics_with_backwards_motion",
    "create_si_to_uni_mapping",
    "create_uni_position_controller",
    "create_uni_to_si_mapping",
    "np",
]


def create_si_position_controller(
    x_velocity_gain: float = 0.8,
    y_velocity_gain: float = 0.8,
    velocity_magnitude_limit: float = 0.15,
) -> Controller:
    """V2.0.0's proportional position controller for single integrators.

    ``u = diag(kx, ky) (goal - x)``, each column scaled down to norm
    ``velocity_magnitude_limit`` if longer (the classic law, with V2.0.0's gains 0.8).

    Returns
    -------
    callable
        ``position_controller_si(states (2, N), poses (2, N)) -> dx (2, N)``.
    """
    return _classic_si_position_controller(
        x_velocity_gain, y_velocity_gain, velocity_magnitude_limit
    )
