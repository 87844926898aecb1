"""The differential-drive barrier QP in wheel-speed space, with a disturbance margin and walls.

This is the QP of the classic rps ``create_unicycle_differential_drive_barrier_certificate``
(``..._with_boundary`` adds the walls; ``barrier_certificates2.create_robust_barriers`` is the
same maths) and of the Robotarium MATLAB simulator's V2 unicycle certificate with boundary,
assembled with array operations like :mod:`.qp`.

Decision vector
    ``u = [l_0, r_0, l_1, r_1, ...]``: left and right wheel speeds (rad/s) of each robot.
    ``[v; w] = D [l; r]`` with ``D = [[rw/2, rw/2], [-rw/b, rw/b]]``.

Objective
    ``||L (u_i - u_nom_i)||^2`` summed over robots, ``L = diag(1, l) D`` (``l`` the projection
    distance): the change of ``v`` and of ``l w``. ``P = 2 kron(I, L^T L)``.

Constraints, on the points ``p_i`` ``l`` ahead (``p_i' = B_i u_i``, ``B_i = R(theta_i)
diag(1, l) D``), with ``h = ||p_i - p_j||^2 - r^2``, ``a_i = 2 (p_i - p_j)^T B_i``,
``a_j = -2 (p_i - p_j)^T B_j`` and a wheel-speed disturbance of up to ``delta`` per wheel:

* pairs: ``a_i u_i + a_j u_j >= -gamma h^3 + delta (||a_i||_1 + ||a_j||_1)``;
* obstacle points ``o_k`` (optional): ``a_ik u_i >= -gamma h_ik^3 + delta ||a_ik||_1`` with
  ``h_ik = ||p_i - o_k||^2 - r^2`` and ``a_ik = 2 (p_i - o_k)^T B_i``;
* walls: ``p_iy' <= 0.4 gamma (ymax - r/2 - p_iy)^3`` and the other three alike;
* the wheel box ``|u_ik| <= W``; and ``|v_i| <= m`` when ``m < rw W`` (else implied by the box).

Pruning
    Over the box ``|a_i u_i| <= W ||a_i||_1``, so a pair with
    ``gamma h^3 >= (W + delta)(||a_i||_1 + ||a_j||_1)`` can never bind. ``||a_i||_1 <=
    2 sqrt(2) sigma ||p_i - p_j||`` with ``sigma`` the largest singular value of
    ``diag(1, l) D``, which gives the KD-tree cutoff; the exact test drops more. Obstacle rows
    are pruned alike (with the same, conservative, cutoff). A wall row is dropped when its
    right side exceeds ``W ||row||_1``.
"""

from __future__ import annotations

import math

import numpy as np
import qpsolvers
import scipy.sparse as sp

from robotarium_sim.barriers.qp import (
    BOX_MARGIN,
    WALL_GAIN_FRACTION,
    all_pairs,
    candidate_pairs,
    pair_cutoff_distance,
)
from robotarium_sim.barriers.qp_rows import RowBlock, point_pairs, stack_rows, wall_gaps


def wheel_matrix(wheel_radius: float, base_length: float) -> np.ndarray:
    """``D`` (2, 2) with ``[v; w] = D [left; right]``."""
    return np.array(
        [
            [wheel_radius / 2, wheel_radius / 2],
            [-wheel_radius / base_length, wheel_radius / base_length],
        ]
    )


def wheel_pair_cutoff(
    *,
    barrier_gain: float,
    safety_radius: float,
    projection_distance: float,
    wheel_radius: float,
    base_length: float,
    wheel_velocity_limit: float,
    disturbance: float,
) -> float:
    """Distance between projected points beyond which a pair constraint cannot bind."""
    sigma = np.linalg.norm(
        np.diag([1.0, projection_distance]) @ wheel_matrix(wheel_radius, base_length), 2
    )
    rate = (wheel_velocity_limit * (1.0 + BOX_MARGIN) + disturbance) * 4.0 * math.sqrt(2) * sigma
    return pair_cutoff_distance(barrier_gain, safety_radius, float(rate))


def build_unicycle_wheel_qp(
    dxu_nominal: np.ndarray,
    poses: np.ndarray,
    *,
    barrier_gain: float,
    safety_radius: float,
    projection_distance: float,
    boundary: np.ndarray | None,
    wheel_radius: float,
    base_length: float,
    wheel_velocity_limit: float,
    disturbance: float,
    magnitude_limit: float | None = None,
    prune: bool = True,
    cutoff: float | None = None,
    obstacles: np.ndarray | None = None,
) -> qpsolvers.Problem:
    """Build the wheel-space unicycle barrier QP (see the module docstring).

    Parameters
    ----------
    dxu_nominal : numpy.ndarray, shape (2, N)
        Nominal ``[v; w]``.
    poses : numpy.ndarray, shape (3, N)
    barrier_gain, safety_radius, projection_distance : float
        ``gamma``, ``r`` (between projected points) and ``l``.
    boundary : numpy.ndarray, shape (4,), optional
        ``[xmin, xmax, ymin, ymax]``; no walls when ``None``.
    wheel_radius, base_length, wheel_velocity_limit, disturbance : float
        ``rw``, ``b``, ``W`` (rad/s) and ``delta`` (rad/s per wheel).
    magnitude_limit : float, optional
        Bound on ``|v|``; rows are added only when it is tighter than ``rw W``.
    prune : bool
        Drop constraints that cannot bind over the box (default); ``False`` keeps all.
    cutoff : float, optional
        Precomputed :func:`wheel_pair_cutoff`.
    obstacles : numpy.ndarray, shape (2, M), optional
        Static obstacle points the projected points keep ``safety_radius`` from.

    Returns
    -------
    qpsolvers.Problem
        Over the ``2N`` wheel speeds; ``D u`` gives ``[v; w]``.
    """
    # Long for its docstring (eleven documented keywords); the row blocks are built below.
    n = poses.shape[1]
    D = wheel_matrix(wheel_radius, base_length)
    L = np.diag([1.0, projection_distance]) @ D
    Q = L.T @ L
    w_test = wheel_velocity_limit * (1.0 + BOX_MARGIN)

    points, B = _projected_points(poses, projection_distance, D)
    if prune and cutoff is None:
        cutoff = wheel_pair_cutoff(
            barrier_gain=barrier_gain,
            safety_radius=safety_radius,
            projection_distance=projection_distance,
            wheel_radius=wheel_radius,
            base_length=base_length,
            wheel_velocity_limit=wheel_velocity_limit,
            disturbance=disturbance,
        )
    reach = cutoff if prune else None
    # Pair and obstacle rows are robust to the disturbance: what it can add, it is taken off h.
    margin = (w_test + disturbance) if prune else None
    blocks = [_pair_rows(points, B, barrier_gain, safety_radius, disturbance, reach, margin)]
    if obstacles is not None and obstacles.shape[1] and n:
        blocks.append(
            _obstacle_rows(
                points, B, obstacles, barrier_gain, safety_radius, disturbance, reach, margin
            )
        )
    if boundary is not None and n:
        blocks.append(
            _wall_rows(points, B, boundary, barrier_gain, safety_radius, w_test if prune else None)
        )
    if magnitude_limit is not None and magnitude_limit < wheel_radius * wheel_velocity_limit:
        blocks.append(_speed_rows(n, wheel_radius, magnitude_limit))

    n_var = 2 * n
    G, h_vec = stack_rows(blocks, n_var)
    P = sp.csc_matrix(sp.kron(sp.identity(n, format="csc"), 2.0 * Q, format="csc"))
    u_nominal = np.linalg.solve(D, dxu_nominal)  # (2, N) wheel speeds
    q = -2.0 * (Q @ u_nominal).reshape(n_var, order="F")
    bound = np.full(n_var, wheel_velocity_limit)
    return qpsolvers.Problem(P, q, G, h_vec, lb=-bound, ub=bound)


def _projected_points(
    poses: np.ndarray, projection_distance: float, D: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """The points ``(2, N)`` ``projection_distance`` ahead of ``poses`` ``(3, N)`` and their
    velocities per wheel speed ``B`` ``(N, 2, 2)``, ``B[k] = R(theta_k) diag(1, l) D``."""
    n = poses.shape[1]
    c, s = np.cos(poses[2]), np.sin(poses[2])
    points = poses[:2] + projection_distance * np.vstack((c, s))
    M = np.empty((n, 2, 2))
    M[:, 0, 0], M[:, 0, 1] = c, -projection_distance * s
    M[:, 1, 0], M[:, 1, 1] = s, projection_distance * c
    return points, M @ D


def _pair_rows(
    points: np.ndarray,
    B: np.ndarray,
    barrier_gain: float,
    safety_radius: float,
    disturbance: float,
    cutoff: float | None,
    margin: float | None,
) -> RowBlock:
    """Pair rows ``-(a_i u_i + a_j u_j) <= gamma h^3 - delta (|a_i|_1 + |a_j|_1)`` of the
    projected points within ``cutoff`` (all when None) whose row can bind with wheel speeds
    and disturbance within ``margin`` (all rows when None)."""
    n = points.shape[1]
    pairs = all_pairs(n) if cutoff is None else candidate_pairs(points, cutoff)
    i, j = pairs[:, 0], pairs[:, 1]
    d = (points[:, i] - points[:, j]).T  # (K, 2)
    a_i = 2.0 * np.einsum("ka,kab->kb", d, B[i])
    a_j = -2.0 * np.einsum("ka,kab->kb", d, B[j])
    spread = np.abs(a_i).sum(axis=1) + np.abs(a_j).sum(axis=1)
    barrier = barrier_gain * (np.einsum("ka,ka->k", d, d) - safety_radius**2) ** 3
    if margin is not None:
        keep = barrier < margin * spread
        i, j, a_i, a_j = i[keep], j[keep], a_i[keep], a_j[keep]
        spread, barrier = spread[keep], barrier[keep]
    return RowBlock(
        np.repeat(np.arange(i.size), 4),
        np.column_stack((2 * i, 2 * i + 1, 2 * j, 2 * j + 1)).ravel(),
        -np.column_stack((a_i, a_j)).ravel(),
        barrier - disturbance * spread,
    )


def _obstacle_rows(
    points: np.ndarray,
    B: np.ndarray,
    obstacles: np.ndarray,
    barrier_gain: float,
    safety_radius: float,
    disturbance: float,
    cutoff: float | None,
    margin: float | None,
) -> RowBlock:
    """Rows keeping each projected point ``safety_radius`` from each obstacle point ``(2, M)``,
    robust to the disturbance, as :func:`_pair_rows` with one moving point."""
    robot, point = point_pairs(points, obstacles, cutoff)
    e = (points[:, robot] - obstacles[:, point]).T  # (K, 2)
    a = 2.0 * np.einsum("ka,kab->kb", e, B[robot])
    spread = np.abs(a).sum(axis=1)
    barrier = barrier_gain * (np.einsum("ka,ka->k", e, e) - safety_radius**2) ** 3
    if margin is not None:
        keep = barrier < margin * spread
        robot, a, spread, barrier = robot[keep], a[keep], spread[keep], barrier[keep]
    return RowBlock(
        np.repeat(np.arange(robot.size), 2),
        np.column_stack((2 * robot, 2 * robot + 1)).ravel(),
        -a.ravel(),
        barrier - disturbance * spread,
    )


def _wall_rows(
    points: np.ndarray,
    B: np.ndarray,
    boundary: np.ndarray,
    barrier_gain: float,
    safety_radius: float,
    w_test: float | None,
) -> RowBlock:
    """Wall rows on the projected points, ``r / 2`` inside, walls +y, -y, +x, -x (no
    disturbance margin); only those that can bind with wheel speeds within ``w_test`` (all
    when None)."""
    n = points.shape[1]
    # Coefficient rows (4N, 2) on (l_k, r_k) and distances.
    coefficients, margin = wall_gaps(points, B, boundary, 0.5 * safety_radius)
    robot = np.tile(np.arange(n), 4)
    wall_rhs = WALL_GAIN_FRACTION * barrier_gain * margin**3
    if w_test is not None:
        keep_wall = wall_rhs < w_test * np.abs(coefficients).sum(axis=1)
        coefficients, robot, wall_rhs = (
            coefficients[keep_wall],
            robot[keep_wall],
            wall_rhs[keep_wall],
        )
    return RowBlock(
        np.repeat(np.arange(wall_rhs.size), 2),
        np.column_stack((2 * robot, 2 * robot + 1)).ravel(),
        coefficients.ravel(),
        wall_rhs,
    )


def _speed_rows(n: int, wheel_radius: float, magnitude_limit: float) -> RowBlock:
    """``+v <= m`` and ``-v <= m`` for each robot, ``v`` the mean rim speed."""
    robots = np.arange(n)
    half_r = 0.5 * wheel_radius
    return RowBlock(
        np.repeat(np.arange(2 * n), 2),
        np.tile(np.column_stack((2 * robots, 2 * robots + 1)), (2, 1)).ravel(),
        np.repeat([half_r, -half_r], 2 * n),
        np.full(2 * n, magnitude_limit),
    )
