"""Milliseconds per barrier-certificate call and OSQP iterations: legacy vs fast solver settings.

Each case is a closed loop of unicycles (explicit Euler, the rps SI-to-unicycle mapping with
projection 0.05 m) under ``create_single_integrator_barrier_certificate_with_boundary``
defaults (gamma 100, r 0.17 m, 0.2 m/s). Every robot heads at 0.15 m/s for another robot's
start (a seeded permutation). The loop is recorded once with the fast preset; then the same
sequence of inputs ``(dxi, x)`` is replayed through a fresh certificate per configuration, so
all configurations solve identical QPs:

* ``legacy``: the previous solver (tight OSQP tolerances and polishing through qpsolvers,
  success status required);
* ``fast cold``: the fast preset without warm start (every call from scratch);
* ``fast``: the fast preset as certificates use it (warm start from the previous call).

Cases: ``sparseN`` puts N robots at Robotarium density (20 robots per 3.2 m x 2 m) in a
proportionally larger walled arena (random grid poses, spacing 0.3 m, seeded);
``crowd200`` packs 200 robots on a hexagonal lattice at 0.18 m in the 3.2 m x 2 m arena.

    python benchmarks/barrier_qp.py                   # all cases, 30 steps
    python benchmarks/barrier_qp.py --cases crowd200 --steps 60
"""

from __future__ import annotations

import argparse
import math
import time
from dataclasses import dataclass

import numpy as np

from robotarium_sim.barriers.certificate import SingleIntegratorBarrierCertificate
from robotarium_sim.constants import ARENA, TIME_STEP
from robotarium_sim.utilities.misc import generate_initial_conditions
from robotarium_sim.utilities.transformations import create_si_to_uni_mapping

GAIN, RADIUS, LIMIT, SPEED = 100.0, 0.17, 0.2, 0.15
#: Robotarium density: 20 robots on the 3.2 m x 2 m arena.
AREA_PER_ROBOT = 3.2 * 2.0 / 20


def sparse_case(n: int, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    """Poses ``(3, n)`` and boundary ``(4,)`` at Robotarium density."""
    width = math.sqrt(1.6 * n * AREA_PER_ROBOT)
    height = width / 1.6
    poses = generate_initial_conditions(n, 0.3, width - 0.4, height - 0.4, rng=seed)
    return poses, np.array([-width / 2, width / 2, -height / 2, height / 2])


def crowd_case(n: int = 200, spacing: float = 0.18) -> tuple[np.ndarray, np.ndarray]:
    """``n`` poses ``(3, n)`` (heading 0) on a hexagonal lattice filling the arena, boundary."""
    xmin, xmax, ymin, ymax = ARENA
    margin = RADIUS / 2 + 0.02
    points: list[tuple[float, float]] = []
    row = 0
    y = ymin + margin
    while y <= ymax - margin and len(points) < n:
        x = xmin + margin + (spacing / 2 if row % 2 else 0.0)
        while x <= xmax - margin and len(points) < n:
            points.append((x, y))
            x += spacing
        y += spacing * math.sqrt(3) / 2
        row += 1
    if len(points) < n:
        raise ValueError(f"n: {n} robots do not fit at spacing {spacing}")
    xy = np.array(points).T
    xy -= xy.mean(axis=1, keepdims=True)
    return np.vstack((xy, np.zeros(n))), np.array(ARENA, dtype=float)


def certificate(
    boundary: np.ndarray, preset: str, warm: bool
) -> SingleIntegratorBarrierCertificate:
    cert = SingleIntegratorBarrierCertificate(
        barrier_gain=GAIN,
        safety_radius=RADIUS,
        magnitude_limit=LIMIT,
        boundary_points=boundary,
    )
    cert.solver_preset = preset
    cert.warm_start = warm
    return cert


def record(
    poses: np.ndarray, boundary: np.ndarray, steps: int
) -> tuple[list[tuple[np.ndarray, np.ndarray]], int]:
    """Closed loop with the fast certificate: the inputs of every call, and its brakes."""
    goals_of = np.random.default_rng(1).permutation(poses.shape[1])
    si_to_uni, uni_to_si = create_si_to_uni_mapping()
    goals = uni_to_si(poses)[:, goals_of]
    cert = certificate(boundary, "fast", True)
    poses = poses.copy()
    calls = []
    for _ in range(steps):
        x = uni_to_si(poses)
        error = goals - x
        norms = np.linalg.norm(error, axis=0)
        dxi = error * np.minimum(1.0, SPEED / np.maximum(norms, 1e-9))
        calls.append((dxi, x))
        dxu = si_to_uni(cert(dxi, x), poses)
        poses[0] += TIME_STEP * np.cos(poses[2]) * dxu[0]
        poses[1] += TIME_STEP * np.sin(poses[2]) * dxu[0]
        poses[2] += TIME_STEP * dxu[1]
    return calls, cert.failures


@dataclass
class Replay:
    milliseconds: np.ndarray
    iterations: np.ndarray
    answers: list[np.ndarray]
    failures: int
    worst_residual: float
    polished: int


def replay(
    calls: list[tuple[np.ndarray, np.ndarray]], boundary: np.ndarray, preset: str, warm: bool
) -> Replay:
    cert = certificate(boundary, preset, warm)
    times, iterations, answers = [], [], []
    worst, polished = 0.0, 0
    for dxi, x in calls:
        t0 = time.perf_counter()
        answer = cert(dxi, x)
        times.append(1e3 * (time.perf_counter() - t0))
        result = cert.last_result
        iterations.append(0 if result is None else result.iterations)
        polished += bool(result is not None and result.polished)
        if result is not None and result.ok:
            worst = max(worst, result.residual)
        answers.append(answer)
    return Replay(np.array(times), np.array(iterations), answers, cert.failures, worst, polished)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument(
        "--cases",
        nargs="+",
        default=["sparse10", "sparse50", "sparse200", "crowd200"],
        help="sparseN (any N) and/or crowd200",
    )
    parser.add_argument("--steps", type=int, default=30, help="calls per case")
    args = parser.parse_args()

    print(
        f"{'case':>10} {'solver':>10} {'ms median':>10} {'ms p95':>8} {'iter med':>9} "
        f"{'iter p95':>9} {'brakes':>7} {'polished':>9} {'max resid':>10} {'vs legacy':>10}"
    )
    for case in args.cases:
        if case.startswith("crowd"):
            poses, boundary = crowd_case(int(case[5:] or 200))
        elif case.startswith("sparse"):
            poses, boundary = sparse_case(int(case[6:]))
        else:
            raise SystemExit(f"unknown case {case!r}")
        calls, brakes = record(poses, boundary, args.steps)
        runs = {
            "legacy": replay(calls, boundary, "legacy", False),
            "fast cold": replay(calls, boundary, "fast", False),
            "fast": replay(calls, boundary, "fast", True),
        }
        legacy = runs["legacy"]
        for name, run in runs.items():
            # Largest difference from the legacy answer where legacy did not brake.
            diffs = [
                float(np.max(np.abs(a - b)))
                for a, b in zip(run.answers, legacy.answers, strict=True)
                if np.any(b)
            ]
            print(
                f"{case:>10} {name:>10} {np.median(run.milliseconds):>10.2f} "
                f"{np.percentile(run.milliseconds, 95):>8.2f} {np.median(run.iterations):>9.0f} "
                f"{np.percentile(run.iterations, 95):>9.0f} {run.failures:>7d} "
                f"{run.polished:>9d} {run.worst_residual:>10.1e} "
                f"{max(diffs, default=math.nan):>10.1e}"
            )
        if brakes:
            print(f"  note: the recording braked {brakes} time(s)")
    print(
        "ms: wall time per certificate call (build + solve); iter: OSQP iterations; "
        "vs legacy: max |u - u_legacy| (m/s) where legacy did not brake"
    )


if __name__ == "__main__":
    main()
