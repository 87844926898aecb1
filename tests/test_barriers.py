"""Barrier QP machinery and the rps-named certificates: residuals, pruning, braking, safety."""

from __future__ import annotations

import inspect
import math
import sys
import warnings

import numpy as np
import pytest
import qpsolvers
import scipy.sparse as sp

from robotarium_sim import events
from robotarium_sim.barriers import (
    BarrierFailureWarning,
    WarmStart,
    build_si_barrier_qp,
    build_si_barrier_qp_with_keys,
    constraint_residual,
    pair_cutoff_distance,
    scale_to_magnitude,
    si_pair_cutoff,
    solve_barrier_qp,
)
from robotarium_sim.barriers.problem import BarrierProblem
from robotarium_sim.barriers.solver import preset_for
from robotarium_sim.barriers.wheel_qp import build_unicycle_wheel_qp, wheel_matrix
from robotarium_sim.utilities import barrier_certificates as bc

GAMMA, RADIUS, LIMIT = 100.0, 0.17, 0.2
ARENA = np.array([-1.6, 1.6, -1.0, 1.0])
DT = 0.033


def random_points(
    rng: np.random.Generator, n: int, spacing: float, width: float, height: float
) -> np.ndarray:
    """``n`` points ``(2, n)`` at least ``spacing`` apart, uniform in a centred rectangle."""
    points = np.empty((0, 2))
    for _ in range(200_000):
        p = rng.uniform([-width / 2, -height / 2], [width / 2, height / 2])
        if points.shape[0] == 0 or np.min(np.hypot(*(points - p).T)) >= spacing:
            points = np.vstack((points, p))
            if points.shape[0] == n:
                return points.T
    raise AssertionError("could not place the points")


def compressing_nominal(rng: np.random.Generator, x: np.ndarray) -> np.ndarray:
    """Everyone towards the centroid at full speed, plus noise: many constraints bind."""
    towards = x.mean(axis=1, keepdims=True) - x
    return scale_to_magnitude(5.0 * towards + rng.normal(0.0, 0.05, x.shape), LIMIT)


def all_pair_violation(x: np.ndarray, u: np.ndarray, gamma: float, radius: float) -> float:
    """Largest violation over EVERY pair (kept or pruned) of the pair constraint."""
    i, j = np.triu_indices(x.shape[1], 1)
    d = x[:, i] - x[:, j]
    lhs = -2.0 * np.sum(d * (u[:, i] - u[:, j]), axis=0)
    rhs = gamma * (np.sum(d * d, axis=0) - radius**2) ** 3
    return float(np.max(lhs - rhs))


def solve_si(
    u: np.ndarray, x: np.ndarray, boundary: np.ndarray | None = None, prune: bool = True
) -> tuple[qpsolvers.Problem, np.ndarray]:
    problem = build_si_barrier_qp(
        u,
        x,
        barrier_gain=GAMMA,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
        boundary=boundary,
        prune=prune,
    )
    result = solve_barrier_qp(problem)
    assert result.ok, result.status
    assert result.x is not None
    return problem, result.x


# --- the QP: residuals and pruning -----------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_every_constraint_holds_to_1e_6_on_dense_configurations(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(40, 61))
    x = random_points(rng, n, spacing=0.175, width=2.4, height=1.5)
    boundary = np.array([-1.3, 1.3, -0.85, 0.85]) if seed % 2 else None
    problem, u = solve_si(compressing_nominal(rng, x), x, boundary)

    assert problem.G is not None and problem.h is not None
    active = int(np.count_nonzero(problem.G @ u >= problem.h - 1e-7))
    assert active >= 15  # a crowd under compression: many constraints bind
    assert constraint_residual(problem, u) <= 1e-6
    # Pruned pairs hold too: check every pair, and the box.
    assert all_pair_violation(x, u.reshape((2, n), order="F"), GAMMA, RADIUS) <= 1e-6
    assert np.max(np.abs(u)) <= LIMIT + 1e-6


@pytest.mark.parametrize("seed", range(8))
def test_pruned_qp_has_the_all_pairs_solution(seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    n = int(rng.integers(30, 61))
    x = random_points(rng, n, spacing=0.18, width=2.4, height=1.6)
    u_nom = (
        compressing_nominal(rng, x)
        if seed % 2
        else scale_to_magnitude(rng.normal(0.0, 0.2, (2, n)), LIMIT)
    )
    boundary = np.array([-1.25, 1.25, -0.85, 0.85]) if seed % 3 == 0 else None
    pruned, u_pruned = solve_si(u_nom, x, boundary, prune=True)
    full, u_full = solve_si(u_nom, x, boundary, prune=False)

    assert pruned.G is not None and full.G is not None
    assert full.G.shape[0] == n * (n - 1) // 2 + (0 if boundary is None else 4 * n)
    assert pruned.G.shape[0] < full.G.shape[0] / 4
    assert np.max(np.abs(u_pruned - u_full)) <= 1e-6


def test_cutoff_solves_its_equation_and_every_farther_pair_is_redundant() -> None:
    cutoff = si_pair_cutoff(GAMMA, RADIUS, LIMIT)
    rate = 4 * math.sqrt(2) * LIMIT * (1 + 1e-3)
    assert GAMMA * (cutoff**2 - RADIUS**2) ** 3 == pytest.approx(rate * cutoff, rel=1e-9)
    assert 0.44 < cutoff < 0.46
    # Beyond the cutoff no input in the box can violate the constraint (worst corner).
    rng = np.random.default_rng(7)
    angles = rng.uniform(0, 2 * np.pi, 1000)
    d = (cutoff + rng.uniform(0, 1, 1000)) * np.vstack((np.cos(angles), np.sin(angles)))
    worst_lhs = 2 * 2 * LIMIT * np.abs(d).sum(axis=0)
    assert np.all(worst_lhs <= GAMMA * (np.sum(d * d, axis=0) - RADIUS**2) ** 3)
    assert pair_cutoff_distance(1.0, 1.0, 1.0) > 1.0


def test_problem_is_sparse_with_the_reference_form() -> None:
    x = np.array([[0.0, 0.3, 1.0], [0.0, 0.0, 0.5]])
    u = np.array([[0.1, -0.1, 0.0], [0.0, 0.0, 0.0]])
    problem = build_si_barrier_qp(
        u, x, barrier_gain=GAMMA, safety_radius=RADIUS, magnitude_limit=LIMIT, prune=False
    )
    assert sp.isspmatrix_csc(problem.P) and sp.isspmatrix_csc(problem.G)
    np.testing.assert_array_equal(problem.P.toarray(), 2 * np.eye(6))
    np.testing.assert_array_equal(problem.q, -2 * u.reshape(6, order="F"))
    # Row of pair (0, 1): -2 d^T u_0 + 2 d^T u_1 <= gamma h^3 with d = x_0 - x_1 = (-0.3, 0).
    np.testing.assert_allclose(problem.G.toarray()[0], [0.6, 0, -0.6, 0, 0, 0])
    assert problem.h[0] == pytest.approx(GAMMA * (0.09 - RADIUS**2) ** 3)
    np.testing.assert_array_equal(problem.ub, np.full(6, LIMIT))


def test_walls_have_the_reference_form() -> None:
    x = np.array([[0.2], [-0.4]])
    problem = build_si_barrier_qp(
        np.zeros((2, 1)),
        x,
        barrier_gain=GAMMA,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
        boundary=ARENA,
        prune=False,
    )
    G = problem.G.toarray()
    half = RADIUS / 2
    expected = {
        (0.0, 1.0): 0.4 * GAMMA * (1.0 - half + 0.4) ** 3,  # +y wall
        (0.0, -1.0): 0.4 * GAMMA * (-0.4 + 1.0 - half) ** 3,  # -y wall
        (1.0, 0.0): 0.4 * GAMMA * (1.6 - half - 0.2) ** 3,  # +x wall
        (-1.0, 0.0): 0.4 * GAMMA * (0.2 + 1.6 - half) ** 3,  # -x wall
    }
    for row, rhs in zip(G, problem.h, strict=True):
        assert rhs == pytest.approx(expected[(row[0], row[1])])


def test_solver_reports_an_infeasible_qp() -> None:
    problem = qpsolvers.Problem(
        sp.identity(2, format="csc") * 2.0,
        np.zeros(2),
        sp.csc_matrix(np.array([[1.0, 0.0]])),
        np.array([-1.0]),
        lb=np.full(2, -0.2),
        ub=np.full(2, 0.2),
    )
    result = solve_barrier_qp(problem)
    assert not result.ok
    assert "infeasible" in result.status
    assert result.residual > 1e-6


def test_feasible_nominal_is_returned_exactly_without_the_solver() -> None:
    x = np.array([[0.0, 1.0], [0.0, 0.0]])
    u = np.array([[-0.1, 0.1], [0.05, 0.0]])  # moving apart
    problem = build_si_barrier_qp(
        u, x, barrier_gain=GAMMA, safety_radius=RADIUS, magnitude_limit=LIMIT, prune=False
    )
    result = solve_barrier_qp(problem)
    assert result.ok and result.attempts == 0 and result.residual == 0.0
    np.testing.assert_array_equal(result.x, u.reshape(4, order="F"))


def test_equality_constraints_are_solved_by_the_legacy_preset_and_it_says_so() -> None:
    # min (u0 - 0.3)^2 + (u1 + 0.1)^2 with u0 + u1 = 0, u0 <= 0.1: the answer is (0.1, -0.1).
    problem = qpsolvers.Problem(
        sp.identity(2, format="csc") * 2.0,
        np.array([-0.6, 0.2]),
        sp.csc_matrix(np.array([[1.0, 0.0]])),
        np.array([0.1]),
        sp.csc_matrix(np.array([[1.0, 1.0]])),
        np.array([0.0]),
    )
    assert preset_for(problem, "fast") == preset_for(problem, "legacy") == "legacy"
    result = solve_barrier_qp(problem, preset="fast")
    assert result.ok and result.preset == "legacy" and result.attempts == 1
    np.testing.assert_allclose(result.x, [0.1, -0.1], atol=1e-6)
    with pytest.raises(ValueError, match="preset must be one of"):
        preset_for(problem, "quick")


def test_result_names_the_preset_that_solved() -> None:
    x, dxi = packed_crowd(seed=5)
    problem = build_si_barrier_qp(
        dxi, x, barrier_gain=GAMMA, safety_radius=RADIUS, magnitude_limit=LIMIT, boundary=ARENA
    )
    assert preset_for(problem, "fast") == "fast"
    assert solve_barrier_qp(problem).preset == "fast"
    assert solve_barrier_qp(problem, preset="legacy").preset == "legacy"
    apart = build_si_barrier_qp(
        np.array([[-0.1, 0.1], [0.05, 0.0]]),
        np.array([[0.0, 1.0], [0.0, 0.0]]),
        barrier_gain=GAMMA,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
        prune=False,
    )
    assert solve_barrier_qp(apart).preset is None  # closed form: no solver ran


# --- certificates: failures and validation -----------------------------------------------------


class _Listener:
    def __init__(self) -> None:
        self.messages: list[str] = []

    def record(self, message: str) -> None:
        self.messages.append(message)


@pytest.fixture
def listener() -> _Listener:
    recorder = _Listener()
    events.set_listener(recorder.record)
    yield recorder
    events.set_listener(None)


def test_unsafe_start_brakes_counts_and_warns_with_a_fixed_text(listener: _Listener) -> None:
    certificate = bc.create_single_integrator_barrier_certificate(solver="osqp")
    certificate.brake_on_unsafe_start = True
    x = np.array([[0.0, 0.1, 1.0], [0.0, 0.0, 0.0]])  # robots 0 and 1 closer than 0.17
    dxi = np.array([[0.1, -0.1, 0.1], [0.0, 0.0, 0.1]])
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = certificate(dxi, x)
        assert certificate.failures == 1
        np.testing.assert_array_equal(out, np.zeros((2, 3)))
        for _ in range(4):
            np.testing.assert_array_equal(certificate(dxi, x), np.zeros((2, 3)))
    ours = [w for w in caught if issubclass(w.category, BarrierFailureWarning)]
    # Every failure warns (as V2 rps does), always with the same text ...
    assert len(ours) == 5
    assert {str(w.message) for w in ours} == {
        "create_single_integrator_barrier_certificate: unsafe start. Commanding zero velocities."
    }
    assert issubclass(BarrierFailureWarning, RuntimeWarning)
    assert issubclass(BarrierFailureWarning, UserWarning)
    assert all(w.filename == __file__ for w in ours)  # pointing at the caller
    # ... so that Python's default filter shows it once per calling line.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        for _ in range(3):
            certificate(dxi, x)
    assert len([w for w in caught if issubclass(w.category, BarrierFailureWarning)]) == 1
    # The details go to the testbed's report.
    assert certificate.failures == 8
    assert len(listener.messages) == 8
    assert listener.messages[0].startswith("create_single_integrator_barrier_certificate:")
    assert "robots 0 and 1 at 0.1 m" in listener.messages[0]
    assert "robots 0 and 1 at 0.1 m" in certificate.last_status
    # A second certificate counts on its own (no shared state).
    other = bc.create_single_integrator_barrier_certificate(solver="osqp")
    other.brake_on_unsafe_start = True
    assert other.failures == 0
    with pytest.warns(BarrierFailureWarning):
        other(dxi, x)
    assert (other.failures, certificate.failures) == (1, 8)


def test_unsafe_start_is_certified_by_default_and_pushes_apart() -> None:
    certificate = bc.create_single_integrator_barrier_certificate(solver="osqp")
    x = np.array([[0.0, 0.1], [0.0, 0.0]])
    out = certificate(np.array([[0.2, -0.2], [0.0, 0.05]]), x)  # nominal: straight together
    assert certificate.failures == 0
    # h < 0 makes the pair constraint demand separation: the gap must grow.
    assert out[0, 1] - out[0, 0] > 0.0
    assert certificate.last_residual <= 1e-6


def test_robot_outside_the_boundary_comes_back_or_brakes_with_the_box() -> None:
    x = np.array([[0.0, 1.7], [0.0, 0.0]])
    # 0.185 m past the wall margin. Classic rps has no box: the wall asks for
    # u_x <= 0.4 gamma (-0.185)^3 = -0.253 m/s, and the QP delivers it.
    certificate = bc.create_single_integrator_barrier_certificate_with_boundary(solver="osqp")
    out = certificate(np.full((2, 2), 0.1), x)
    assert certificate.failures == 0
    assert out[0, 1] == pytest.approx(0.4 * GAMMA * (1.6 - RADIUS / 2 - 1.7) ** 3, abs=1e-6)
    # With the opt-in box (|u| <= 0.2) coming back fast enough is impossible.
    boxed = bc.create_single_integrator_barrier_certificate_with_boundary(
        solver="osqp", bound_components=True
    )
    with pytest.warns(BarrierFailureWarning, match="QP failed"):
        out = boxed(np.full((2, 2), 0.1), x)
    np.testing.assert_array_equal(out, 0.0)
    assert boxed.failures == 1
    assert "QP failed (status" in boxed.last_status


def test_infeasible_qp_from_a_safe_start_brakes() -> None:
    # Two robots in a narrow corridor, both inside the wall margin: the walls push them
    # together faster than the pair constraint (h ~ 0) allows.
    certificate = bc.create_single_integrator_barrier_certificate_with_boundary(
        solver="osqp", boundary_points=[-1.0, 1.0, -0.15, 0.15]
    )
    x = np.array([[0.0, 0.0], [0.1, 0.1 - 0.1705]])
    with pytest.warns(BarrierFailureWarning, match="QP failed"):
        out = certificate(np.zeros((2, 2)), x)
    np.testing.assert_array_equal(out, 0.0)
    assert certificate.failures == 1
    assert "infeasible" in certificate.last_status


def test_nan_and_inf_raise_value_error_naming_the_argument() -> None:
    certificate = bc.create_single_integrator_barrier_certificate(solver="osqp")
    x = np.array([[0.0, 1.0], [0.0, 0.0]])
    with pytest.raises(ValueError, match=r"dxi contains NaN/inf \(column\(s\) \[1\]\)"):
        certificate(np.array([[0.0, np.nan], [0.0, 0.0]]), x)
    with pytest.raises(ValueError, match=r"^x contains NaN/inf"):
        certificate(np.zeros((2, 2)), np.array([[0.0, np.inf], [0.0, 0.0]]))
    unicycle = bc.create_unicycle_barrier_certificate(solver="osqp")
    with pytest.raises(ValueError, match=r"^dxu contains NaN/inf"):
        unicycle(np.array([[np.nan, 0.0], [0.0, 0.0]]), np.zeros((3, 2)))


def test_wrong_shapes_raise_value_error_with_expected_and_actual() -> None:
    certificate = bc.create_single_integrator_barrier_certificate(solver="osqp")
    with pytest.raises(ValueError, match=r"dxi must have shape \(2, N\); got \(3, 4\)"):
        certificate(np.zeros((3, 4)), np.zeros((2, 4)))
    with pytest.raises(ValueError, match=r"x must have shape \(2, 4\); got \(2, 3\)"):
        certificate(np.zeros((2, 4)), np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"x must have shape \(2, 4\); got \(4,\)"):
        certificate(np.zeros((2, 4)), np.zeros(4))
    unicycle = bc.create_uni_barrier_certificate_with_boundary(solver="osqp")
    with pytest.raises(ValueError, match=r"x must have shape \(3, 2\); got \(2, 2\)"):
        unicycle(np.zeros((2, 2)), np.zeros((2, 2)))


def test_bad_parameters_raise_value_error() -> None:
    with pytest.raises(ValueError, match="safety_radius must be finite and positive"):
        bc.create_single_integrator_barrier_certificate(safety_radius=-0.1)
    with pytest.raises(ValueError, match="boundary_points must have xmin < xmax"):
        bc.create_si_barrier_certificate_with_boundary(boundary_points=[1, -1, -1, 1])
    with pytest.raises(ValueError, match="boundary_points must be 4 finite numbers"):
        bc.create_single_integrator_barrier_certificate_with_boundary(boundary_points=[0, 1])


def test_inputs_are_not_modified_and_integer_inputs_work() -> None:
    certificate = bc.create_single_integrator_barrier_certificate(solver="osqp")
    dxi = np.array([[3, -3], [0, 0]])  # integer, far over the magnitude limit
    x = np.array([[0, 1], [0, 0]])
    before = dxi.copy()
    out = certificate(dxi, x)
    np.testing.assert_array_equal(dxi, before)
    assert out.dtype == np.float64
    np.testing.assert_allclose(np.abs(out[0]), [0.2, 0.2], atol=1e-9)  # scaled, still feasible


def test_defaults_and_effective_radii() -> None:
    sig = inspect.signature(bc.create_single_integrator_barrier_certificate)
    positional = [p for p in sig.parameters.values() if p.kind is not p.KEYWORD_ONLY]
    assert [p.default for p in positional] == [100, 0.17, 0.2]
    assert tuple(
        inspect.signature(bc.create_single_integrator_barrier_certificate_with_boundary)
        .parameters["boundary_points"]
        .default
    ) == (-1.6, 1.6, -1.0, 1.0)
    assert bc.create_single_integrator_barrier_certificate().safety_radius == 0.17
    assert bc.create_si_barrier_certificate().safety_radius == 0.15
    assert bc.create_unicycle_barrier_certificate().safety_radius == pytest.approx(0.17)
    assert bc.create_uni_barrier_certificate().safety_radius == pytest.approx(0.25)
    v2 = bc.create_uni_barrier_certificate_with_boundary()
    assert v2.si_certificate.barrier_gain == 150
    assert v2.safety_radius == pytest.approx(0.18)  # 0.12 + 2 x 0.03 between the points
    assert v2.projection_distance == 0.03
    np.testing.assert_array_equal(v2.si_certificate.boundary, ARENA)


def test_no_global_solver_options_are_changed() -> None:
    cvxopt = pytest.importorskip("cvxopt")
    # The reference loosens cvxopt's tolerances for everyone at import; ours passes per-call
    # OSQP settings. (qpsolvers itself only sets cvxopt's show_progress.)
    assert bc.__name__ in sys.modules
    assert not {"reltol", "abstol", "feastol", "maxiters"} & set(cvxopt.solvers.options)


# --- certificates: safety in closed loop -------------------------------------------------------


@pytest.mark.parametrize("offset", [0.0, 0.02])
def test_head_on_single_integrators_never_come_closer_than_the_radius(offset: float) -> None:
    certificate = bc.create_single_integrator_barrier_certificate(solver="osqp")
    x = np.array([[-0.6, 0.6], [0.0, offset]])
    goals = x[:, ::-1].copy()
    closest = math.inf
    for _ in range(int(4.0 / DT)):
        dxi = certificate(goals - x, x)
        x = x + DT * dxi
        closest = min(closest, float(np.hypot(*(x[:, 0] - x[:, 1]))))
    assert certificate.failures == 0
    assert certificate.last_residual <= 1e-6
    assert closest >= certificate.safety_radius - 1e-3
    # The cubic barrier lets them approach ever more slowly (h ~ 1 / sqrt(2 gamma t)), so after
    # a few seconds they are still some centimetres short; the nominal alone would have
    # brought them to within the offset of each other.
    assert closest <= 0.3


@pytest.mark.parametrize(
    ("start", "push", "axis", "bound"),
    [
        ((0.0, 0.5), (0.0, 0.2), 1, 1.0),
        ((0.0, -0.5), (0.0, -0.2), 1, -1.0),
        ((1.0, 0.0), (0.2, 0.0), 0, 1.6),
        ((-1.0, 0.3), (-0.2, -0.05), 0, -1.6),
    ],
)
def test_robot_driven_at_a_wall_stays_inside_bound_minus_half_radius(
    start: tuple[float, float], push: tuple[float, float], axis: int, bound: float
) -> None:
    certificate = bc.create_single_integrator_barrier_certificate_with_boundary(solver="osqp")
    x = np.array([[start[0]], [start[1]]])
    limit = abs(bound) - certificate.safety_radius / 2
    farthest = 0.0
    for _ in range(int(8.0 / DT)):
        x = x + DT * certificate(np.array([[push[0]], [push[1]]]), x)
        farthest = max(farthest, abs(float(x[axis, 0])))
    assert certificate.failures == 0
    assert farthest <= limit + 1e-3
    assert farthest >= limit - 0.06  # it approached the wall (slowly: the barrier is cubic)


def integrate_unicycles(poses: np.ndarray, dxu: np.ndarray, dt: float, substeps: int = 10):
    for _ in range(substeps):
        theta = poses[2]
        poses = poses + (dt / substeps) * np.vstack(
            (dxu[0] * np.cos(theta), dxu[0] * np.sin(theta), dxu[1])
        )
    return poses


@pytest.mark.parametrize(
    "factory",
    [
        bc.create_unicycle_barrier_certificate,
        bc.create_uni_barrier_certificate,
        bc.create_uni_barrier_certificate_with_boundary,
    ],
)
def test_unicycles_driving_at_each_other_keep_their_points_apart(factory) -> None:
    certificate = factory()
    poses = np.array([[-0.6, 0.6], [0.0, 0.03], [0.0, np.pi]])
    projection = certificate.projection_distance
    closest_points, closest_centres = math.inf, math.inf
    for _ in range(int(4.0 / DT)):
        dxu = certificate(np.array([[0.15, 0.15], [0.0, 0.0]]), poses)
        poses = integrate_unicycles(poses, dxu, DT)
        points = poses[:2] + projection * np.vstack((np.cos(poses[2]), np.sin(poses[2])))
        closest_points = min(closest_points, float(np.hypot(*(points[:, 0] - points[:, 1]))))
        closest_centres = min(closest_centres, float(np.hypot(*(poses[:2, 0] - poses[:2, 1]))))
    assert certificate.failures == 0
    assert closest_points >= certificate.safety_radius - 2e-3
    assert closest_points <= certificate.safety_radius + 0.2  # unchecked they would meet
    assert closest_centres >= 0.11  # the robot diameter


def test_wheel_space_qp_pruned_equals_all_pairs_and_respects_its_bounds() -> None:
    rng = np.random.default_rng(3)
    for _ in range(4):
        n = 40
        points = random_points(rng, n, spacing=0.16, width=2.6, height=1.6)
        poses = np.vstack((points, rng.uniform(-np.pi, np.pi, n)))
        dxu = np.vstack((rng.uniform(-0.2, 0.2, n), rng.uniform(-2, 2, n)))
        kwargs = dict(
            barrier_gain=150.0,
            safety_radius=0.12,
            projection_distance=0.03,
            boundary=ARENA,
            wheel_radius=0.016,
            base_length=0.105,
            wheel_velocity_limit=12.5,
            disturbance=2.0,
        )
        answers = []
        for prune in (True, False):
            problem = build_unicycle_wheel_qp(dxu, poses, prune=prune, **kwargs)
            result = solve_barrier_qp(problem)
            assert result.ok, result.status
            assert constraint_residual(problem, result.x) <= 1e-6
            answers.append(result.x)
        assert np.max(np.abs(answers[0] - answers[1])) <= 1e-6
        assert np.max(np.abs(answers[0])) <= 12.5 + 1e-6
    # [v; w] = D [left; right] as in the drive module.
    np.testing.assert_allclose(wheel_matrix(0.016, 0.105) @ [12.5, 12.5], [0.2, 0.0], atol=1e-15)


# --- the fast solver: packed crowds, warm starts, verified answers -----------------------------


def packed_crowd(seed: int, n: int = 200, spacing: float = 0.18) -> tuple[np.ndarray, np.ndarray]:
    """``n`` points ``(2, n)`` on a hexagonal lattice filling the arena (walls ``ARENA``) and
    nominal velocities ``(2, n)``: 0.15 m/s towards another point's start (seeded)."""
    margin = RADIUS / 2 + 0.02
    rows = []
    y, row = ARENA[2] + margin, 0
    while y <= ARENA[3] - margin:
        xs = np.arange(
            ARENA[0] + margin + (spacing / 2 if row % 2 else 0.0), ARENA[1] - margin, spacing
        )
        rows.append(np.vstack((xs, np.full(xs.size, y))))
        y += spacing * math.sqrt(3) / 2
        row += 1
    x = np.hstack(rows)[:, :n]
    assert x.shape == (2, n)
    x = x - x.mean(axis=1, keepdims=True)
    error = x[:, np.random.default_rng(seed).permutation(n)] - x
    norms = np.linalg.norm(error, axis=0)
    return x, error * np.minimum(1.0, 0.15 / np.maximum(norms, 1e-9))


def all_wall_violation(x: np.ndarray, u: np.ndarray) -> float:
    """Largest violation of the four wall constraints (pruned or not) over every robot."""
    half, gain = RADIUS / 2, 0.4 * GAMMA
    xmin, xmax, ymin, ymax = ARENA
    lhs = np.concatenate((u[1], -u[1], u[0], -u[0]))
    rhs = (
        gain
        * np.concatenate(
            (ymax - half - x[1], x[1] - ymin - half, xmax - half - x[0], x[0] - xmin - half)
        )
        ** 3
    )
    return float(np.max(lhs - rhs))


def test_packed_crowd_of_200_is_certified_without_braking_for_several_steps() -> None:
    certificate = bc.create_single_integrator_barrier_certificate_with_boundary(solver="osqp")
    x, _ = packed_crowd(seed=11)
    goals = x[:, np.random.default_rng(11).permutation(x.shape[1])]
    for step in range(4):
        error = goals - x
        dxi = error * np.minimum(1.0, 0.15 / np.maximum(np.linalg.norm(error, axis=0), 1e-9))
        out = certificate(dxi, x)
        result = certificate.last_result
        assert certificate.failures == 0, certificate.last_status
        assert result is not None and result.ok and result.attempts == 1
        # The verified residual, recomputed here from the problem the certificate built.
        problem = certificate.last_problem
        assert constraint_residual(problem, out.reshape(-1, order="F")) <= 1e-6
        assert result.gap <= 1e-6
        # Every pair and wall (pruned ones too) and the box hold; the answer is no brake.
        assert all_pair_violation(x, out, GAMMA, RADIUS) <= 1e-6
        assert all_wall_violation(x, out) <= 1e-6
        assert np.max(np.abs(out)) <= LIMIT + 1e-6
        assert np.mean(np.hypot(*out)) > 1e-3
        # A crowd: hundreds of pair constraints bind, more than there are free directions.
        assert (
            int(np.count_nonzero(problem.G @ out.reshape(-1, order="F") >= problem.h - 1e-7)) > 400
        )
        x = x + DT * out
        if step == 0:
            cold_iterations = result.iterations
    # Warm starts: later calls need fewer iterations than the cold first one.
    assert result.iterations < cold_iterations


def test_an_iterate_with_an_inaccurate_status_is_accepted_on_its_verified_residual() -> None:
    x, dxi = packed_crowd(seed=3)
    problem = build_si_barrier_qp(
        dxi, x, barrier_gain=GAMMA, safety_radius=RADIUS, magnitude_limit=LIMIT, boundary=ARENA
    )
    result = solve_barrier_qp(problem)
    # OSQP never reports success on this degenerate crowd within the chunks; the answer is
    # judged by the residual and the duality gap computed from the problem.
    assert result.status in {"maximum iterations reached", "solved inaccurate"}
    assert result.ok and not result.polished
    assert constraint_residual(problem, result.x) == result.residual <= 1e-6
    barrier = BarrierProblem(problem)
    assert barrier.gap(result.x, result.y) == pytest.approx(result.gap, abs=1e-15)
    assert result.gap <= 1e-6
    assert 0 < result.iterations <= 2_000


def test_duality_gap_is_a_lower_bound_certificate() -> None:
    rng = np.random.default_rng(5)
    x = random_points(rng, 40, spacing=0.175, width=2.0, height=1.2)
    problem = build_si_barrier_qp(
        compressing_nominal(rng, x),
        x,
        barrier_gain=GAMMA,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
    )
    exact = solve_barrier_qp(problem, preset="legacy")
    barrier = BarrierProblem(problem)
    optimum = barrier.objective(exact.x)
    # Weak duality: any non-negative multipliers give a value below the optimum ...
    for _ in range(20):
        y = rng.exponential(rng.choice([1e-3, 1e-1, 1.0]), problem.h.size + problem.q.size)
        assert barrier.dual_value(y) <= optimum + 1e-12
    # ... and the solver's own multipliers close the gap.
    fast = solve_barrier_qp(problem)
    assert fast.polished
    assert abs(barrier.dual_value(fast.y) - optimum) <= 1e-12
    np.testing.assert_allclose(fast.x, exact.x, atol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_warm_start_gives_the_cold_answer(seed: int) -> None:
    rng = np.random.default_rng(200 + seed)
    x = random_points(rng, 50, spacing=0.175, width=2.4, height=1.5)
    dxi = compressing_nominal(rng, x)
    warm = bc.create_single_integrator_barrier_certificate(solver="osqp")
    warm(dxi, x)  # the previous call the warm start comes from
    x_next = x + DT * warm(dxi, x)
    dxi_next = compressing_nominal(rng, x_next)
    cold = bc.create_single_integrator_barrier_certificate(solver="osqp")
    cold.warm_start = False
    answer_cold = cold(dxi_next, x_next)
    answer_warm = warm(dxi_next, x_next)
    assert warm.failures == cold.failures == 0
    assert warm.last_result.polished and cold.last_result.polished
    np.testing.assert_allclose(answer_warm, answer_cold, atol=1e-6)
    assert warm.last_result.iterations <= cold.last_result.iterations


def test_warm_start_on_the_crowd_is_as_good_as_cold() -> None:
    x, dxi = packed_crowd(seed=5)
    problem, keys = build_si_barrier_qp_with_keys(
        dxi, x, barrier_gain=GAMMA, safety_radius=RADIUS, magnitude_limit=LIMIT, boundary=ARENA
    )
    cold = solve_barrier_qp(problem, row_keys=keys)
    # From its own answer (multipliers matched by row identity) the solve ends at once.
    again = solve_barrier_qp(
        problem, warm_start=WarmStart(x=cold.x, y=cold.y, keys=keys, rho=cold.rho), row_keys=keys
    )
    assert again.ok and again.iterations <= 2 * 25
    assert again.residual <= 1e-6 and again.gap <= 1e-6
    assert np.max(np.abs(again.x - cold.x)) <= 1e-3


def test_same_call_sequence_gives_bit_identical_answers() -> None:
    x0, dxi = packed_crowd(seed=8)
    runs = []
    for _ in range(2):
        certificate = bc.create_single_integrator_barrier_certificate_with_boundary(solver="osqp")
        x, answers = x0.copy(), []
        for _ in range(3):
            out = certificate(dxi, x)
            answers.append(out)
            x = x + DT * out
        runs.append(answers)
    for first, second in zip(*runs, strict=True):
        np.testing.assert_array_equal(first, second)
    # reset() forgets the warm start: the first answer comes back exactly.
    certificate.reset()
    np.testing.assert_array_equal(certificate(dxi, x0), runs[0][0])


def test_an_unattainable_gap_still_returns_the_best_feasible_iterate() -> None:
    rng = np.random.default_rng(9)
    x = random_points(rng, 12, spacing=0.175, width=0.9, height=0.7)
    problem = build_si_barrier_qp(
        compressing_nominal(rng, x),
        x,
        barrier_gain=GAMMA,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
    )
    result = solve_barrier_qp(problem, gap_tolerance=-1.0)
    # Neither attempt accepts anything (each ends when OSQP itself converges), but feasible
    # iterates exist, so the best is returned instead of a brake.
    assert result.attempts == 2 and result.status == "solved"
    assert result.ok and result.residual <= 1e-6 and result.gap > -1.0
    exact = solve_barrier_qp(problem, preset="legacy")
    assert np.max(np.abs(result.x - exact.x)) <= 1e-4


def test_the_solver_never_writes_to_stdout(capfd: pytest.CaptureFixture[str]) -> None:
    rng = np.random.default_rng(12)
    x = random_points(rng, 30, spacing=0.2, width=2.0, height=1.2)
    cases = [compressing_nominal(rng, x), scale_to_magnitude(rng.normal(0, 0.2, x.shape), LIMIT)]
    # A nominal input that violates one pair by a hair: the minimiser has (almost) no active
    # set, the case in which OSQP's polishing prints "Polishing not needed".
    pair = np.array([[0.0, 0.3], [0.0, 0.0]])
    h = GAMMA * (0.09 - RADIUS**2) ** 3
    barely = np.array([[(h + 1e-9) / 0.6, 0.0], [0.0, 0.0]])
    for u in cases:
        solve_barrier_qp(
            build_si_barrier_qp(
                u, x, barrier_gain=GAMMA, safety_radius=RADIUS, magnitude_limit=LIMIT
            )
        )
    problem = build_si_barrier_qp(
        barely, pair, barrier_gain=GAMMA, safety_radius=RADIUS, magnitude_limit=LIMIT
    )
    assert constraint_residual(problem, barely.reshape(-1, order="F")) > 0.0
    result = solve_barrier_qp(problem)
    assert result.ok
    crowd_x, crowd_dxi = packed_crowd(seed=1)
    bc.create_single_integrator_barrier_certificate_with_boundary(solver="osqp")(crowd_dxi, crowd_x)
    captured = capfd.readouterr()
    assert captured.out == ""


def test_unknown_preset_raises() -> None:
    problem = build_si_barrier_qp(
        np.array([[0.1, -0.1], [0.0, 0.0]]),
        np.array([[0.0, 0.2], [0.0, 0.0]]),
        barrier_gain=GAMMA,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
    )
    with pytest.raises(ValueError, match="preset must be one of"):
        solve_barrier_qp(problem, preset="quick")
    certificate = bc.create_single_integrator_barrier_certificate(solver="osqp")
    certificate.solver_preset = "quick"
    with pytest.raises(ValueError, match="solver_preset must be one of"):
        certificate(np.array([[0.1, -0.1], [0.0, 0.0]]), np.array([[0.0, 0.2], [0.0, 0.0]]))


def test_row_keys_name_pairs_and_walls() -> None:
    x = np.array([[0.0, 0.3, 1.45], [0.0, 0.0, 0.9]])
    problem, keys = build_si_barrier_qp_with_keys(
        np.zeros((2, 3)),
        x,
        barrier_gain=GAMMA,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
        boundary=ARENA,
    )
    assert keys.dtype == np.int64 and keys.size == problem.h.size == np.unique(keys).size
    assert keys[0] == 0 * 3 + 1  # pair (0, 1) first
    walls = keys[keys >= 9] - 9
    # Robot 2 near the +y and +x walls: walls 0 (+y) and 2 (+x) of robot 2.
    assert {4 * 2 + 0, 4 * 2 + 2} <= set(walls.tolist())
