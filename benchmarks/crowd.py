"""Crowds with random goals: safety, cost and progress of each barrier certificate, one run.

Robots start where ``Robotarium(N)`` puts them (the reference's generator: spacing 0.2 m,
random headings; past 104 robots the widest spacing that fits) and every 10 s each gets a new
goal: ``N`` distinct points of the widest lattice (pitch at most 0.2 m) in the arena less
0.1 m, drawn without replacement (the rule of ``generate_initial_conditions``). Each step the
README's loop runs: a single-integrator controller at the points 0.05 m ahead (gain 1, at most
0.2 m/s), then

* ``body_safe``: ``create_si_to_uni_mapping`` and ``create_body_safe_unicycle_certificate``,
  sent as certified;
* ``si``: the classic single-integrator certificate with boundary at the points, the mapping,
  then ``scale_to_wheel_limit`` (the pipeline of the coverage runs before this certificate);
* ``dense`` (N = 50 only): the classic simulator's dense QP built pair by pair (cvxopt),
  mapping and scaling, on the same testbed.

Per certificate call: median and p95 ms. Safety by the testbed's rule (collision iterations,
(pair, step) events), PyBullet's body contacts, closest centres, all counted after the first
2 s (in brackets: the whole run), and the longest time any robot spent in violation (safety
report); calls that braked every robot, and calls the body-safe certificate answered by
holding some robots (its solver stopped unfinished). Progress: the median distance to goal at
the end of each 10 s period over its start.

OpenBLAS is pinned to one thread unless ``OPENBLAS_NUM_THREADS`` is set: on a busy 2-core
machine its threads fight for the cores (the certificate's dense polishing step then took
several times longer).

    python benchmarks/crowd.py                      # N = 50, 100, 200 on PyBullet
    python benchmarks/crowd.py --sizes 100 --periods 2 --backend kinematic
    python benchmarks/crowd.py --sizes 200 --pipelines body_safe --max-iterations 400 1000 none
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import argparse
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from robotarium_sim.barriers.body_safe_certificate import BODY_SAFE_MAX_ITERATIONS
from robotarium_sim.constants import ARENA, ROBOT_DIAMETER, TIME_STEP
from robotarium_sim.drive import scale_to_wheel_limit
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.safety import colliding_pairs
from robotarium_sim.utilities.barrier_certificates import (
    create_body_safe_unicycle_certificate,
    create_single_integrator_barrier_certificate_with_boundary,
)
from robotarium_sim.utilities.misc import generate_initial_conditions
from robotarium_sim.utilities.transformations import create_si_to_uni_mapping

PERIOD = 10.0  # s between goal draws
SETTLE = 2.0  # s after which no violation is allowed
SPEED = 0.2  # m/s, the SI controller's cap
MARGIN = 0.1  # m, goals stay this far inside the arena

Step = Callable[[np.ndarray, np.ndarray], np.ndarray]


def goal_points(n: int, rng: np.random.Generator) -> np.ndarray:
    """``n`` goals ``(2, n)``: distinct points of the widest lattice (pitch <= 0.2 m) that
    holds them in the arena less ``MARGIN``."""
    xmin, xmax, ymin, ymax = ARENA
    width, height = xmax - xmin - 2 * MARGIN, ymax - ymin - 2 * MARGIN
    for spacing in np.arange(0.2, ROBOT_DIAMETER, -0.005):
        columns = int(width / spacing + 1e-9) + 1
        rows = int(height / spacing + 1e-9) + 1
        if columns * rows >= n:
            return generate_initial_conditions(
                n, spacing=float(spacing), width=width, height=height, rng=rng
            )[:2]
    raise ValueError(f"{n} goals do not fit in the arena")


def controller(points: np.ndarray, goals: np.ndarray) -> np.ndarray:
    """Single-integrator velocities ``(2, N)`` towards ``goals``, gain 1, capped at SPEED."""
    dxi = goals - points
    norms = np.hypot(dxi[0], dxi[1])
    return dxi * np.minimum(1.0, SPEED / np.maximum(norms, 1e-9))


def body_safe_pipeline(
    max_iterations: int | None = BODY_SAFE_MAX_ITERATIONS,
) -> tuple[Step, object]:
    si_to_uni, uni_to_si = create_si_to_uni_mapping()
    certificate = create_body_safe_unicycle_certificate(max_iterations=max_iterations)

    def step(x: np.ndarray, goals: np.ndarray) -> np.ndarray:
        return certificate(si_to_uni(controller(uni_to_si(x), goals), x), x)

    return step, certificate


def si_pipeline(certify: Callable[[np.ndarray, np.ndarray], np.ndarray]) -> Step:
    si_to_uni, uni_to_si = create_si_to_uni_mapping()

    def step(x: np.ndarray, goals: np.ndarray) -> np.ndarray:
        points = uni_to_si(x)
        return scale_to_wheel_limit(si_to_uni(certify(controller(points, goals), points), x))

    return step


@dataclass
class Outcome:
    """One certificate at one N."""

    name: str
    n: int
    milliseconds: list[float] = field(default_factory=list)
    collisions: int = 0  # (pair, step) events after SETTLE
    collision_steps: int = 0  # steps with any collision after SETTLE
    contacts: int = 0  # (pair, step) body contacts after SETTLE
    closest: float = math.inf  # closest centres after SETTLE
    all_collisions: int = 0  # steps with any collision
    all_contacts: int = 0
    closest_all: float = math.inf
    violation_seconds: float = 0.0  # the longest any robot spent in violation
    progress: list[float] = field(default_factory=list)
    failures: int = 0
    relaxations: int = 0
    holds: int = 0

    def row(self) -> str:
        ms = np.array(self.milliseconds)
        progress = " ".join(f"{p:.2f}" for p in self.progress)
        return (
            f"| {self.name} | {self.n} | {np.median(ms):.1f} | {np.percentile(ms, 95):.1f} | "
            f"{self.collision_steps} ({self.all_collisions}) | {self.contacts} "
            f"({self.all_contacts}) | {self.closest:.3f} ({self.closest_all:.3f}) | "
            f"{self.violation_seconds:.2f} | {progress} | {self.failures} | {self.holds} |"
        )


def closest_centres(x: np.ndarray) -> float:
    from scipy.spatial import cKDTree

    distances, _ = cKDTree(x[:2].T).query(x[:2].T, k=2)
    return float(distances[:, 1].min())


def run(
    name: str,
    n: int,
    periods: int,
    backend: str,
    seed: int,
    max_iterations: int | None = BODY_SAFE_MAX_ITERATIONS,
) -> Outcome:
    """``periods`` goal periods of the pipeline ``name`` for ``n`` robots (``max_iterations``:
    the body-safe certificate's cap)."""
    certificate: object | None = None
    if name == "body_safe":
        step, certificate = body_safe_pipeline(max_iterations)
    elif name == "si":
        certificate = create_single_integrator_barrier_certificate_with_boundary(solver="osqp")
        step = si_pipeline(certificate)  # type: ignore[arg-type]
    elif name == "dense":
        from step import dense_pairwise_barrier

        step = si_pipeline(dense_pairwise_barrier())
    else:
        raise ValueError(f"unknown pipeline {name!r}")
    # Its own stream: past 104 robots the start is drawn from the same lattice as the goals.
    rng = np.random.default_rng([seed, 1])
    robotarium = Robotarium(
        n, show_figure=False, sim_in_real_time=False, backend=backend, seed=seed
    )
    outcome = Outcome(name, n)
    per_period = round(PERIOD / TIME_STEP)
    settle = round(SETTLE / TIME_STEP)
    ids = np.arange(n)
    before = (0, 0)
    goals = np.zeros((2, n))
    start = np.ones(n)
    for k in range(periods * per_period + 1):
        x = robotarium.get_poses()
        if k % per_period == 0:
            if k:
                distance = np.hypot(*(goals - x[:2]))
                outcome.progress.append(float(np.median(distance) / np.median(start)))
            if k == periods * per_period:
                break
            goals = goal_points(n, rng)
            start = np.hypot(*(goals - x[:2]))
        if k == settle:
            report = robotarium.safety_report
            before = (report.collisions, report.body_contacts)
        closest = closest_centres(x)
        colliding = int(len(colliding_pairs(x)) > 0)
        outcome.closest_all = min(outcome.closest_all, closest)
        outcome.all_collisions += colliding
        if k >= settle:
            outcome.closest = min(outcome.closest, closest)
            outcome.collision_steps += colliding
        t0 = time.perf_counter()
        dxu = step(x, goals)
        outcome.milliseconds.append(1e3 * (time.perf_counter() - t0))
        robotarium.set_velocities(ids, dxu)
        robotarium.step()
    report = robotarium.safety_report
    robotarium.close()
    outcome.collisions = report.collisions - before[0]
    outcome.contacts = report.body_contacts - before[1]
    outcome.all_contacts = report.body_contacts
    outcome.violation_seconds = max(report.robot_violation_seconds, default=0.0)
    outcome.failures = report.barrier_failures
    outcome.relaxations = int(getattr(certificate, "relaxations", 0))
    outcome.holds = int(getattr(certificate, "holds", 0))
    return outcome


def iteration_cap(text: str) -> int | None:
    """``--max-iterations`` values: a positive count, or ``none`` (the solver's own caps)."""
    if text.lower() == "none":
        return None
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a positive count or 'none', got {text!r}")
    return value


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    parser.add_argument("--periods", type=int, default=3, help="10 s goal periods per run")
    parser.add_argument("--backend", choices=["pybullet", "kinematic"], default="pybullet")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--pipelines", nargs="+", default=["body_safe", "si", "dense"], help="which to run"
    )
    parser.add_argument(
        "--max-iterations",
        type=iteration_cap,
        nargs="+",
        default=[BODY_SAFE_MAX_ITERATIONS],
        help="the body-safe certificate's iteration caps to run, 'none' for the solver's own "
        f"(default: the certificate's, {BODY_SAFE_MAX_ITERATIONS})",
    )
    args = parser.parse_args()
    load = os.getloadavg()
    print(
        f"backend {args.backend}, {args.periods} periods of {PERIOD:g} s, seed {args.seed}; "
        f"load average at start {load[0]:.2f} (OPENBLAS_NUM_THREADS="
        f"{os.environ.get('OPENBLAS_NUM_THREADS')})"
    )
    print(
        "| certificate | N | median ms | p95 ms | collision iterations after 2 s (all) | "
        "contacts after 2 s (all) | closest centres after 2 s (all), m | "
        "longest violation, s | median distance / start per period | brakes | holds |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for n in args.sizes:
        for name in args.pipelines:
            if name == "dense" and n != 50:
                continue
            caps = args.max_iterations if name == "body_safe" else [None]
            for cap in caps:
                outcome = run(name, n, args.periods, args.backend, args.seed, cap)
                if name == "body_safe" and (len(caps) > 1 or cap != BODY_SAFE_MAX_ITERATIONS):
                    outcome.name = f"{name} (max_iterations {cap})"
                print(outcome.row(), flush=True)
            if outcome.relaxations:
                print(f"  ({name} relaxed {outcome.relaxations} calls)")
    print(
        f"load average at end {os.getloadavg()[0]:.2f}. Goals: no collision or contact after "
        "2 s; body_safe p95 < 15 ms at N = 100, < 40 ms at N = 200; progress <= 0.6 per "
        "period at N = 100, <= 0.85 at N = 200."
    )


if __name__ == "__main__":
    main()
