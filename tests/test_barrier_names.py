"""Every rps barrier name of classic (5f4b290), v1.0.0 (8f00bdc) and V2.0.0 (b23069e).

Per name: the certified constraints hold to 1e-6 on random configurations, and the answer is
the optimum of the reference's QP, written out here from the reference's formulas and solved
independently (dense, cvxopt through qpsolvers, tight tolerances). Then the reference's
particular behaviours (defaults, input forms, obstacles, what happens with one robot or an
infeasible QP), error messages, and two scripts in the classic and V2 forms run through
``robotarium-sim script``. A slow test compares with the reference itself when it is unpacked
at /tmp/ref/<commit>.
"""

from __future__ import annotations

import inspect
import math
import os
import re
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
import qpsolvers
import scipy.optimize

from robotarium_sim.barriers import BarrierFailureWarning
from robotarium_sim.utilities import barrier_certificates as bc
from robotarium_sim.utilities import barrier_certificates2 as bc2
from robotarium_sim.v2.utilities import barrier_certificates as v2

REPO = Path(__file__).resolve().parents[1]
TOL = 1e-6


# --- the reference's QPs, written out from its formulas ----------------------------------------


def dense_qp(
    H: np.ndarray, f: np.ndarray, G: np.ndarray | None = None, h: np.ndarray | None = None
) -> np.ndarray:
    """``min 1/2 u^T H u + f^T u`` s.t. ``G u <= h``, dense, cvxopt with tight tolerances."""
    if G is not None:  # rows of unit norm: the same set, better scaled for cvxopt
        norms = np.linalg.norm(G, axis=1)
        G, h = G / norms[:, None], h / norms
    solution = qpsolvers.solve_qp(
        H, f, G, h, solver="cvxopt", abstol=1e-10, reltol=1e-10, feastol=1e-10, maxiters=200
    )
    if solution is None:  # badly scaled rows (gain 1e6): cvxopt's own tolerances
        solution = qpsolvers.solve_qp(H, f, G, h, solver="cvxopt")
    assert solution is not None
    u = np.asarray(solution, dtype=float)
    if G is None:
        return u
    # Then exactly: the KKT system on the active rows the interior point found (dense least
    # squares; u is unique even where the multipliers are not), kept when it is a KKT point:
    # feasible, and H u + f = -G_a^T lam for some lam >= 0 (non-negative least squares).
    active = G @ u >= h - 1e-6
    k = int(np.count_nonzero(active))
    if k == 0:
        return np.linalg.solve(H, -f)
    kkt = np.block([[H, G[active].T], [G[active], np.zeros((k, k))]])
    exact = np.linalg.lstsq(kkt, np.concatenate((-f, h[active])), rcond=None)[0][: u.size]
    _, stationarity = scipy.optimize.nnls(G[active].T, -(H @ exact + f))
    if np.max(G @ exact - h) <= 1e-9 and stationarity <= 1e-9 * max(1.0, np.abs(f).max()):
        return exact
    return u


# How every rps release sets cvxopt at import (barrier_certificates.py of 5f4b290, 8f00bdc,
# b23069e): written out here, not taken from the package under test.
RPS_CVXOPT = {"show_progress": False, "reltol": 1e-2, "feastol": 1e-2, "maxiters": 50}


def loose_qp(
    H: np.ndarray, f: np.ndarray, G: np.ndarray | None = None, h: np.ndarray | None = None
) -> np.ndarray:
    """The reference's own solve of ``min 1/2 u^T H u + f^T u`` s.t. ``G u <= h``: cvxopt
    stopped at rps's tolerances, its last iterate whatever the status, rows as given."""
    solvers = pytest.importorskip("cvxopt.solvers")
    from cvxopt import matrix

    args = [matrix(H), matrix(f)]
    if G is not None:
        args += [matrix(G), matrix(h)]
    answer = solvers.qp(*args, options=dict(RPS_CVXOPT))
    return np.array(answer["x"]).reshape(-1)


def exact(factory, *args, **kwargs):
    """A certificate that solves for the QP's optimum: opt-in ``solver="osqp"`` where the
    default is the reference's early-stopped cvxopt (the quadprog names have no choice)."""
    if "solver" in inspect.signature(factory).parameters:
        kwargs["solver"] = "osqp"
    return factory(*args, **kwargs)


def kkt_stationarity(
    H: np.ndarray, f: np.ndarray, G: np.ndarray, h: np.ndarray, u: np.ndarray
) -> float:
    """How far ``u`` is from a KKT point of ``min 1/2 u^T H u + f^T u, G u <= h``: the least
    ``||H u + f + G_a^T lam||`` over ``lam >= 0`` on the rows active at ``u``, relative to
    ``||H u + f||``. With ``G u <= h`` it proves ``u`` the (unique) minimiser when ~0."""
    gradient = H @ u + f
    norms = np.linalg.norm(G, axis=1)
    active = (G @ u - h) / norms >= -1e-9
    if not np.any(active):
        return float(np.linalg.norm(gradient))
    _, residual = scipy.optimize.nnls(G[active].T, -gradient)
    return float(residual / max(1.0, np.linalg.norm(gradient)))


def scaled(dxi: np.ndarray, limit: float) -> np.ndarray:
    norms = np.linalg.norm(dxi, axis=0)
    out = dxi.copy()
    big = norms > limit
    out[:, big] *= limit / norms[big]
    return out


def si_rows(
    x: np.ndarray,
    gamma: float,
    radius: float,
    boundary: np.ndarray | None = None,
    unsafe_gamma: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Pair rows (and walls) of the single-integrator QP, ``A u <= b``, every pair kept."""
    n = x.shape[1]
    A, b = [], []
    for i in range(n - 1):
        for j in range(i + 1, n):
            e = x[:, i] - x[:, j]
            h = e @ e - radius**2
            row = np.zeros(2 * n)
            row[2 * i : 2 * i + 2] = -2 * e
            row[2 * j : 2 * j + 2] = 2 * e
            A.append(row)
            g = gamma if unsafe_gamma is None or h >= 0 else unsafe_gamma
            b.append(g * h**3)
    if boundary is not None:
        for k in range(n):
            for axis, sign, bound in ((1, 1, 3), (1, -1, 2), (0, 1, 1), (0, -1, 0)):
                row = np.zeros(2 * n)
                row[2 * k + axis] = sign
                A.append(row)
                margin = sign * (boundary[bound] - x[axis, k]) - radius / 2
                b.append(0.4 * gamma * margin**3)
    return np.array(A).reshape(-1, 2 * n), np.array(b)


def octagon_rows(n: int, limit: float, full_plus_x: bool) -> tuple[np.ndarray, np.ndarray]:
    """V2's eight speed faces per robot, every 45 degrees."""
    A, b = [], []
    for k in range(n):
        for face in range(8):
            row = np.zeros(2 * n)
            row[2 * k : 2 * k + 2] = [math.cos(face * math.pi / 4), math.sin(face * math.pi / 4)]
            A.append(row)
            b.append(limit if face == 0 and full_plus_x else limit * math.cos(math.pi / 8))
    return np.array(A), np.array(b)


def ref_si(
    dxi: np.ndarray,
    x: np.ndarray,
    gamma: float,
    radius: float,
    boundary: np.ndarray | None = None,
    unsafe_gamma: float | None = None,
    solve=dense_qp,
) -> np.ndarray:
    """Classic: scale to 0.2, then min ||u - dxi||^2 over the pairs (and walls) only."""
    n = x.shape[1]
    u = scaled(dxi, 0.2).reshape(-1, order="F")
    A, b = si_rows(x, gamma, radius, boundary, unsafe_gamma)
    return solve(2 * np.eye(2 * n), -2 * u, A, b).reshape((2, n), order="F")


def ref_v2_si(
    dxi: np.ndarray,
    x: np.ndarray,
    gamma: float,
    radius: float,
    limit: float,
    boundary: np.ndarray | None,
    solve=dense_qp,
) -> np.ndarray:
    """V2: no scaling; pairs, walls, the octagon."""
    n = x.shape[1]
    A, b = si_rows(x, gamma, radius, boundary)
    Ao, bo = octagon_rows(n, limit, full_plus_x=boundary is None)
    A, b = np.vstack((A, Ao)), np.concatenate((b, bo))
    u = dxi.reshape(-1, order="F")
    return solve(2 * np.eye(2 * n), -2 * u, A, b).reshape((2, n), order="F")


def ahead(poses: np.ndarray, distance: float) -> np.ndarray:
    return poses[:2] + distance * np.vstack((np.cos(poses[2]), np.sin(poses[2])))


def uni_to_point(dxu: np.ndarray, poses: np.ndarray, distance: float) -> np.ndarray:
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack((c * dxu[0] - distance * s * dxu[1], s * dxu[0] + distance * c * dxu[1]))


def point_to_uni(dxi: np.ndarray, poses: np.ndarray, distance: float, clip: float) -> np.ndarray:
    c, s = np.cos(poses[2]), np.sin(poses[2])
    w = (-s * dxi[0] + c * dxi[1]) / distance
    return np.vstack((c * dxi[0] + s * dxi[1], np.clip(w, -clip, clip)))


def ref_wheel(
    dxu: np.ndarray,
    poses: np.ndarray,
    *,
    gamma: float,
    radius: float,
    distance: float,
    disturbance: float,
    wheel_limit: float,
    base_length: float,
    wheel_radius: float,
    boundary: np.ndarray | None = None,
    obstacles: np.ndarray | None = None,
    solve=dense_qp,
) -> np.ndarray:
    """The differential-drive QP as the reference states it: ``A u >= b`` on wheel speeds."""
    n = poses.shape[1]
    D = np.array(
        [
            [wheel_radius / 2, wheel_radius / 2],
            [-wheel_radius / base_length, wheel_radius / base_length],
        ]
    )
    L = np.diag([1.0, distance]) @ D
    corners = disturbance * np.array([[-1, -1, 1, 1], [-1, 1, 1, -1]])
    p = ahead(poses, distance)
    M = [
        np.array([[math.cos(t), -distance * math.sin(t)], [math.sin(t), distance * math.cos(t)]])
        @ D
        for t in poses[2]
    ]
    A, b = [], []
    for i in range(n - 1):
        for j in range(i + 1, n):
            e = p[:, i] - p[:, j]
            h = e @ e - radius**2
            hi, hj = 2 * e @ M[i], -2 * e @ M[j]
            row = np.zeros(2 * n)
            row[2 * i : 2 * i + 2], row[2 * j : 2 * j + 2] = hi, hj
            A.append(row)
            b.append(-gamma * h**3 - np.min(hi @ corners) - np.min(hj @ corners))
    if obstacles is not None:
        for i in range(n):
            for o in obstacles.T:
                e = p[:, i] - o
                hi = 2 * e @ M[i]
                row = np.zeros(2 * n)
                row[2 * i : 2 * i + 2] = hi
                A.append(row)
                b.append(-gamma * (e @ e - radius**2) ** 3 - np.min(hi @ corners))
    if boundary is not None:
        for k in range(n):
            for axis, sign, bound in ((1, 1, 3), (1, -1, 2), (0, 1, 1), (0, -1, 0)):
                row = np.zeros(2 * n)
                row[2 * k : 2 * k + 2] = -sign * M[k][axis]
                A.append(row)
                margin = sign * (boundary[bound] - p[axis, k]) - radius / 2
                b.append(-0.4 * gamma * margin**3)
    A.extend(-np.eye(2 * n))
    b.extend([-wheel_limit] * (2 * n))
    A.extend(np.eye(2 * n))
    b.extend([-wheel_limit] * (2 * n))
    A, b = np.array(A), np.array(b)
    L_all = np.kron(np.eye(n), L)
    vhat = np.linalg.solve(D, dxu).reshape(-1, order="F")
    H = 2 * L_all.T @ L_all
    f = -2 * L_all.T @ L_all @ vhat
    wheels = solve(H, f, -A, -b).reshape((2, n), order="F")
    return D @ wheels


# --- random configurations ---------------------------------------------------------------------


def spread_points(rng: np.random.Generator, n: int, spacing: float, half: tuple[float, float]):
    points = np.empty((0, 2))
    while points.shape[0] < n:
        p = rng.uniform([-half[0], -half[1]], [half[0], half[1]])
        if points.shape[0] == 0 or np.min(np.linalg.norm(points - p, axis=1)) >= spacing:
            points = np.vstack((points, p))
    return points.T


def inward(rng: np.random.Generator, x: np.ndarray, speed: float) -> np.ndarray:
    """Everyone towards the centroid (many constraints bind), plus noise."""
    towards = x.mean(axis=1, keepdims=True) - x
    return speed * towards / np.max(np.linalg.norm(towards, axis=0)) + rng.normal(0, 0.03, x.shape)


def poses_with_points(
    rng: np.random.Generator, n: int, spacing: float, distance: float, half=(1.2, 0.75)
) -> np.ndarray:
    """Poses ``(3, n)`` whose points ``distance`` ahead are ``spacing`` apart."""
    points = spread_points(rng, n, spacing, half)
    theta = rng.uniform(-np.pi, np.pi, n)
    return np.vstack((points - distance * np.vstack((np.cos(theta), np.sin(theta))), theta))


def pair_violation(points: np.ndarray, u: np.ndarray, gamma: float, radius: float) -> float:
    i, j = np.triu_indices(points.shape[1], 1)
    e = points[:, i] - points[:, j]
    lhs = -2 * np.sum(e * (u[:, i] - u[:, j]), axis=0)
    return float(np.max(lhs - gamma * (np.sum(e * e, axis=0) - radius**2) ** 3))


def wall_violation(points, u, gamma, radius, boundary) -> float:
    worst = -np.inf
    for axis, sign, bound in ((1, 1, 3), (1, -1, 2), (0, 1, 1), (0, -1, 0)):
        margin = sign * (boundary[bound] - points[axis]) - radius / 2
        worst = max(worst, float(np.max(sign * u[axis] - 0.4 * gamma * margin**3)))
    return worst


ARENA = np.array([-1.6, 1.6, -1.0, 1.0])
V2_SI_WALLS = np.array([-1.7, 1.7, -1.1, 1.1])


# --- classic single integrator -----------------------------------------------------------------

CLASSIC_SI = [
    ("create_single_integrator_barrier_certificate", None, None),
    ("create_single_integrator_barrier_certificate_with_boundary", ARENA, None),
    ("create_single_integrator_barrier_certificate2", None, 1e6),
]


@pytest.mark.parametrize(("name", "boundary", "unsafe"), CLASSIC_SI)
@pytest.mark.parametrize("seed", range(3))
def test_classic_si_is_the_reference_optimum_and_holds(name, boundary, unsafe, seed) -> None:
    rng = np.random.default_rng(seed)
    n = 14
    x = spread_points(rng, n, 0.18, (0.7, 0.5))
    if seed == 2:
        x[:, 1] = x[:, 0] + [0.12, 0.0]  # one pair already inside the radius
    dxi = inward(rng, x, 0.4)  # longer than 0.2: the reference scales it first
    certificate = exact(getattr(bc, name))
    out = certificate(dxi, x)
    assert certificate.failures == 0
    gamma = 100
    A, b = si_rows(x, gamma, 0.17, boundary, unsafe)
    u = out.reshape(-1, order="F")
    nominal = scaled(dxi, 0.2).reshape(-1, order="F")
    # A KKT point of the reference's QP (feasible, stationary with multipliers >= 0) ...
    assert kkt_stationarity(2 * np.eye(2 * n), -2 * nominal, A, b, u) <= 1e-8
    if not (unsafe and seed == 2):  # (cvxopt cannot solve gain 1e6 rows to 1e-6)
        # ... and the reference QP's optimum found by another solver.
        np.testing.assert_allclose(out, ref_si(dxi, x, gamma, 0.17, boundary, unsafe), atol=1e-6)
    if unsafe is None:
        assert pair_violation(x, out, gamma, 0.17) <= TOL
    if boundary is not None:
        assert wall_violation(x, out, gamma, 0.17, boundary) <= TOL
    assert np.max(A @ u - b) <= TOL


def test_classic_si_has_no_box_and_the_opt_in_has_one() -> None:
    # A pair 0.1 m apart under certificate2's unsafe gain 1e6: the reference's QP asks them
    # to separate at 34 m/s in total, far above magnitude_limit; nothing bounds that.
    x = np.array([[0.0, 0.1], [0.0, 0.0]])
    certificate = exact(bc.create_single_integrator_barrier_certificate2)
    out = certificate(np.zeros((2, 2)), x)
    need = -1e6 * (0.01 - 0.17**2) ** 3 / (2 * 0.1)
    np.testing.assert_allclose(out, [[-need / 2, need / 2], [0, 0]], atol=1e-6)
    assert need > 30
    boxed = exact(bc.create_single_integrator_barrier_certificate2, bound_components=True)
    with pytest.warns(BarrierFailureWarning, match="QP failed. Commanding zero velocities."):
        np.testing.assert_array_equal(boxed(np.zeros((2, 2)), x), 0.0)
    # The nominal input is scaled to magnitude_limit first (direction kept).
    alone = exact(bc.create_single_integrator_barrier_certificate, magnitude_limit=0.1)
    np.testing.assert_allclose(
        alone(np.array([[3.0], [4.0]]), np.zeros((2, 1))), [[0.06], [0.08]], atol=1e-12
    )


def test_classic_si_answer_is_the_all_pairs_optimum_when_it_exceeds_the_pruning_speed() -> None:
    # Without a box the pruned QP is a relaxation checked against the speed it assumed; a
    # crowd pushed hard from inside (unsafe pairs, gain 1e6) needs the rebuild.
    rng = np.random.default_rng(4)
    x = spread_points(rng, 30, 0.2, (1.0, 0.6))
    x[:, 1] = x[:, 0] + [0.14, 0.0]
    certificate = exact(bc.create_single_integrator_barrier_certificate2)
    dxi = inward(rng, x, 0.2)
    out = certificate(dxi, x)
    assert np.max(np.abs(out)) > 0.2
    np.testing.assert_allclose(out, ref_si(dxi, x, 100, 0.17, None, 1e6), atol=1e-6)


# --- classic unicycle --------------------------------------------------------------------------

CLASSIC_UNI = [
    ("create_unicycle_barrier_certificate", 100, None, None),
    ("create_unicycle_barrier_certificate_with_boundary", 100, ARENA, None),
    ("create_unicycle_barrier_certificate2", 500, None, 1e6),
]


@pytest.mark.parametrize(("name", "gamma", "boundary", "unsafe"), CLASSIC_UNI)
@pytest.mark.parametrize("seed", range(3))
def test_classic_unicycle_is_the_reference_optimum_and_holds(
    name, gamma, boundary, unsafe, seed
) -> None:
    rng = np.random.default_rng(10 + seed)
    n = 12
    poses = poses_with_points(rng, n, 0.18, 0.05, (0.7, 0.5))
    points = ahead(poses, 0.05)
    dxu = np.vstack((rng.uniform(-0.3, 0.3, n), rng.uniform(-4, 4, n)))
    certificate = exact(getattr(bc, name))
    out = certificate(dxu, poses)
    assert certificate.failures == 0
    # The reference: point velocities, scaled to 0.2 (its SI default), certified with
    # radius 0.12 + 0.05, mapped back with w clipped to pi.
    safe = ref_si(uni_to_point(dxu, poses, 0.05), points, gamma, 0.17, boundary, unsafe)
    np.testing.assert_allclose(out, point_to_uni(safe, poses, 0.05, np.pi), atol=1e-5)
    unclipped = np.abs(out[1]) < np.pi - 1e-9
    assert np.any(unclipped)
    realised = uni_to_point(out, poses, 0.05)
    assert np.max(np.abs(realised[:, unclipped] - safe[:, unclipped])) <= 1e-5


def test_classic_unicycle_ignores_magnitude_limit_unless_asked() -> None:
    poses = np.array([[0.0, 1.0], [0.0, 0.5], [0.0, 0.0]])
    dxu = np.array([[0.5, 0.0], [0.0, 0.0]])
    default = exact(bc.create_unicycle_barrier_certificate, magnitude_limit=0.1)(dxu, poses)
    np.testing.assert_allclose(default[0], [0.2, 0.0], atol=1e-12)  # the reference's 0.2
    applied = exact(
        bc.create_unicycle_barrier_certificate, magnitude_limit=0.1, apply_magnitude_limit=True
    )(dxu, poses)
    np.testing.assert_allclose(applied[0], [0.1, 0.0], atol=1e-12)


# --- classic differential drive ----------------------------------------------------------------

DD = [
    ("create_unicycle_differential_drive_barrier_certificate", bc, 0.17, None, {}),
    ("create_unicycle_differential_drive_barrier_certificate_with_boundary", bc, 0.17, ARENA, {}),
    ("create_robust_barriers", bc2, 0.12, None, {}),
]


@pytest.mark.parametrize(("name", "module", "radius", "boundary", "_"), DD)
@pytest.mark.parametrize("with_obstacles", [False, True])
def test_differential_drive_is_the_reference_optimum_and_holds(
    name, module, radius, boundary, _, with_obstacles
) -> None:
    rng = np.random.default_rng(20 + with_obstacles)
    n = 10
    poses = poses_with_points(rng, n, radius + 0.04, 0.05, (0.8, 0.5))
    dxu = np.vstack((rng.uniform(-0.2, 0.2, n), rng.uniform(-3, 3, n)))
    obstacles = spread_points(rng, 6, 0.05, (0.9, 0.6)) if with_obstacles else np.empty((2, 0))
    if with_obstacles:  # keep the start outside the obstacles' radius
        points = ahead(poses, 0.05)
        gaps = np.linalg.norm(points[:, :, None] - obstacles[:, None, :], axis=0)
        obstacles = obstacles[:, np.min(gaps, axis=0) > radius + 0.03]
        assert obstacles.shape[1] >= 2
    certificate = exact(getattr(module, name))
    out = certificate(dxu, poses, obstacles if with_obstacles else np.empty(0))
    assert certificate.failures == 0, certificate.last_status
    expected = ref_wheel(
        dxu,
        poses,
        gamma=150,
        radius=radius,
        distance=0.05,
        disturbance=5,
        wheel_limit=12.5,
        base_length=0.105,
        wheel_radius=0.016,
        boundary=boundary,
        obstacles=obstacles if with_obstacles else None,
    )
    np.testing.assert_allclose(out, expected, atol=2e-4)
    # The certified constraints, from the QP the certificate built (every row kept holds),
    # and the wheel limits from the answer itself.
    problem = certificate.last_problem
    wheels = np.linalg.solve(np.array([[0.008, 0.008], [-0.016 / 0.105, 0.016 / 0.105]]), out)
    assert np.max(np.abs(wheels)) <= 12.5 + 1e-6
    assert np.max(problem.G @ wheels.reshape(-1, order="F") - problem.h) <= TOL


def test_differential_drive_limits_and_call_forms() -> None:
    grid = np.mgrid[-1.4:1.5:0.4, -0.75:0.8:0.5].reshape(2, -1)[:, :31]  # 0.4 m x 0.5 m
    poses = np.vstack((grid, np.zeros(31)))
    certificate = bc.create_unicycle_differential_drive_barrier_certificate()
    with pytest.raises(ValueError, match="x has 31 robots; more than max_num_robots=30"):
        certificate(np.zeros((2, 31)), poses)
    roomy = bc.create_unicycle_differential_drive_barrier_certificate(max_num_robots=40)
    np.testing.assert_array_equal(roomy(np.zeros((2, 31)), poses), 0.0)
    assert roomy.failures == 0
    with pytest.raises(TypeError, match="max_num_robots must be an integer"):
        bc.create_unicycle_differential_drive_barrier_certificate(max_num_robots=30.5)
    with pytest.raises(ValueError, match="max_num_obstacle_points=2"):
        bc.create_unicycle_differential_drive_barrier_certificate(max_num_obstacle_points=2)(
            np.zeros((2, 1)), np.zeros((3, 1)), np.ones((2, 3))
        )
    robust = bc2.create_robust_barriers()
    with pytest.raises(TypeError, match="needs obstacles"):
        robust(np.zeros((2, 2)), poses[:, :2])
    with pytest.raises(ValueError, match=r"obstacles must have shape \(2, N\); got \(3, 2\)"):
        robust(np.zeros((2, 2)), poses[:, :2], np.ones((3, 2)))
    out = robust(np.zeros((2, 2)), poses[:, :2], np.empty(0))
    assert isinstance(out, np.ndarray) and not isinstance(out, np.matrix)
    assert robust(np.zeros((2, 0)), np.zeros((3, 0)), np.empty(0)).shape == (2, 0)
    sig = inspect.signature(bc2.create_robust_barriers)
    assert {k: p.default for k, p in sig.parameters.items()} == {
        "max_num_obstacles": 100,
        "max_num_robots": 30,
        "d": 5,
        "wheel_vel_limit": 12.5,
        "base_length": 0.105,
        "wheel_radius": 0.016,
        "projection_distance": 0.05,
        "gamma": 150,
        "safety_radius": 0.12,
    }


# --- V2 ----------------------------------------------------------------------------------------

V2_SI = [
    ("create_si_barrier_certificate", None),
    ("create_si_barrier_certificate_with_boundary", V2_SI_WALLS),
]


@pytest.mark.parametrize(("name", "boundary"), V2_SI)
@pytest.mark.parametrize("seed", range(3))
def test_v2_si_is_the_reference_optimum_holds_and_takes_points_or_poses(
    name, boundary, seed
) -> None:
    rng = np.random.default_rng(30 + seed)
    n = 14
    x = spread_points(rng, n, 0.16, (0.7, 0.5))
    if seed == 2:
        x[:, 0] = [1.62, 0.0]  # outside the wall margin 1.7 - 0.075
    dxi = inward(rng, x, 0.35)  # not scaled by V2: the octagon bounds the answer
    poses = np.vstack((x, rng.uniform(-np.pi, np.pi, n)))
    certificate = exact(getattr(v2, name))
    out = certificate(dxi, poses)
    assert certificate.failures == 0
    np.testing.assert_allclose(out, ref_v2_si(dxi, x, 100, 0.15, 0.2, boundary), atol=1e-6)
    assert pair_violation(x, out, 100, 0.15) <= TOL
    if boundary is not None:
        assert wall_violation(x, out, 100, 0.15, boundary) <= TOL
    A, b = octagon_rows(n, 0.2, boundary is None)
    assert np.max(A @ out.reshape(-1, order="F") - b) <= TOL
    # (2, N) points and (3, N) poses: the same answer, from a fresh certificate too.
    np.testing.assert_allclose(exact(getattr(v2, name))(dxi, x), out, atol=1e-9)
    # The classic module's V2 names are these.
    assert getattr(bc, name) is getattr(v2, name)


V2_UNI = [
    ("create_uni_barrier_certificate", 100, 0.15, 0.05, None),
    ("create_uni_barrier_certificate_with_boundary", 150, 0.12, 0.03, ARENA),
]


@pytest.mark.parametrize(("name", "gamma", "radius", "distance", "boundary"), V2_UNI)
@pytest.mark.parametrize("seed", range(3))
def test_v2_unicycle_is_the_reference_optimum_and_holds(
    name, gamma, radius, distance, boundary, seed
) -> None:
    rng = np.random.default_rng(40 + seed)
    n = 12
    point_radius = radius + 2 * distance
    poses = poses_with_points(rng, n, point_radius + 0.01, distance, (0.8, 0.55))
    dxu = np.vstack((rng.uniform(-0.3, 0.3, n), rng.uniform(-6, 6, n)))
    certificate = exact(getattr(v2, name))
    out = certificate(dxu, poses)
    assert certificate.failures == 0
    points = ahead(poses, distance)
    safe = ref_v2_si(uni_to_point(dxu, poses, distance), points, gamma, point_radius, 0.2, boundary)
    # V2's mapping back has no clip: the points get exactly the certified velocities.
    np.testing.assert_allclose(out, point_to_uni(safe, poses, distance, np.inf), atol=1e-5)
    realised = uni_to_point(out, poses, distance)
    assert pair_violation(points, realised, gamma, point_radius) <= TOL
    assert np.max(np.abs(out[1])) > np.pi  # the classic mapping would have clipped these


def test_v2_unicycle_with_boundary_obstacles_as_the_reference_and_static_opt_in() -> None:
    rng = np.random.default_rng(50)
    poses = poses_with_points(rng, 8, 0.2, 0.03, (0.8, 0.5))
    obstacles = np.array([[1.3, -1.2, 0.0], [0.7, -0.7, 0.9]])
    dxu = np.vstack((rng.uniform(0.1, 0.2, 8), rng.uniform(-1, 1, 8)))
    certificate = exact(v2.create_uni_barrier_certificate_with_boundary)
    out = certificate(dxu, poses, obstacles=obstacles)
    # The reference: obstacles are extra single integrators with zero nominal velocity.
    points = np.hstack((ahead(poses, 0.03), obstacles))
    nominal = np.hstack((uni_to_point(dxu, poses, 0.03), np.zeros((2, 3))))
    safe = ref_v2_si(nominal, points, 150, 0.18, 0.2, ARENA)[:, :8]
    np.testing.assert_allclose(out, point_to_uni(safe, poses, 0.03, np.inf), atol=1e-5)
    # In closed loop a robot driven at an obstacle point comes far closer than 0.18 m; with
    # static_obstacles it keeps the radius.
    closest = {}
    for static in (False, True):
        cert = exact(v2.create_uni_barrier_certificate_with_boundary, static_obstacles=static)
        pose = np.array([[-0.6, 1.0], [0.0, -0.6], [0.0, np.pi]])
        obstacle = np.array([[0.0], [0.0]])
        gap = np.inf
        for _ in range(240):
            dxu = cert(np.array([[0.2, 0.0], [0.0, 0.0]]), pose, obstacles=obstacle)
            pose = pose + 0.033 * np.vstack(
                (dxu[0] * np.cos(pose[2]), dxu[0] * np.sin(pose[2]), dxu[1])
            )
            gap = min(gap, float(np.linalg.norm(ahead(pose, 0.03)[:, 0] - obstacle[:, 0])))
        assert cert.failures == 0
        closest[static] = gap
    assert closest[False] < 0.1
    assert closest[True] >= 0.18 - 1e-3
    dxu = np.zeros((2, 8))
    with pytest.raises(TypeError, match="takes no obstacles"):
        v2.create_uni_barrier_certificate()(dxu, poses, obstacles=obstacles)
    with pytest.raises(ValueError, match=r"obstacles must have shape \(2, N\)"):
        certificate(dxu, poses, obstacles=np.ones((3, 2)))


def test_v2_octagon_and_one_robot_are_as_the_reference() -> None:
    far = np.array([[0.0, 1.0], [0.0, 0.5]])
    si = exact(v2.create_si_barrier_certificate)
    # The +x face of create_si_barrier_certificate is at m, the others at m cos(pi / 8).
    out = si(np.array([[5.0, -5.0], [0.0, 0.0]]), far)
    np.testing.assert_allclose(out[0], [0.2, -0.2 * math.cos(math.pi / 8)], atol=1e-9)
    walls = exact(v2.create_si_barrier_certificate_with_boundary)
    out = walls(np.array([[5.0, -5.0], [0.0, 0.0]]), far)
    np.testing.assert_allclose(out[0], [0.2 * math.cos(math.pi / 8)] * 2 * np.array([1, -1]))
    np.testing.assert_array_equal(walls.boundary, V2_SI_WALLS)
    # Fewer than two robots: the nominal input comes back untouched (no octagon, no walls).
    for certificate, x in ((si, np.zeros((3, 1))), (walls, np.array([[1.69], [0.0]]))):
        np.testing.assert_array_equal(certificate(np.array([[3.0], [1.0]]), x), [[3.0], [1.0]])
    uni = exact(v2.create_uni_barrier_certificate_with_boundary)
    lone = np.array([[9.0], [9.0]])
    np.testing.assert_array_equal(uni(lone, np.zeros((3, 1)), obstacles=np.ones((2, 4))), lone)


def test_v2_signatures_and_defaults() -> None:
    def defaults(function):
        return {
            k: p.default
            for k, p in inspect.signature(function).parameters.items()
            if p.kind is not p.KEYWORD_ONLY
        }

    assert defaults(v2.create_si_barrier_certificate) == {
        "safety_radius": 0.15,
        "barrier_gain": 100.0,
        "magnitude_limit": 0.2,
    }
    assert list(defaults(v2.create_si_barrier_certificate_with_boundary)) == [
        "safety_radius",
        "barrier_gain",
        "magnitude_limit",
        "boundary_points",
    ]
    assert defaults(v2.create_uni_barrier_certificate) == {
        "barrier_gain": 100.0,
        "safety_radius": 0.15,
        "projection_distance": 0.05,
        "velocity_magnitude_limit": 0.2,
    }
    assert defaults(v2.create_uni_barrier_certificate_with_boundary) == {
        "safety_radius": 0.12,
        "barrier_gain": 150.0,
        "projection_distance": 0.03,
        "velocity_magnitude_limit": 0.2,
        "boundary_points": None,
    }
    # Positional calls in V2's order.
    assert v2.create_si_barrier_certificate(0.2, 50).safety_radius == 0.2
    assert v2.create_uni_barrier_certificate_with_boundary(0.1, 100, 0.05).safety_radius == (
        pytest.approx(0.2)
    )
    public = {n for n in dir(v2) if n.startswith("create_")}
    assert public == set(v2.__all__) - {"np"}
    assert v2._solve_qp is bc._solve_qp


# --- _solve_qp ---------------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_solve_qp_is_the_reference_helper(seed: int) -> None:
    rng = np.random.default_rng(60 + seed)
    n = 5
    vhat = rng.normal(0, 0.3, (2, n))
    A = rng.normal(0, 1, (12, 2 * n))
    b = rng.uniform(0.01, 0.2, 12)
    out = bc._solve_qp(n, vhat, A, b, solver="osqp")
    expected = dense_qp(2 * np.eye(2 * n), -2 * vhat.reshape(-1, order="F"), A, b)
    assert out.shape == (2, n)
    np.testing.assert_allclose(out.reshape(-1, order="F"), expected, atol=1e-6)
    assert np.max(A @ out.reshape(-1, order="F") - b) <= TOL
    # The sensor example's form: one robot, a (2,) nominal, b of shape (K,).
    single = v2._solve_qp(1, np.array([0.3, 0.0]), np.array([[1.0, 0.0]]), np.array([0.1]))
    np.testing.assert_allclose(single, [[0.1], [0.0]], atol=3e-4)  # cvxopt's loose stop
    # Infeasible: None, nothing warned.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert (
            v2._solve_qp(
                1, np.zeros(2), np.array([[1.0, 0], [-1.0, 0]]), [-1.0, -1.0], solver="osqp"
            )
            is None
        )


def test_solve_qp_names_the_bad_argument() -> None:
    with pytest.raises(ValueError, match=r"A must have shape \(K, 4\)"):
        v2._solve_qp(2, np.zeros((2, 2)), np.zeros((3, 3)), np.zeros(3))
    with pytest.raises(ValueError, match="b must have 3 entries"):
        v2._solve_qp(2, np.zeros((2, 2)), np.zeros((3, 4)), np.zeros(2))
    with pytest.raises(ValueError, match="vhat must have 2 N = 6 entries"):
        v2._solve_qp(3, np.zeros((2, 2)), np.zeros((3, 4)), np.zeros(3))


# --- the default solve: the reference's cvxopt, stopped where rps stops it --------------------


def assert_loose_not_optimal(out: np.ndarray, loose: np.ndarray, optimum: np.ndarray) -> None:
    """The default is the reference's early stop to rounding, and measurably not the optimum."""
    np.testing.assert_allclose(out, loose, atol=1e-9)
    assert np.max(np.abs(out - optimum)) > 1e-4


@pytest.mark.parametrize(("name", "boundary", "unsafe"), CLASSIC_SI)
def test_classic_si_default_is_the_reference_cvxopt_stop(name, boundary, unsafe) -> None:
    rng = np.random.default_rng(70)
    x = spread_points(rng, 14, 0.18, (0.7, 0.5))
    dxi = inward(rng, x, 0.4)
    certificate = getattr(bc, name)()
    out = certificate(dxi, x)
    assert certificate.failures == 0
    loose = ref_si(dxi, x, 100, 0.17, boundary, unsafe, solve=loose_qp)
    assert_loose_not_optimal(out, loose, ref_si(dxi, x, 100, 0.17, boundary, unsafe))
    # An interior point: every certified row holds strictly.
    A, b = si_rows(x, 100, 0.17, boundary, unsafe)
    assert np.max(A @ out.reshape(-1, order="F") - b) < 0


def test_classic_unicycle_and_wheel_default_are_the_reference_cvxopt_stop() -> None:
    rng = np.random.default_rng(71)
    n = 12
    poses = poses_with_points(rng, n, 0.18, 0.05, (0.7, 0.5))
    dxu = np.vstack((rng.uniform(-0.3, 0.3, n), rng.uniform(-4, 4, n)))
    out = bc.create_unicycle_barrier_certificate_with_boundary()(dxu, poses)
    points, nominal = ahead(poses, 0.05), uni_to_point(dxu, poses, 0.05)
    loose = ref_si(nominal, points, 100, 0.17, ARENA, solve=loose_qp)
    optimum = ref_si(nominal, points, 100, 0.17, ARENA)
    assert_loose_not_optimal(
        out, point_to_uni(loose, poses, 0.05, np.pi), point_to_uni(optimum, poses, 0.05, np.pi)
    )
    wheel = {
        "gamma": 150,
        "radius": 0.17,
        "distance": 0.05,
        "disturbance": 5,
        "wheel_limit": 12.5,
        "base_length": 0.105,
        "wheel_radius": 0.016,
        "boundary": ARENA,
    }
    poses = poses_with_points(rng, 10, 0.21, 0.05, (0.8, 0.5))
    dxu = np.vstack((rng.uniform(-0.2, 0.2, 10), rng.uniform(-3, 3, 10)))
    certificate = bc.create_unicycle_differential_drive_barrier_certificate_with_boundary()
    out = certificate(dxu, poses)
    assert certificate.failures == 0
    np.testing.assert_allclose(out, ref_wheel(dxu, poses, **wheel, solve=loose_qp), atol=1e-9)
    # quadprog's name solves exactly, as the reference's quadprog does.
    exact_wheel = bc.create_unicycle_differential_drive_barrier_certificate()(dxu, poses)
    wheel["boundary"] = None
    np.testing.assert_allclose(exact_wheel, ref_wheel(dxu, poses, **wheel), atol=2e-4)


@pytest.mark.parametrize(("name", "boundary"), V2_SI)
def test_v2_si_default_is_the_reference_cvxopt_stop(name, boundary) -> None:
    rng = np.random.default_rng(72)
    x = spread_points(rng, 14, 0.16, (0.7, 0.5))
    dxi = inward(rng, x, 0.35)
    certificate = getattr(v2, name)()
    out = certificate(dxi, x)
    assert certificate.failures == 0
    assert certificate.last_status == "optimal"  # V2 takes nothing else
    loose = ref_v2_si(dxi, x, 100, 0.15, 0.2, boundary, solve=loose_qp)
    assert_loose_not_optimal(out, loose, ref_v2_si(dxi, x, 100, 0.15, 0.2, boundary))


@pytest.mark.parametrize(("name", "gamma", "radius", "distance", "boundary"), V2_UNI)
def test_v2_unicycle_default_is_the_reference_cvxopt_stop(
    name, gamma, radius, distance, boundary
) -> None:
    rng = np.random.default_rng(73)
    n = 12
    point_radius = radius + 2 * distance
    poses = poses_with_points(rng, n, point_radius + 0.01, distance, (0.8, 0.55))
    dxu = np.vstack((rng.uniform(-0.3, 0.3, n), rng.uniform(-6, 6, n)))
    out = getattr(v2, name)()(dxu, poses)
    points, nominal = ahead(poses, distance), uni_to_point(dxu, poses, distance)
    loose = ref_v2_si(nominal, points, gamma, point_radius, 0.2, boundary, solve=loose_qp)
    optimum = ref_v2_si(nominal, points, gamma, point_radius, 0.2, boundary)
    assert_loose_not_optimal(
        out,
        point_to_uni(loose, poses, distance, np.inf),
        point_to_uni(optimum, poses, distance, np.inf),
    )


def test_v2_solve_qp_default_is_the_reference_cvxopt_stop_and_none_when_not_optimal() -> None:
    rng = np.random.default_rng(74)
    n = 5
    vhat = rng.normal(0, 0.3, (2, n))
    A = rng.normal(0, 1, (12, 2 * n))
    b = rng.uniform(0.01, 0.2, 12)
    H, f = 2 * np.eye(2 * n), -2 * vhat.reshape(-1, order="F")
    out = v2._solve_qp(n, vhat, A, b).reshape(-1, order="F")
    np.testing.assert_allclose(out, loose_qp(H, f, A, b), atol=1e-9)
    assert np.max(np.abs(out - dense_qp(H, f, A, b))) > 1e-5
    # Infeasible: cvxopt does not reach 'optimal' in 50 iterations, V2 returns None.
    infeasible = (np.array([[1.0, 0], [-1.0, 0]]), np.array([-1.0, -1.0]))
    assert v2._solve_qp(1, np.zeros(2), *infeasible) is None


def test_an_infeasible_classic_qp_takes_cvxopts_stop_outside_it() -> None:
    # A robot past the wall margin, every component boxed by 0.2 m/s: the wall asks for more.
    x, dxi = np.array([[1.75], [0.0]]), np.array([[0.1], [0.0]])
    classic = bc.create_single_integrator_barrier_certificate_with_boundary(bound_components=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        out = classic(dxi, x)
    # cvxopt stops 'optimal' at feastol 1e-2 outside the box it was given, as the reference's
    # does: nothing brakes, and the answer breaks the box by 0.16 m/s.
    assert (classic.failures, classic.last_status) == (0, "optimal")
    assert out[0, 0] == pytest.approx(-0.36, abs=0.01)
    assert classic.last_residual == pytest.approx(0.16, abs=0.01)
    # (V2 takes only 'optimal' and brakes otherwise: the failure test below.)


def test_the_reference_solve_leaves_cvxopt_global_options_alone() -> None:
    solvers = pytest.importorskip("cvxopt.solvers")
    before = dict(solvers.options)
    x = np.array([[0.0, 0.2], [0.0, 0.0]])
    v2.create_si_barrier_certificate()(np.array([[0.2, -0.2], [0.0, 0.0]]), x)
    assert dict(solvers.options) == before
    with pytest.raises(
        ValueError, match=r"solver must be one of \('cvxopt', 'osqp'\); got 'mosek'"
    ):
        bc.create_single_integrator_barrier_certificate(solver="mosek")


# --- messages and failures ---------------------------------------------------------------------


def test_error_messages_name_the_bad_argument() -> None:
    with pytest.raises(ValueError, match=r"x must have shape \(2, 3\) or \(3, 3\); got \(4, 3\)"):
        v2.create_si_barrier_certificate()(np.zeros((2, 3)), np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"x must have shape \(2, 3\); got \(3, 3\)"):
        bc.create_single_integrator_barrier_certificate()(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"x must have shape \(3, 2\); got \(2, 2\)"):
        v2.create_uni_barrier_certificate()(np.zeros((2, 2)), np.zeros((2, 2)))
    with pytest.raises(ValueError, match=r"dxu must have shape \(2, N\)"):
        bc.create_unicycle_differential_drive_barrier_certificate()(
            np.zeros((3, 2)), np.zeros((3, 2))
        )
    with pytest.raises(ValueError, match="unsafe_barrier_gain must be finite and positive"):
        bc.create_single_integrator_barrier_certificate2(unsafe_barrier_gain=0)
    with pytest.raises(ValueError, match="magnitude_limit must be finite and positive"):
        v2.create_uni_barrier_certificate(velocity_magnitude_limit=-1)
    with pytest.raises(ValueError, match="disturbance must be finite and non-negative"):
        bc2.create_robust_barriers(d=-1)
    with pytest.raises(TypeError, match="takes no obstacles"):
        bc.create_unicycle_barrier_certificate()(
            np.zeros((2, 1)), np.zeros((3, 1)), obstacles=np.ones((2, 1))
        )


def test_v2_failure_brakes_warns_every_time_and_counts() -> None:
    # A robot 0.275 m past the wall margin would have to come back at 0.83 m/s: more than
    # the octagon allows, so the QP is infeasible.
    x = np.array([[1.9, 0.0], [0.0, 0.0]])
    certificate = v2.create_si_barrier_certificate_with_boundary()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for _ in range(3):
            np.testing.assert_array_equal(certificate(np.zeros((2, 2)), x), 0.0)
    texts = [str(w.message) for w in caught if issubclass(w.category, UserWarning)]
    assert (
        texts
        == ["create_si_barrier_certificate_with_boundary: QP failed. Commanding zero velocities."]
        * 3
    )
    assert certificate.failures == 3
    uni = v2.create_uni_barrier_certificate()
    poses = np.array([[0.0, 0.08], [0.0, 0.0], [0.0, np.pi]])  # points 0.02 m apart
    with pytest.warns(BarrierFailureWarning, match="create_uni_barrier_certificate: QP failed"):
        np.testing.assert_array_equal(uni(np.zeros((2, 2)), poses), 0.0)
    assert uni.failures == 1


# --- scripts in the classic and V2 forms -------------------------------------------------------


@pytest.mark.parametrize("script", ["barriers_classic.py", "barriers_v2.py"])
def test_scripts_using_every_name_run_through_the_console_command(script: str) -> None:
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "robotarium_experiments.cli",
            "script",
            str(REPO / "examples" / script),
            "--fast",
            "--backend",
            "kinematic",
        ],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    phases = re.findall(r"phase (\S+) closest ([\d.]+) radius ([\d.]+)", result.stdout)
    expected = (
        {n for n, *_ in CLASSIC_SI + CLASSIC_UNI + DD}
        if script == "barriers_classic.py"
        else {n for n, _ in V2_SI} | {n for n, *_ in V2_UNI} | {"_solve_qp"}
    )
    assert {name for name, _, _ in phases} == expected
    for name, closest, radius in phases:
        assert float(closest) >= float(radius) - 2e-3, name
    # The robots came closer than they started (0.35 m apart): the barriers had work to do.
    assert min(float(c) for _, c, _ in phases) < 0.35 - 0.05
    # Each release's own words for a clean run (the V2 script runs as V2, its report too).
    clean = (
        "No errors in your simulation!"
        if script == "barriers_classic.py"
        else "No errors or warnings in your simulation!  Your script will run on the Robotarium!"
    )
    assert clean in result.stdout
    assert "Warning" not in result.stderr


# --- against the reference itself --------------------------------------------------------------

REFERENCE = {c: Path(f"/tmp/ref/{c}") for c in ("5f4b290", "8f00bdc", "b23069e")}

#: Names whose certificates take obstacle points (the reference's with-boundary
#: differential-drive version raises for any; not compared).
WITH_OBSTACLES = {
    "create_unicycle_differential_drive_barrier_certificate",
    "create_uni_barrier_certificate_with_boundary",
}

#: Projection distance of each unicycle name (its answers' w compared as l w).
LOOK_AHEAD = {
    **{name: 0.05 for name, *_ in CLASSIC_UNI + DD},
    "create_uni_barrier_certificate": 0.05,
    "create_uni_barrier_certificate_with_boundary": 0.03,
}

COMPARE = r"""
import json, sys
import numpy as np
import rps.utilities.barrier_certificates as b
if sys.argv[1] == "tight":  # undo the reference's loosened cvxopt options (module level)
    from cvxopt import solvers
    solvers.options.clear()
    solvers.options.update(show_progress=False, reltol=1e-10, abstol=1e-10, feastol=1e-10,
                           maxiters=200)
cases = json.load(sys.stdin)
out = {}
for case in cases:
    f = getattr(b, case["name"])()
    args = [np.array(case["u"]), np.array(case["x"])]
    if "obstacles" in case:
        args.append(np.array(case["obstacles"]))
    out[case["key"]] = np.asarray(f(*args)).tolist()
print(json.dumps(out))
"""


@pytest.mark.slow
@pytest.mark.parametrize("commit", sorted(REFERENCE))
def test_against_the_reference_run_in_a_subprocess(commit: str) -> None:
    pytest.importorskip("cvxopt")
    if not REFERENCE[commit].is_dir():
        pytest.skip(f"the reference is not unpacked at {REFERENCE[commit]}")
    if commit == "5f4b290":
        pytest.importorskip("quadprog")
    import json

    rng = np.random.default_rng(70)
    cases, ours = [], {}
    names = (
        [n for n, *_ in CLASSIC_SI] + [n for n, *_ in CLASSIC_UNI] + [n for n, *_ in DD[:2]]
        if commit != "b23069e"
        else [n for n, _ in V2_SI] + [n for n, *_ in V2_UNI]
    )
    if commit == "8f00bdc":  # calls quadprog without importing it
        names.remove("create_unicycle_differential_drive_barrier_certificate")
    module = v2 if commit == "b23069e" else bc
    for name in names:
        for k in range(3):
            n = 8
            poses = poses_with_points(rng, n, 0.3, 0.05, (0.8, 0.5))
            if "single" in name or name.startswith("create_si"):
                u, x = inward(rng, poses[:2], 0.3), poses[:2]
            else:
                u, x = np.vstack((rng.uniform(-0.2, 0.2, n), rng.uniform(-2, 2, n))), poses
            key = f"{name}/{k}"
            case = {"name": name, "key": key, "u": u.tolist(), "x": x.tolist()}
            args = [u, x]
            if k == 2 and name in WITH_OBSTACLES:
                # Obstacle points clear of every robot's point (a safe start).
                obstacles = spread_points(rng, 4, 0.1, (1.0, 0.7))
                gaps = np.linalg.norm(
                    ahead(poses, 0.05)[:, :, None] - obstacles[:, None, :], axis=0
                )
                obstacles = obstacles[:, np.min(gaps, axis=0) > 0.25]
                assert obstacles.shape[1] >= 1
                case["obstacles"] = obstacles.tolist()
                args.append(obstacles)
            cases.append(case)
            factory = getattr(module, name)
            ours[key] = {
                "tight": exact(factory)(*args),
                "as_is": factory()(*args),
                "solves_like_reference": "solver" in inspect.signature(factory).parameters,
            }
    for mode in ("tight", "as_is"):
        result = subprocess.run(
            [sys.executable, "-c", COMPARE, mode],
            input=json.dumps(cases),
            capture_output=True,
            text=True,
            env={**os.environ, "PYTHONPATH": str(REFERENCE[commit])},
            timeout=300,
            check=False,
        )
        assert result.returncode == 0, result.stderr
        theirs = json.loads(result.stdout.strip().splitlines()[-1])
        for key, answers in ours.items():
            # "tight": the reference's code with cvxopt's tolerances at 1e-10 gives our
            # optimum (solver="osqp"); "as_is": its own 1e-2 tolerances and 50 iterations give
            # our default, the same solve (the quadprog names: the optimum, centimetres per
            # second from the reference's loosened cvxopt in the tight mode's place).
            # Compared as point velocities: [v; l w].
            atol = 1e-5 if mode == "tight" else 1e-8 if answers["solves_like_reference"] else 0.03
            scale = np.array([[1.0], [LOOK_AHEAD.get(key.split("/")[0], 1.0)]])
            np.testing.assert_allclose(
                scale * answers[mode],
                scale * np.array(theirs[key]),
                atol=atol,
                err_msg=f"{mode} {key}",
            )
