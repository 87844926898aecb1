"""The response phase of a run: a formation's robots serve the scenario's events on the
testbed (`coverage_policies.response.run_response` with the scenario's settings)."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

from coverage_policies.array_types import FloatArray
from coverage_policies.response import run_response, summarize
from robotarium_experiments.plan import Plan
from robotarium_experiments.response_plan import (
    ResponseEvents,
    response_backend_options,
    response_barrier,
    response_max_time,
    response_safety_radius,
    response_walls,
)
from robotarium_experiments.results import PolicyOutcome, ResponseRun
from robotarium_experiments.scenario import TESTBED_BACKENDS


def response_stations(plan: Plan, outcome: PolicyOutcome) -> FloatArray:
    """(3, N) stations of the response runs: the formation's final poses as robot poses.

    With ``backend.policy_point: projected`` the final poses are the points
    ``projection_distance`` ahead of the robots; the stations are the robot centres behind
    them (a response run starts the robots there)."""
    sc = plan.scenario
    x = outcome.final_poses.T.copy()
    if sc.backend.kind in TESTBED_BACKENDS and sc.backend.policy_point == "projected":
        d = sc.barrier.projection_distance
        x[0] -= d * np.cos(x[2])
        x[1] -= d * np.sin(x[2])
    return x


def respond(
    plan: Plan,
    outcome: PolicyOutcome,
    events: ResponseEvents,
    on_event: Callable[[int, int], None] | None = None,
) -> ResponseRun:
    """One response run of ``outcome``'s formation on ``events`` (`run_response` with the
    scenario's ``response`` and ``barrier`` settings, the partition of the policy)."""
    sc = plan.scenario
    spec = sc.response
    if spec is None:
        raise ValueError("respond needs a scenario with a response section")
    max_time = response_max_time(plan, events)
    barrier = response_barrier(sc)
    start = time.perf_counter()
    result = run_response(
        response_stations(plan, outcome),
        plan.speeds,
        events.events,
        events.arrival_times,
        kind=outcome.kind,  # type: ignore[arg-type]
        weights=outcome.cell_weights,
        rule=spec.rule,
        capture_radius=spec.capture_radius,
        dwell=spec.dwell,
        backend=spec.backend,
        backend_options=response_backend_options(sc),
        barrier_gain=barrier.gain,
        safety_radius=response_safety_radius(sc),
        projection_distance=sc.barrier.projection_distance,
        boundary_points=response_walls(sc),
        max_time=max_time,
        on_event=on_event,
        barrier_kind=barrier.kind,  # type: ignore[arg-type]
        body_safe_options=barrier.body_safe_options,
    )
    return ResponseRun(result=result, max_time=max_time, wall_time=time.perf_counter() - start)


def response_line(name: str, mode: str, run: ResponseRun) -> str:
    r = run.result
    how = "" if r.completed else f" (stopped at max_time {run.max_time:.0f} s)"
    return (
        f"response {name} {mode}: {int(r.captured.sum())}/{r.events.shape[0]} captured, "
        f"{int(r.abandoned.sum())} abandoned, {int(r.handed_over.sum())} handed over, "
        f"{int((r.detours > 0).sum())} with a detour; "
        f"measured mean {summarize(r.measured)['mean']:.3f} s, predicted "
        f"{summarize(r.predicted)['mean']:.3f} s, ratio median "
        f"{summarize(r.ratios)['median']:.3f}; collisions {r.safety.collisions}{how}; "
        f"{r.steps} steps, {run.wall_time:.1f} s"
    )
