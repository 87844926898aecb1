"""What a physics backend provides to :class:`robotarium_sim.robotarium.Robotarium`.

A backend owns the robots' state. The simulator hands it wheel speeds that are already
clipped to the actuator limit; the backend holds them for one control step and reports the
new poses. Backends never see policies, barrier certificates or safety checks.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np


@runtime_checkable
class Backend(Protocol):
    """The interface every backend implements.

    Attributes
    ----------
    number_of_robots : int
    time_step : float
        Seconds of simulated time advanced by one :meth:`step`.
    """

    number_of_robots: int
    time_step: float

    def step(self, wheel_speeds: np.ndarray) -> None:
        """Advance one control step with wheel speeds held constant.

        Parameters
        ----------
        wheel_speeds : numpy.ndarray, shape (2, N)
            Rows ``[left; right]`` in rad/s, already within the actuator limit.
        """
        ...

    def poses(self) -> np.ndarray:
        """Return a fresh copy of the poses, shape ``(3, N)``: rows ``[x; y; theta]``,
        theta wrapped to ``(-pi, pi]``."""
        ...

    def touching_pairs(self) -> np.ndarray:
        """Return the pairs of robots whose bodies touch now, shape ``(K, 2)``, ``i < j``."""
        ...

    def close(self) -> None:
        """Release resources (the physics server). Safe to call twice."""
        ...
