"""The coverage phase of a run: each policy from the scenario's start on its backend, then the
targets drawn and every formation scored by both responder rules."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.metrics import ResponseTimes, response_times
from coverage_policies.policies import CoveragePolicy, CoverageSettings, PolicyStep
from coverage_policies.runs import run_ideal, run_testbed
from coverage_policies.targets import sample_targets
from robotarium_experiments.plan import Plan
from robotarium_experiments.results import PolicyOutcome
from robotarium_sim.safety import SafetyMonitor

#: Size of each of the ``targets.sets_of_100`` sets (Table I).
SET_SIZE = 100


@dataclass(frozen=True)
class _ObservedPolicy(CoveragePolicy):
    """A registered policy that reports each evaluation to ``observer`` (for progress)."""

    observer: Callable[[PolicyStep], None] | None = field(default=None, compare=False)

    def step(self, positions: ArrayLike, settings: CoverageSettings) -> PolicyStep:
        out = super().step(positions, settings)
        if self.observer is not None:
            self.observer(out)
        return out


def motion_headings(positions: FloatArray, initial: FloatArray) -> FloatArray:
    """Headings ``(T+1, N)`` along the motion of ``positions`` ``(T+1, N, 2)``.

    For the ideal backend, which has no headings: a robot faces the way it last moved,
    ``initial`` ``(N,)`` until it first moves.
    """
    out = np.empty(positions.shape[:2])
    out[0] = initial
    step = np.diff(positions, axis=0)
    moving = np.hypot(step[..., 0], step[..., 1]) > 1e-12
    angle = np.arctan2(step[..., 1], step[..., 0])
    for t in range(step.shape[0]):
        out[t + 1] = np.where(moving[t], angle[t], out[t])
    return out


def logged_safety(
    positions: FloatArray, headings: FloatArray, domain: tuple[float, float, float, float]
) -> dict[str, Any]:
    """The testbed's collision and boundary counts applied to a logged ideal run.

    Point robots with the given headings after every step (steps 1..T), the domain as the
    arena; no bodies, so no contacts, and no actuator or barrier checks.
    """
    n = positions.shape[1]
    monitor = SafetyMonitor(n, arena=domain)
    none = np.empty((0, 2), dtype=np.int64)
    for t in range(1, positions.shape[0]):
        monitor.record_poses(np.vstack([positions[t].T, headings[t]]), none)
    report = monitor.report.to_dict()
    report["checked_by"] = "log"
    return report


def run_policy(
    plan: Plan, policy: CoveragePolicy, observer: Callable[[PolicyStep], None] | None = None
) -> PolicyOutcome:
    """Run one policy of ``plan`` from its initial poses on the scenario's backend."""
    sc = plan.scenario
    observed = _ObservedPolicy(
        policy.name, policy.kind, policy.cost_name, policy.always_saturate, observer=observer
    )
    stop = sc.stop
    if sc.backend.kind == "ideal":
        run = run_ideal(
            observed,
            plan.settings,
            plan.initial_poses[:2].T,
            dt=plan.dt,
            tolerance=stop.tolerance,
            max_steps=stop.max_steps,
        )
        headings = motion_headings(run.positions, plan.initial_poses[2])
        safety = logged_safety(run.positions, headings, plan.settings.domain.as_tuple())
    else:
        backend = sc.backend
        options = {
            key: getattr(backend, key)
            for key in ("substeps", "solver_iterations")
            if getattr(backend, key) is not None
        }
        barrier = sc.barrier
        run = run_testbed(
            observed,
            plan.settings,
            plan.initial_poses,
            backend=backend.kind,  # type: ignore[arg-type]
            backend_options=options or None,
            tolerance=stop.tolerance,
            max_steps=stop.max_steps,
            barrier_gain=barrier.resolved_gain,
            safety_radius=barrier.safety_radius,
            magnitude_limit=barrier.magnitude_limit,
            boundary_points=None if barrier.boundary is None else barrier.boundary.as_tuple(),
            projection_distance=barrier.projection_distance,
            angular_velocity_limit=backend.angular_velocity_limit,
            policy_point=backend.policy_point,
            barrier_kind=barrier.kind,
            body_safe_options=barrier.body_safe_options(),
        )
        assert run.headings is not None and run.safety is not None
        headings = run.headings
        safety = run.safety.to_dict()
        safety["checked_by"] = "testbed"
    final = np.column_stack([run.final_positions, headings[-1]])
    return PolicyOutcome(
        run=run,
        final_poses=final,
        headings=headings,
        safety=safety,
        kind=policy.kind,
        cell_weights=policy.cell_weights(plan.settings),
        cost_name=policy.cost_name,
    )


@dataclass(frozen=True, eq=False)
class TargetDraw:
    """The targets of a run: ``sets`` ``(S, 100, 2)`` and ``counts`` count -> ``(count, 2)``."""

    sets: FloatArray
    counts: dict[int, FloatArray]


def draw_targets(plan: Plan) -> TargetDraw:
    """The scenario's targets: the sets of 100 first, then each count in order, all from one
    generator (`Plan.targets_rng`), so the same scenario always draws the same targets."""
    sc = plan.scenario.targets
    rng = plan.targets_rng()
    density, domain = plan.target_density, plan.settings.domain
    sets = [sample_targets(density, SET_SIZE, domain, rng) for _ in range(sc.sets_of_100)]
    counts = {c: sample_targets(density, c, domain, rng) for c in sc.counts}
    arr = np.array(sets) if sets else np.empty((0, SET_SIZE, 2))
    return TargetDraw(sets=arr, counts=counts)


def score(plan: Plan, outcome: PolicyOutcome, targets: TargetDraw) -> None:
    """Fill ``outcome.targets`` and ``outcome.target_sets`` by both responder rules."""
    final = outcome.final_poses[:, :2]

    def both(q: FloatArray) -> dict[str, ResponseTimes]:
        return {
            "owner": response_times(
                final,
                plan.speeds,
                q,
                rule="owner",
                kind=outcome.kind,  # type: ignore[arg-type]
                weights=outcome.cell_weights,
            ),
            "fastest": response_times(final, plan.speeds, q, rule="fastest"),
        }

    outcome.target_sets = [both(q) for q in targets.sets]
    outcome.targets = {str(c): both(q) for c, q in targets.counts.items()}
