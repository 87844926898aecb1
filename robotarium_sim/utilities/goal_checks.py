"""Goal checks of Robotarium scripts: the classic ``at_pose`` / ``at_position`` (``np.nonzero``
of the robots done) and V2.0.0's ``create_at_pose`` / ``create_at_position`` factories
(``(done, mask)``); re-exported by :mod:`robotarium_sim.utilities.misc`."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from robotarium_sim import validation
from robotarium_sim.utilities.transformations import wrap_to_pi

#: ``check(states, goals) -> (done, idxs)`` of :func:`create_at_pose` / :func:`create_at_position`.
GoalCheck = Callable[[np.ndarray, np.ndarray], tuple[bool, np.ndarray]]


def at_pose(
    states: np.ndarray,
    poses: np.ndarray,
    position_error: float = 0.05,
    rotation_error: float = 0.2,
) -> tuple[np.ndarray]:
    """Robots within ``position_error`` of their goal position and ``rotation_error`` of its angle.

    Parameters
    ----------
    states : numpy.ndarray, shape (3, N)
        Current poses ``[x; y; theta]``.
    poses : numpy.ndarray, shape (3, N)
        Goal poses.
    position_error : float
        Distance tolerance, metres (inclusive).
    rotation_error : float
        Heading tolerance, radians (inclusive, angles wrapped).

    Returns
    -------
    tuple of one numpy.ndarray of int
        ``np.nonzero`` of the "done" mask, as the reference returns it, so that
        ``np.size(at_pose(x, goals)) == N`` means every robot is there.
    """
    x = validation.real_matrix("states", states, 3, finite=False)
    goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
    tol_p = validation.real("position_error", position_error, nonnegative=True)
    tol_r = validation.real("rotation_error", rotation_error, nonnegative=True)
    distance = np.linalg.norm(x[:2] - goal[:2], axis=0)
    heading = np.abs(wrap_to_pi(x[2] - goal[2]))
    return np.nonzero((distance <= tol_p) & (heading <= tol_r))


def at_position(
    states: np.ndarray, points: np.ndarray, position_error: float = 0.02
) -> tuple[np.ndarray]:
    """Robots within ``position_error`` of their goal points.

    Parameters
    ----------
    states : numpy.ndarray, shape (3, N) or (2, N)
        Current poses ``[x; y; theta]`` (or positions ``[x; y]``).
    points : numpy.ndarray, shape (2, N)
        Goal positions.
    position_error : float
        Distance tolerance, metres (inclusive).

    Returns
    -------
    tuple of one numpy.ndarray of int
        ``np.nonzero`` of the "done" mask, as :func:`at_pose`.
    """
    x = validation.real_matrix("states", states, (3, 2), finite=False)
    goal = validation.real_matrix("points", points, 2, x.shape[1], finite=False)
    tol = validation.real("position_error", position_error, nonnegative=True)
    return np.nonzero(np.linalg.norm(x[:2] - goal, axis=0) <= tol)


def create_at_pose(position_error: float = 0.05, rotation_error: float = 0.2) -> GoalCheck:
    """A check of which robots are at their goal poses (V2.0.0).

    Parameters
    ----------
    position_error : float
        Distance tolerance, metres (inclusive).
    rotation_error : float
        Heading tolerance, radians (inclusive, the difference wrapped to ``[-pi, pi]``).

    Returns
    -------
    callable
        ``check_at_pose(states (3, N), poses (3, N)) -> (done, idxs)``: ``idxs`` the boolean
        mask ``(N,)`` of robots within both tolerances, ``done`` the Python bool ``all(idxs)``.
    """
    tol_p = validation.real("position_error", position_error, nonnegative=True)
    tol_r = validation.real("rotation_error", rotation_error, nonnegative=True)

    def check_at_pose(states: np.ndarray, poses: np.ndarray) -> tuple[bool, np.ndarray]:
        x = validation.real_matrix("states", states, 3, finite=False)
        goal = validation.real_matrix("poses", poses, 3, x.shape[1], finite=False)
        near = np.linalg.norm(x[:2] - goal[:2], axis=0) <= tol_p
        aligned = np.abs(wrap_to_pi(x[2] - goal[2])) <= tol_r
        idxs = near & aligned
        return bool(np.all(idxs)), idxs

    return check_at_pose


def create_at_position(position_error: float = 0.05) -> GoalCheck:
    """A check of which robots are at their goal positions, heading ignored (V2.0.0).

    Parameters
    ----------
    position_error : float
        Distance tolerance, metres (inclusive).

    Returns
    -------
    callable
        ``check_at_position(states (M, N), positions (2, N)) -> (done, idxs)`` with ``M >= 2``
        (only the first two rows are used): ``idxs`` the boolean mask ``(N,)``, ``done`` the
        Python bool ``all(idxs)``.
    """
    tol = validation.real("position_error", position_error, nonnegative=True)

    def check_at_position(states: np.ndarray, positions: np.ndarray) -> tuple[bool, np.ndarray]:
        x = np.asarray(states, dtype=float)
        if x.ndim != 2 or x.shape[0] < 2:
            raise ValueError(f"states must have shape (M, N) with M >= 2; got shape {x.shape}")
        goal = validation.real_matrix("positions", positions, 2, x.shape[1], finite=False)
        idxs = np.linalg.norm(x[:2] - goal, axis=0) <= tol
        return bool(np.all(idxs)), idxs

    return check_at_position
