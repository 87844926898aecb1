"""What the classic and the V2.0.0 controller families share: the controller type, the norm cap
of single-integrator velocities and the approach-then-turn step of the hybrid pose controllers."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robotarium_sim.utilities.transformations import wrap_to_pi

#: ``controller(states, goals) -> velocities``, all ``(rows, N)`` arrays.
Controller = Callable[[np.ndarray, np.ndarray], np.ndarray]


def limit_norm(vectors: np.ndarray, limit: float) -> np.ndarray:
    """Columns of ``vectors`` ``(2, N)`` scaled down to Euclidean norm at most ``limit``."""
    norms = np.linalg.norm(vectors, axis=0)
    over = norms > limit  # implies norms > 0, so the division below is safe
    scale = np.ones_like(norms)
    np.divide(limit, norms, out=scale, where=over)
    return vectors * scale


@dataclass(frozen=True)
class ApproachThenTurn:
    """The two-phase pose law: drive to the point, then turn in place.

    Robots approaching and farther than ``position_error - position_epsilon`` from their goal
    positions drive: ``goal - x`` capped at ``speed_cap``, through ``si_to_uni``; the others
    whose heading error exceeds ``rotation_error`` turn at ``turn_gain * error``; the rest get
    ``[0; 0]``.
    """

    si_to_uni: Callable[[np.ndarray, np.ndarray], np.ndarray]
    position_error: float
    position_epsilon: float
    rotation_error: float
    speed_cap: float
    turn_gain: float

    def step(
        self, x: np.ndarray, goal: np.ndarray, approaching: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """One step for poses ``x`` and goal poses ``goal`` ``(3, N)`` with the approach flags
        ``approaching`` ``(N,)``.

        Returns
        -------
        dxu : numpy.ndarray, shape (2, N)
            ``[v; w]``.
        distance : numpy.ndarray, shape (N,)
            Distances to the goal positions.
        drive, turn : numpy.ndarray of bool, shape (N,)
            Which robots drive and which turn in place.
        """
        error = goal[:2] - x[:2]
        distance = np.linalg.norm(error, axis=0)
        heading_error = wrap_to_pi(goal[2] - x[2])
        drive = approaching & (distance > self.position_error - self.position_epsilon)
        turn = ~drive & (np.abs(heading_error) > self.rotation_error)
        dxu = np.zeros((2, x.shape[1]))
        if np.any(drive):
            dxu[:, drive] = self.si_to_uni(limit_norm(error[:, drive], self.speed_cap), x[:, drive])
        dxu[1, turn] = self.turn_gain * heading_error[turn]
        return dxu, distance, drive, turn
