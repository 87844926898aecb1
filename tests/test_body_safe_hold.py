"""The body-safe certificate's iteration cap and its answer to an unfinished QP: holding robots."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import qpsolvers
import scipy.sparse as sp

from robotarium_sim.barriers.body_safe import rim_matrix
from robotarium_sim.barriers.body_safe_certificate import HeldRobotsWarning
from robotarium_sim.barriers.body_safe_fallbacks import hold_until_feasible
from robotarium_sim.barriers.solver import constraint_residual, solve_barrier_qp
from robotarium_sim.constants import BASE_LENGTH
from robotarium_sim.utilities.barrier_certificates import create_body_safe_unicycle_certificate


def problem(rows: list[list[float]], h: list[float]) -> qpsolvers.Problem:
    """A QP over 3 robots (6 rim speeds, box 0.2 m/s) with the given rows."""
    return qpsolvers.Problem(
        sp.identity(6, format="csc") * 2.0,
        np.zeros(6),
        sp.csc_matrix(np.array(rows)),
        np.array(h),
        lb=np.full(6, -0.2),
        ub=np.full(6, 0.2),
    )


def test_hold_until_feasible_holds_the_robots_of_broken_rows_only() -> None:
    # Row 0 couples robots 0 and 1 (right side 0: a pair at the dead zone); row 1 robots 1, 2.
    qp = problem([[-1, 0, 1, 0, 0, 0], [0, 0, 0, 1, -1, 0]], [0.0, 0.1])
    u = np.array([-0.1, 0.0, 0.1, 0.0, 0.05, 0.05])
    answer, held = hold_until_feasible(qp, u, 1e-6)
    np.testing.assert_array_equal(held, [True, True, False])
    np.testing.assert_array_equal(answer, [0.0, 0.0, 0.0, 0.0, 0.05, 0.05])
    assert constraint_residual(qp, answer) <= 0.0
    assert u[0] == -0.1  # the iterate given is not written into


def test_holding_cascades_and_ends_feasible() -> None:
    # Holding robots 0 and 1 leaves row 1 broken by robot 2: it is held too.
    qp = problem([[-1, 0, 1, 0, 0, 0], [0, 0, 1, 0, 1, 0]], [0.0, 0.02])
    answer, held = hold_until_feasible(qp, np.array([-0.1, 0, 0.1, 0, 0.05, 0.05]), 1e-6)
    np.testing.assert_array_equal(held, [True, True, True])
    np.testing.assert_array_equal(answer, np.zeros(6))


def test_holding_cannot_answer_a_violated_row() -> None:
    qp = problem([[-1, 0, 1, 0, 0, 0]], [-0.01])
    assert hold_until_feasible(qp, np.zeros(6), 1e-6) is None


def packed_crowd() -> tuple[np.ndarray, np.ndarray]:
    """36 robots on a 0.19 m lattice facing about the middle, driven ahead: a packed QP."""
    rng = np.random.default_rng(0)
    xs, ys = np.meshgrid(np.arange(6) * 0.19 - 0.475, np.arange(6) * 0.19 - 0.475)
    heading = np.arctan2(-ys.ravel(), -xs.ravel()) + rng.uniform(-0.3, 0.3, 36)
    poses = np.vstack((xs.ravel(), ys.ravel(), heading))
    return poses, np.vstack((np.full(36, 0.15), rng.uniform(-1.0, 1.0, 36)))


def test_solver_cap_counts_every_attempt_and_says_where_it_stopped() -> None:
    poses, dxu = packed_crowd()
    certificate = create_body_safe_unicycle_certificate(max_iterations=None, liveness=False)
    certificate(dxu, poses)
    built = certificate.last_built
    assert built is not None
    full = solve_barrier_qp(built.problem, row_keys=built.keys)
    assert full.ok and full.iterations > 25  # the crowd is not a closed-form case
    capped = solve_barrier_qp(built.problem, row_keys=built.keys, max_iterations=25)
    assert capped.iterations == 25 and capped.attempts == 1
    assert not capped.ok and capped.x is None and capped.stopped_at is not None
    assert capped.stopped_at.x.shape == (72,)
    assert capped.stopped_at.y is not None
    assert capped.stopped_at.y.shape == (built.problem.h.size + 72,)
    # The iterate it stopped at breaks some row (else it would have been taken).
    assert constraint_residual(built.problem, capped.stopped_at.x) > 1e-6


def test_unfinished_qp_is_answered_by_holding_robots_and_every_row_holds() -> None:
    poses, dxu = packed_crowd()
    certificate = create_body_safe_unicycle_certificate(max_iterations=25, liveness=False)
    with pytest.warns(HeldRobotsWarning, match="held in place"):
        safe = certificate(dxu, poses)
    assert certificate.holds == 1 and certificate.failures == 0
    assert 0 < certificate.held_robot_steps < 36  # some robots keep moving
    built = certificate.last_built
    assert built is not None
    u = np.linalg.solve(rim_matrix(BASE_LENGTH), safe).reshape(72, order="F")
    assert constraint_residual(built.problem, u) <= certificate.tolerance
    moving = np.hypot(safe[0], safe[1]) > 0.0
    assert np.count_nonzero(moving) == 36 - certificate.held_robot_steps
    # Warned once, counted every time.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for _ in range(3):
            certificate(dxu, poses)
    assert certificate.holds + certificate.failures <= 4 and certificate.failures == 0


def test_uncapped_certificate_solves_the_same_crowd_without_holding() -> None:
    poses, dxu = packed_crowd()
    capped = create_body_safe_unicycle_certificate(max_iterations=25, liveness=False)
    uncapped = create_body_safe_unicycle_certificate(max_iterations=None, liveness=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HeldRobotsWarning)
        held = capped(dxu, poses)
    best = uncapped(dxu, poses)
    assert uncapped.holds == 0 and uncapped.failures == 0
    # The optimum changes the commands less than the held answer (objective in rim speeds).
    to_rims = np.linalg.inv(rim_matrix(BASE_LENGTH))
    nominal = uncapped.last_built.u_nominal  # type: ignore[union-attr]

    def change(safe: np.ndarray) -> float:
        return float(np.sum(((to_rims @ safe).reshape(72, order="F") - nominal) ** 2))

    assert change(best) < change(held)


def test_max_iterations_must_be_a_positive_count() -> None:
    with pytest.raises(ValueError, match="max_iterations"):
        create_body_safe_unicycle_certificate(max_iterations=0)
    with pytest.raises(TypeError, match="max_iterations"):
        create_body_safe_unicycle_certificate(max_iterations=2.5)
