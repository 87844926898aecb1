"""A body-safe unicycle barrier QP in wheel space: one covering disc per robot, linear class-K.

What it keeps
    (a) the testbed's collision rule never fires: the points ``a = 0.025`` m ahead of two robots
    stay at least ``D = 0.135`` m apart; (b) bodies never overlap: discs of radius ``b`` at the
    centres, ``b = 0.06`` m by default (:data:`BODY_RADIUS`: the 0.11 m body plus 5 mm, as far
    as PyBullet's body reaches out when it tilts onto a caster; measured: two bodies touch at
    0.115 m between centres when both rest tilted back to back, 0.117 m while braking);
    (c) every robot's body stays in the arena; (d) no wheel exceeds
    ``W = 12.5`` rad/s and no turn rate the testbed's cut of 3.64 rad/s, so the commands are
    executed as certified (no scaling after the certificate).

h: the covering disc
    Both (a) and (b) are "two discs do not overlap" conditions on discs fixed to the robot: the
    collision disc (centre ``c + a e``, radius ``D / 2``) and the body disc (centre ``c``,
    radius ``b``), with ``e = (cos theta, sin theta)``. Their centres lie on the heading axis,
    so the smallest disc holding both spans their extreme points along it: from
    ``min(-b, a - D/2)`` to ``max(b, a + D/2)``, which here is the disc of radius
    ``rho = 0.07625`` m centred ``s = 0.01625`` m ahead of the centre
    (:func:`covering_disc`). Two robots whose covering discs do not overlap satisfy (a) and (b)
    at once. With ``q_i = c_i + s e_i`` and ``R = 2 rho + margin`` (0.1575 m; ``margin`` 5 mm by
    default, for the sampled-data error below and the physics' tracking: PyBullet's robots
    come to rest 2-3 mm past where they were told to stop), each pair has

        ``h_ij = ||q_i - q_j|| - R``     (metres, not squared),

    and each robot and wall, e.g. the top one, ``h = ymax - w - q_y`` with ``w = rho`` (the
    covering disc stays inside the boundary, so the centre is ``b`` or more inside it).

Why its constraint is enough for a unicycle
    ``q`` is a point ahead of the axle, so it is fully actuated: with ``z = (z_l, z_r)`` the
    wheel rim speeds (m/s; wheel speed times wheel radius), ``v = (z_l + z_r) / 2`` and
    ``omega = (z_r - z_l) / L`` (``L`` the wheel base),

        ``q' = v e + s omega e_perp = B(theta) z``,   ``B = R(theta) diag(1, s) [[1/2, 1/2],
        [-1/L, 1/L]]``,

    and ``B`` is invertible for ``s != 0``. So ``h`` has relative degree one: its derivative
    ``h' = d^T (B_i z_i - B_j z_j)`` (``d`` the unit vector from ``q_j`` to ``q_i``) depends on
    the inputs through a coefficient that never vanishes while ``q_i != q_j`` (the centre
    itself, ``s = 0``, has ``c' = v e``, blind to ``omega``: robots side by side could not be
    certified, which is why the certified point is not the centre). The certificate imposes

        ``h' >= -alpha(h)``,   ``alpha(h) = gamma h`` for ``h >= 0``,
        ``alpha(h) = 0`` for ``-zeta <= h < 0``,   ``alpha(h) = max(gamma (h + zeta), -kappa)``
        below,

    (:func:`class_k`; ``zeta`` the dead zone, half the margin: 2.5 mm). That keeps ``h >= 0``
    forward invariant (Nagumo; ``alpha(0) = 0``). A row less than ``zeta`` deep (a sampled-data
    or physics overshoot of a few millimetres: on PyBullet robots come to rest 2-3 mm past
    where they were told to stop) only forbids further approach, which ``z = 0`` satisfies, so
    such rows never make the QP infeasible (without the dead zone, 200 robots on PyBullet
    asked for tens of small simultaneous separations and the QP failed in 387 of 910 steps).
    Deeper, the pair separates at the recovery speed ``kappa`` (0.05 m/s), then exponentially
    at rate ``gamma`` (5 /s) towards ``h = -zeta``, and crosses back into the true safe set
    (``h >= -margin``, covering discs apart) in at most :func:`recovery_time_bound`: 0.53 s
    from 2.5 cm inside (the deepest a default 200-robot start, spacing 0.165 m, reaches:
    0.165 - 2 s = 0.1325 m between covering centres), 1.03 s from 5 cm, against 2 s
    required. That is an isolated pair's figure; in a jam see "Wheel limits" below. A linear
    class-K function does not vanish near ``h = 0`` as the reference's cubic ``gamma h^3``
    does (that one lets a violated pair separate at millimetres per second and slows every
    approach far from contact). In the safe set ``z = 0`` satisfies every pair and wall row
    (``alpha(h) >= 0``), so the QP is feasible there.

Sampled data
    The inputs are held for one step ``T = 0.033`` s. Over a step ``q`` leaves the tangent line
    by at most ``T^2 / 2 |q''|``, ``|q''| <= |v omega| + s omega^2 <= 0.95`` m/s^2 at the
    limits: about 0.5 mm per robot, 1 mm per pair, against the 5 mm margin. The linear
    term itself is exact to first order, and ``gamma T = 0.17 < 1`` keeps the discrete
    decrease of ``h`` monotone (no overshoot through ``h = 0``).

Wheel limits
    The decision vector is ``u = [z_l0, z_r0, z_l1, z_r1, ...]`` with the box ``|z| <= r_w W``
    (0.2 m/s: 12.5 rad/s), and two rows per robot ``+-(z_r - z_l) <= L omega_max`` for the turn
    rate the testbed cuts at. They are constraints of the QP, so the answer is executed
    exactly as certified; scaling it afterwards (as the SI pipeline must) would change ``h'``
    and void the guarantee. At the limits ``u = 0`` is still inside the box, so the limits
    never make the safe-set QP infeasible; what they bound is how fast a violated pair can
    separate: a robot can move ``q`` at least 0.059 m/s in any direction (the rhombus of
    ``q'`` over the box has half-axes 0.2 m/s ahead and ``2 s r_w W / L`` = 0.062 m/s
    sideways), so ``kappa = 0.05`` is reachable by each robot of an isolated pair. In a jam
    (one robot between several that are too close) the recovery rows can conflict; then
    :class:`~robotarium_sim.barriers.body_safe_certificate.BodySafeUnicycleCertificate`
    relaxes only the violated rows (see there).

Objective
    ``||u - u_nom||^2``: the change of the wheel rim speeds (``2 dv^2 + L^2 / 2 domega^2``),
    ``P = 2I`` diagonal (the solver's closed forms and polishing use that). The nominal
    ``[v; omega]`` is first scaled down as a whole to the wheel and turn limits (its curvature
    kept), so a nominal input that breaks no constraint is returned unchanged.

Pruning
    Over the box each robot's ``|d^T B z| <= Z max(1, 2 s / L)`` (``Z = r_w W``), so a pair
    with ``alpha(h) >= 2 Z max(1, 2 s / L)`` holds for every input: only pairs with
    ``||q_i - q_j|| < R + 2 Z max(1, 2s/L) / gamma`` (0.2375 m at the defaults) are candidates
    (KD-tree), and the exact ``||.||_1`` test drops more; walls alike. Both use the box
    inflated by ``BOX_MARGIN``.

Row keys
    pair ``(i, j)``: ``i N + j``; wall ``k`` (0..3: +y, -y, +x, -x) of robot ``i``:
    ``N^2 + 4 i + k``; turn-rate row ``k`` (0: +, 1: -) of robot ``i``: ``N^2 + 4 N + 2 i + k``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
import qpsolvers
import scipy.sparse as sp

from robotarium_sim.barriers.qp import BOX_MARGIN, candidate_pairs
from robotarium_sim.barriers.qp_rows import RowBlock, pair_keys, stack_rows, wall_gaps, wall_keys

__all__ = [
    "BODY_RADIUS",
    "BodySafeQP",
    "build_body_safe_qp",
    "class_k",
    "covering_disc",
    "rim_matrix",
]

#: Default radius of the body disc the certificate keeps apart, m: the GRITSbot's 0.055 plus
#: 5 mm for the tilt of PyBullet's body onto a caster (module docstring).
BODY_RADIUS = 0.06


def covering_disc(
    body_radius: float, collision_offset: float, collision_diameter: float
) -> tuple[float, float]:
    """The smallest disc holding the body disc and the collision disc of one robot.

    Parameters
    ----------
    body_radius : float
        Radius of the body disc centred on the robot's centre, m.
    collision_offset : float
        Distance of the collision check point ahead of the centre, m.
    collision_diameter : float
        The testbed's collision distance between check points, m (the collision disc has half
        of it as radius).

    Returns
    -------
    (offset, radius) : tuple of float
        Centre of the covering disc, m ahead of the robot's centre, and its radius, m.
    """
    half = 0.5 * collision_diameter
    low = min(-body_radius, collision_offset - half)
    high = max(body_radius, collision_offset + half)
    return 0.5 * (low + high), 0.5 * (high - low)


def rim_matrix(base_length: float) -> np.ndarray:
    """``(2, 2)`` matrix with ``[v; omega] = M [z_l; z_r]`` for wheel rim speeds ``z`` (m/s)."""
    return np.array([[0.5, 0.5], [-1.0 / base_length, 1.0 / base_length]])


def class_k(
    h: np.ndarray, gain: float, recovery_speed: float, dead_zone: float = 0.0
) -> np.ndarray:
    """``alpha(h)`` (m/s), elementwise: ``gain h`` for ``h >= 0``, 0 for ``-dead_zone <= h <
    0``, ``max(gain (h + dead_zone), -recovery_speed)`` below (module docstring)."""
    inside = np.minimum(h + dead_zone, 0.0)
    return np.where(h >= 0.0, gain * h, np.maximum(gain * inside, -recovery_speed))


@dataclass(frozen=True, eq=False)
class BodySafeQP:
    """A built body-safe QP and what the certificate needs to read its answer.

    Attributes
    ----------
    problem : qpsolvers.Problem
        Over ``u`` (``2N`` rim speeds, m/s), see the module docstring.
    keys : numpy.ndarray of int64, shape (K,)
        Identity of each row of ``G`` (module docstring).
    pairs : numpy.ndarray of int, shape (P, 2)
        Robots of the pair rows, which come first in ``G``.
    pair_h : numpy.ndarray, shape (P,)
        ``h`` of each pair row, m (negative: violated).
    wall_robots : numpy.ndarray of int, shape (Q,)
        Robot of each wall row (after the pair rows).
    wall_h : numpy.ndarray, shape (Q,)
        ``h`` of each wall row, m.
    u_nominal : numpy.ndarray, shape (2N,)
        The nominal rim speeds after scaling to the limits.
    """

    problem: qpsolvers.Problem
    keys: np.ndarray
    pairs: np.ndarray
    pair_h: np.ndarray
    wall_robots: np.ndarray
    wall_h: np.ndarray
    u_nominal: np.ndarray

    @property
    def violated_rows(self) -> np.ndarray:
        """Indices of the pair and wall rows with ``h < 0``."""
        h = np.concatenate((self.pair_h, self.wall_h))
        return np.flatnonzero(h < 0.0)


def scale_to_limits(
    dxu: np.ndarray, base_length: float, rim_limit: float, angular_limit: float
) -> np.ndarray:
    """Shrink each column ``[v; omega]`` of ``dxu`` ``(2, N)`` as a whole into the limits.

    Neither rim speed ``v -+ L omega / 2`` over ``rim_limit`` and ``|omega|`` not over
    ``angular_limit``, each a hair inside so that rounding cannot cross them (a new array).
    """
    tiny = np.finfo(float).tiny
    peak = np.abs(dxu[0]) + 0.5 * base_length * np.abs(dxu[1])
    factor = np.minimum(
        rim_limit * (1.0 - 1e-9) / np.maximum(peak, tiny),
        angular_limit * (1.0 - 1e-9) / np.maximum(np.abs(dxu[1]), tiny),
    )
    return dxu * np.minimum(1.0, factor)


def pair_cutoff(
    gain: float, radius: float, offset: float, base_length: float, rim_limit: float
) -> float:
    """Distance between covering centres beyond which a pair row cannot bind (module docstring)."""
    reach = 2.0 * rim_limit * (1.0 + BOX_MARGIN) * max(1.0, 2.0 * abs(offset) / base_length)
    return radius + reach / gain


def build_body_safe_qp(
    dxu_nominal: np.ndarray,
    poses: np.ndarray,
    *,
    gain: float,
    recovery_speed: float,
    radius: float,
    offset: float,
    boundary: np.ndarray | None,
    wall_margin: float,
    base_length: float,
    rim_limit: float,
    angular_limit: float,
    turn_row_slack: float = 0.0,
    dead_zone: float = 0.0,
    prune: bool = True,
    cutoff: float | None = None,
) -> BodySafeQP:
    """Build the body-safe QP (module docstring).

    Parameters
    ----------
    dxu_nominal : numpy.ndarray, shape (2, N)
        Nominal ``[v; omega]``; scaled into the limits here (:func:`scale_to_limits`).
    poses : numpy.ndarray, shape (3, N)
    gain, recovery_speed : float
        ``gamma`` (1/s) and ``kappa`` (m/s) of :func:`class_k`.
    radius : float
        ``R``, the certified distance between covering centres, m.
    offset : float
        ``s``, the covering centre's distance ahead of the robot's centre, m (non-zero).
    boundary : numpy.ndarray, shape (4,), optional
        ``[xmin, xmax, ymin, ymax]``; no wall rows when ``None``.
    wall_margin : float
        How far inside the boundary the covering centres stay, m.
    base_length, rim_limit, angular_limit : float
        ``L`` (m), the rim-speed bound ``Z = r_w W`` (m/s) and the turn-rate bound (rad/s).
    turn_row_slack : float
        Subtracted from the turn-rate rows' right side (the solver's tolerance), so that an
        accepted answer is within the turn limit itself.
    dead_zone : float
        Depth below ``h = 0`` (m) where rows only forbid further approach (:func:`class_k`).
    prune : bool
        Drop pair and wall rows that cannot bind over the box (default).
    cutoff : float, optional
        Precomputed :func:`pair_cutoff`.

    Returns
    -------
    BodySafeQP
    """
    # Long for its 14 documented keywords; the rows are built by the functions below.
    n = poses.shape[1]
    M = rim_matrix(base_length)
    nominal = scale_to_limits(dxu_nominal, base_length, rim_limit, angular_limit)
    u_nominal = np.linalg.solve(M, nominal).reshape(2 * n, order="F")
    points, B = covering_velocity_maps(poses, offset, base_length)
    reach = rim_limit * (1.0 + BOX_MARGIN) if prune else None
    if prune and cutoff is None:
        cutoff = pair_cutoff(gain, radius, offset, base_length, rim_limit)
    class_k_of = partial(class_k, gain=gain, recovery_speed=recovery_speed, dead_zone=dead_zone)
    pair_block, pairs, h_pair = _pair_rows(points, B, radius, class_k_of, reach, cutoff)
    blocks = [pair_block]
    wall_robots, h_wall = np.empty(0, dtype=np.intp), np.empty(0)
    if boundary is not None and n:
        wall_block, wall_robots, h_wall = _wall_rows(
            points, B, boundary, wall_margin, class_k_of, reach
        )
        blocks.append(wall_block)
    if base_length * angular_limit < 2.0 * rim_limit and n:
        # The box alone allows |z_r - z_l| up to 2 Z.
        blocks.append(_turn_rows(n, base_length * angular_limit - turn_row_slack))
    n_var = 2 * n
    G, h_vec = stack_rows(blocks, n_var)
    P = sp.identity(n_var, format="csc", dtype=np.float64) * 2.0
    # A hair inside the limit, so rounding in the testbed's own conversion cannot exceed it.
    bound = np.full(n_var, rim_limit * (1.0 - 1e-9))
    problem = qpsolvers.Problem(P, -2.0 * u_nominal, G, h_vec, lb=-bound, ub=bound)
    keys = [block.keys for block in blocks if block.keys is not None]
    return BodySafeQP(
        problem=problem,
        keys=np.concatenate(keys),
        pairs=pairs,
        pair_h=h_pair,
        wall_robots=wall_robots,
        wall_h=h_wall,
        u_nominal=u_nominal,
    )


def covering_velocity_maps(
    poses: np.ndarray, offset: float, base_length: float
) -> tuple[np.ndarray, np.ndarray]:
    """The covering centres ``q`` ``(2, N)`` and ``B`` ``(N, 2, 2)`` with ``q_k' = B[k] z_k``:
    ``B = R(theta) diag(1, s) M`` for rim speeds ``z_k`` (module docstring)."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    points = poses[:2] + offset * np.vstack((c, s))
    half, lateral = 0.5, offset / base_length
    B = np.empty((poses.shape[1], 2, 2))
    B[:, 0, 0] = half * c + lateral * s
    B[:, 0, 1] = half * c - lateral * s
    B[:, 1, 0] = half * s - lateral * c
    B[:, 1, 1] = half * s + lateral * c
    return points, B


def _pair_rows(
    points: np.ndarray,
    B: np.ndarray,
    radius: float,
    class_k_of: Callable[[np.ndarray], np.ndarray],
    reach: float | None,
    cutoff: float | None,
) -> tuple[RowBlock, np.ndarray, np.ndarray]:
    """Pair rows ``-a_i u_i + a_j u_j <= alpha(h)`` (``h' >= -alpha(h)``), the pairs ``(P, 2)``
    and their ``h``; pruned (KD-tree within ``cutoff``, then rows that cannot bind over the box
    inflated to ``reach``) unless ``reach`` is None."""
    n = points.shape[1]
    if reach is not None and cutoff is not None:
        pairs = candidate_pairs(points, cutoff)
    else:
        pairs = np.column_stack(np.triu_indices(n, 1)).astype(np.intp)
    i, j = pairs[:, 0], pairs[:, 1]
    d = (points[:, i] - points[:, j]).T  # (P, 2)
    distance = np.hypot(d[:, 0], d[:, 1])
    # Coincident points have no direction; any unit vector is a valid (sub)gradient.
    unit = np.where(distance[:, None] > 0.0, d / np.maximum(distance, 1e-300)[:, None], [1.0, 0.0])
    h_pair = distance - radius
    a_i = np.einsum("ka,kab->kb", unit, B[i])
    a_j = np.einsum("ka,kab->kb", unit, B[j])
    rhs = class_k_of(h_pair)
    if reach is not None:
        keep = rhs < reach * (np.abs(a_i).sum(axis=1) + np.abs(a_j).sum(axis=1))
        pairs, i, j = pairs[keep], i[keep], j[keep]
        a_i, a_j, h_pair, rhs = a_i[keep], a_j[keep], h_pair[keep], rhs[keep]
    block = RowBlock(
        rows=np.repeat(np.arange(i.size), 4),
        cols=np.column_stack((2 * i, 2 * i + 1, 2 * j, 2 * j + 1)).ravel(),
        vals=np.column_stack((-a_i, a_j)).ravel(),
        rhs=rhs,
        keys=pair_keys(i, j, n),
    )
    return block, pairs, h_pair


def _wall_rows(
    points: np.ndarray,
    B: np.ndarray,
    boundary: np.ndarray,
    wall_margin: float,
    class_k_of: Callable[[np.ndarray], np.ndarray],
    reach: float | None,
) -> tuple[RowBlock, np.ndarray, np.ndarray]:
    """Wall rows ``(sign B[:, axis]) u <= alpha(h)`` for walls +y, -y, +x, -x, the robot of
    each row and its ``h``; rows that cannot bind over the box dropped unless ``reach`` is None."""
    n = points.shape[1]
    coefficients, h_wall = wall_gaps(points, B, boundary, wall_margin)
    robots = np.tile(np.arange(n), 4)
    wall = np.repeat(np.arange(4), n)
    rhs = class_k_of(h_wall)
    if reach is not None:
        keep = rhs < reach * np.abs(coefficients).sum(axis=1)
        coefficients, robots, wall = coefficients[keep], robots[keep], wall[keep]
        h_wall, rhs = h_wall[keep], rhs[keep]
    block = RowBlock(
        rows=np.repeat(np.arange(rhs.size), 2),
        cols=np.column_stack((2 * robots, 2 * robots + 1)).ravel(),
        vals=coefficients.ravel(),
        rhs=rhs,
        keys=wall_keys(robots, wall, n),
    )
    return block, robots, h_wall


def _turn_rows(n: int, limit: float) -> RowBlock:
    """Turn-rate rows ``+-(z_r - z_l) <= limit`` of every robot (``+`` rows first)."""
    robots = np.arange(n)
    return RowBlock(
        rows=np.repeat(np.arange(2 * n), 2),
        cols=np.tile(np.column_stack((2 * robots, 2 * robots + 1)), (2, 1)).ravel(),
        vals=np.concatenate((np.tile([-1.0, 1.0], n), np.tile([1.0, -1.0], n))),
        rhs=np.full(2 * n, limit),
        keys=np.int64(n) * n
        + 4 * n
        + np.concatenate((2 * robots, 2 * robots + 1)).astype(np.int64),
    )


def recovery_time_bound(
    depth: float, gain: float, recovery_speed: float, margin: float, dead_zone: float = 0.0
) -> float:
    """Seconds an isolated pair ``depth`` m inside its certified distance needs to be outside
    the true (uninflated) one, ``h >= -margin``: the pair separates at
    ``min(gain |h + dead_zone|, recovery_speed)`` towards ``h = -dead_zone`` (module
    docstring); ``inf`` if that target is not inside the true distance."""
    if depth <= margin:
        return 0.0
    if dead_zone >= margin:
        return math.inf
    distance = depth - dead_zone  # from the recovery's target
    needed = margin - dead_zone  # the target's depth inside the true safe set
    knee = max(recovery_speed / gain, needed)  # below it the rate is gain |h + dead_zone|
    linear = max(distance - knee, 0.0) / recovery_speed
    return linear + math.log(min(distance, knee) / needed) / gain
