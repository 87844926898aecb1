"""Milliseconds per control step, ours against the classic simulator's way, in one run.

A step is what a Robotarium script does each iteration: get_poses -> single-integrator
barrier certificate with boundary -> SI-to-unicycle mapping -> set_velocities -> step. Robots
start on the widest hexagonal lattice that holds them in the arena and each heads for another
robot's start (a seeded permutation), so paths cross everywhere and the barrier stays busy.

The baseline is built the way the classic simulator builds it: a dense QP assembled pair by
pair in a Python double loop, solved by cvxopt (dense OSQP when cvxopt is missing), with the
classic explicit-Euler unicycle update.

The hard case follows (``--crowd-sizes``, empty to skip): robots where ``Robotarium(N)``
puts them (spacing 0.2 m, random headings) with random goals (benchmarks/crowd.py's), so
the barrier starts in a packed, disordered crowd; milliseconds per certificate call, median
and p95, of the SI certificate (then the mapping and scaling) and of the body-safe unicycle
certificate, each in its own PyBullet run.

    python benchmarks/step.py            # N = 10, 50, 200; hard case 50, 100, 200
    python benchmarks/step.py --sizes 10 50 --steps 60 --crowd-sizes 100
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from collections.abc import Callable

import numpy as np

from robotarium_sim.constants import ARENA, TIME_STEP
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.utilities.barrier_certificates import (
    create_single_integrator_barrier_certificate_with_boundary,
)
from robotarium_sim.utilities.transformations import create_si_to_uni_mapping

SAFETY_RADIUS = 0.17
BARRIER_GAIN = 100.0
SPEED = 0.15


def hex_start(n: int) -> np.ndarray:
    """``n`` poses ``(3, n)`` on the widest hexagonal lattice that fits them in the arena."""
    for spacing in np.arange(0.5, 0.12, -0.005):
        try:
            return hex_lattice(n, float(spacing))
        except ValueError:
            continue
    raise ValueError(f"{n} robots do not fit in the arena")


def hex_lattice(n: int, spacing: float) -> np.ndarray:
    """``n`` poses ``(3, n)`` on a hexagonal lattice inside the barrier's usable arena."""
    xmin, xmax, ymin, ymax = ARENA
    margin = SAFETY_RADIUS / 2 + 0.02
    row_gap = spacing * np.sqrt(3) / 2
    points = []
    y = ymin + margin
    row = 0
    while y <= ymax - margin and len(points) < n:
        x = xmin + margin + (spacing / 2 if row % 2 else 0.0)
        while x <= xmax - margin and len(points) < n:
            points.append((x, y))
            x += spacing
        y += row_gap
        row += 1
    if len(points) < n:
        raise ValueError(f"{n} robots do not fit at spacing {spacing}")
    xy = np.array(points).T - np.mean(points, axis=0)[:, None]
    # Equal headings: the start is safe for the testbed's check and for the projected points.
    return np.vstack((xy, np.zeros(n)))


def crossing_goals(start: np.ndarray) -> np.ndarray:
    """Each robot's goal is another robot's start, ``(2, N)``."""
    return start[:2, np.random.default_rng(1).permutation(start.shape[1])]


def nominal(x_si: np.ndarray, goals: np.ndarray) -> np.ndarray:
    dxi = goals - x_si
    norms = np.linalg.norm(dxi, axis=0)
    return dxi * np.minimum(1.0, SPEED / np.maximum(norms, 1e-9))


def time_ours(n: int, backend: str, steps: int) -> tuple[float, float]:
    """Median ms per full step and median ms in the barrier."""
    start = hex_start(n)
    goals = crossing_goals(start)
    robotarium = Robotarium(
        n, show_figure=False, sim_in_real_time=False, initial_conditions=start, backend=backend
    )
    certificate = create_single_integrator_barrier_certificate_with_boundary(solver="osqp")
    si_to_uni, uni_to_si_states = create_si_to_uni_mapping()
    totals, barrier = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        x = robotarium.get_poses()
        x_si = uni_to_si_states(x)
        dxi = nominal(x_si, goals)
        t1 = time.perf_counter()
        dxi = certificate(dxi, x_si)
        t2 = time.perf_counter()
        robotarium.set_velocities(np.arange(n), si_to_uni(dxi, x))
        robotarium.step()
        totals.append(time.perf_counter() - t0)
        barrier.append(t2 - t1)
    report = robotarium.safety_report
    robotarium.close()
    if report.collisions or report.barrier_failures:
        print(
            f"  note: N={n} {backend}: {report.collisions} collisions, "
            f"{report.barrier_failures} barrier failures"
        )
    return 1e3 * statistics.median(totals[3:]), 1e3 * statistics.median(barrier[3:])


def dense_pairwise_barrier() -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
    """The classic construction: every pair, one Python iteration each, dense matrices."""
    try:
        from cvxopt import matrix, solvers, sparse

        solvers.options["show_progress"] = False

        def solve(H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
            result = solvers.qp(sparse(matrix(H)), matrix(f), matrix(A), matrix(b))["x"]
            return np.asarray(result).ravel()

    except ImportError:  # pragma: no cover - cvxopt is optional
        import qpsolvers

        def solve(H: np.ndarray, f: np.ndarray, A: np.ndarray, b: np.ndarray) -> np.ndarray:
            return qpsolvers.solve_qp(H, f, A, b, solver="osqp")

    xmin, xmax, ymin, ymax = ARENA

    def certify(dxi: np.ndarray, x: np.ndarray) -> np.ndarray:
        n = dxi.shape[1]
        rows = n * (n - 1) // 2 + 4 * n
        A = np.zeros((rows, 2 * n))
        b = np.zeros(rows)
        k = 0
        for i in range(n - 1):
            for j in range(i + 1, n):
                error = x[:, i] - x[:, j]
                h = error @ error - SAFETY_RADIUS**2
                A[k, 2 * i : 2 * i + 2] = -2 * error
                A[k, 2 * j : 2 * j + 2] = 2 * error
                b[k] = BARRIER_GAIN * h**3
                k += 1
        for i in range(n):
            for axis, low, high in ((0, xmin, xmax), (1, ymin, ymax)):
                A[k, 2 * i + axis] = 1.0
                b[k] = 0.4 * BARRIER_GAIN * (high - SAFETY_RADIUS / 2 - x[axis, i]) ** 3
                A[k + 1, 2 * i + axis] = -1.0
                b[k + 1] = 0.4 * BARRIER_GAIN * (x[axis, i] - low - SAFETY_RADIUS / 2) ** 3
                k += 2
        u = solve(2 * np.identity(2 * n), -2 * dxi.reshape(-1, order="F"), A, b)
        return u.reshape((2, n), order="F")

    return certify


def time_baseline(n: int, steps: int) -> float:
    """Median ms per step of the classic pipeline on its Euler kinematics."""
    poses = hex_start(n)
    goals = crossing_goals(poses)
    certificate = dense_pairwise_barrier()
    si_to_uni, uni_to_si_states = create_si_to_uni_mapping()
    totals = []
    for _ in range(steps):
        t0 = time.perf_counter()
        x = poses.copy()
        x_si = uni_to_si_states(x)
        dxu = si_to_uni(certificate(nominal(x_si, goals), x_si), x)
        poses[0] += TIME_STEP * np.cos(poses[2]) * dxu[0]
        poses[1] += TIME_STEP * np.sin(poses[2]) * dxu[0]
        poses[2] = np.arctan2(
            np.sin(poses[2] + TIME_STEP * dxu[1]), np.cos(poses[2] + TIME_STEP * dxu[1])
        )
        totals.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(totals[1:])


def time_crowd(n: int, pipeline: str, steps: int) -> tuple[float, float, float]:
    """Median and p95 ms per certificate call, and median ms per full step, hard case."""
    from crowd import body_safe_pipeline, goal_points, si_pipeline

    rng = np.random.default_rng([0, 1])  # not the start's stream (the same lattice past 104)
    robotarium = Robotarium(n, show_figure=False, sim_in_real_time=False, seed=0)
    goals = goal_points(n, rng)
    if pipeline == "body_safe":
        step, _ = body_safe_pipeline()
    else:
        step = si_pipeline(
            create_single_integrator_barrier_certificate_with_boundary(solver="osqp")
        )
    calls, totals = [], []
    for _ in range(steps):
        t0 = time.perf_counter()
        x = robotarium.get_poses()
        t1 = time.perf_counter()
        dxu = step(x, goals)
        t2 = time.perf_counter()
        robotarium.set_velocities(np.arange(n), dxu)
        robotarium.step()
        calls.append(t2 - t1)
        totals.append(time.perf_counter() - t0)
    robotarium.close()
    return (
        1e3 * statistics.median(calls),
        1e3 * float(np.percentile(calls, 95)),
        1e3 * statistics.median(totals),
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[10, 50, 200])
    parser.add_argument("--steps", type=int, default=100, help="steps timed per case")
    parser.add_argument("--crowd-sizes", type=int, nargs="*", default=[50, 100, 200])
    args = parser.parse_args()

    print(
        f"{'N':>5} {'kinematic ms':>13} {'pybullet ms':>12} {'barrier ms':>11} "
        f"{'baseline ms':>12} {'baseline/pybullet':>18}"
    )
    for n in args.sizes:
        kinematic_ms, _ = time_ours(n, "kinematic", args.steps)
        pybullet_ms, barrier_ms = time_ours(n, "pybullet", args.steps)
        baseline_steps = max(4, args.steps // (1 + n // 25))
        baseline_ms = time_baseline(n, baseline_steps)
        print(
            f"{n:>5} {kinematic_ms:>13.2f} {pybullet_ms:>12.2f} {barrier_ms:>11.2f} "
            f"{baseline_ms:>12.2f} {baseline_ms / pybullet_ms:>18.1f}"
        )
    print("goals: N=50 baseline/pybullet >= 3; N=200 pybullet < 50 ms")
    if not args.crowd_sizes:
        return
    print(
        f"\nhard case (default start, random goals), PyBullet, load {os.getloadavg()[0]:.2f}:\n"
        f"{'N':>5} {'SI ms median':>13} {'SI ms p95':>10} {'body-safe median':>17} "
        f"{'body-safe p95':>14} {'body-safe step ms':>18}"
    )
    for n in args.crowd_sizes:
        si_median, si_p95, _ = time_crowd(n, "si", args.steps)
        median, p95, total = time_crowd(n, "body_safe", args.steps)
        print(
            f"{n:>5} {si_median:>13.2f} {si_p95:>10.2f} {median:>17.2f} {p95:>14.2f} {total:>18.2f}"
        )
    print("goals (body-safe): p95 < 15 ms at N=100, < 40 ms at N=200")


if __name__ == "__main__":
    main()
