"""Run a scenario: every policy from the same start, then targets, tables, figures, video.

Phases, each timed into provenance.json:

1. ``policy:<name>`` for each policy, on the scenario's backend (`run_policy`);
2. ``targets``: the target sets and counts drawn (seeded) from the density and every finished
   formation scored by the owner rule (its own partition) and the fastest-responder rule;
3. ``response`` (only with a ``response`` section; results.json is written first): from
   every finished formation, the same seeded events serviced on the testbed, one mode after
   the other (`respond`), timed as ``response:<policy>:<mode>``;
4. ``write``: results.json, trajectories.npz, targets.npz, response.npz, tables;
5. ``figures`` and ``video`` (the rendering module is imported only then).

A KeyboardInterrupt stops the phase it lands in; finished policies are still scored and
written (with the response runs that finished), and results.json says
``"status": "interrupted"``. Any other exception is recorded as ``"status": "failed"`` with
what finished, then re-raised.
"""

from __future__ import annotations

import math
import time
import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from coverage_policies.metrics import ResponseTimes, response_times
from coverage_policies.policies import CoveragePolicy, CoverageSettings, PolicyStep
from coverage_policies.response import (
    DEFAULT_GIVE_UP,
    STATION_TOLERANCE,
    ResponseResult,
    run_response,
    summarize,
)
from coverage_policies.runs import run_ideal, run_testbed
from coverage_policies.targets import sample_targets
from robotarium_experiments.outputs import (
    atomic_path,
    atomic_write_json,
    atomic_write_npz,
    atomic_write_text,
    write_tables,
)
from robotarium_experiments.plan import (
    Plan,
    ResponseEvents,
    draw_response_events,
    response_backend_options,
    response_max_time,
    response_region,
    response_safety_radius,
    response_walls,
)
from robotarium_experiments.progress import Progress
from robotarium_experiments.provenance import PhaseTimer, now_iso, provenance
from robotarium_experiments.results import (
    SCHEMA_VERSION,
    PolicyOutcome,
    ResponseRun,
    policy_entry,
)
from robotarium_experiments.scenario import TESTBED_BACKENDS, dump_scenario
from robotarium_sim.constants import MAX_LINEAR_VELOCITY
from robotarium_sim.safety import SafetyMonitor

FloatArray = NDArray[np.float64]

#: Size of each of the ``targets.sets_of_100`` sets (Table I).
SET_SIZE = 100

#: Exit codes of a run.
EXIT_OK = 0
EXIT_OUTPUT_FAILED = 1
EXIT_INTERRUPTED = 130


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
            barrier_gain=barrier.gain,
            safety_radius=barrier.safety_radius,
            magnitude_limit=barrier.magnitude_limit,
            boundary_points=None if barrier.boundary is None else barrier.boundary.as_tuple(),
            projection_distance=barrier.projection_distance,
            angular_velocity_limit=backend.angular_velocity_limit,
            policy_point=backend.policy_point,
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
    density, domain = plan.settings.density, plan.settings.domain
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


@dataclass(eq=False)
class RunState:
    """What a run has produced so far."""

    plan: Plan
    directory: Path
    outcomes: dict[str, PolicyOutcome] = field(default_factory=dict)
    targets: TargetDraw | None = None
    scored: bool = False
    figures: list[str] = field(default_factory=list)
    videos: list[dict[str, Any]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    status: str = "complete"
    stopped_during: str | None = None
    error: str | None = None
    written_trajectories: tuple[str, ...] = ()
    written_targets: bool = False
    response_events: dict[str, ResponseEvents] | None = None
    written_response: tuple[tuple[str, str], ...] = ()

    def response_runs(self) -> tuple[tuple[str, str], ...]:
        """``(policy, mode)`` of every finished response run, by policy."""
        return tuple((name, mode) for name, o in self.outcomes.items() for mode in o.responses)


def build_results(state: RunState) -> dict[str, Any]:
    """The results.json document of ``state`` (schema version `SCHEMA_VERSION`)."""
    plan = state.plan
    sc = plan.scenario
    settings = plan.settings
    sets_seed = sc.targets.seed
    power = settings.power_weight_vector()
    return {
        "schema_version": SCHEMA_VERSION,
        "scenario": sc.run_name,
        "status": state.status,
        "interrupted": state.status == "interrupted",
        "stopped_during": state.stopped_during,
        "error": state.error,
        "backend": sc.backend.kind,
        "paper_setting": plan.paper_setting,
        "seed": sc.seed,
        "dt": plan.dt,
        "tolerance": sc.stop.tolerance,
        "max_steps": sc.stop.max_steps,
        "robots": {
            "count": plan.number_of_robots,
            "speeds": plan.speeds.tolist(),
            "gains": plan.gains.tolist(),
            "power_weights": power.tolist(),
            "initial_poses": plan.initial_poses.T.tolist(),
        },
        "targets": {
            "counts": list(sc.targets.counts),
            "sets_of_100": sc.targets.sets_of_100,
            "seed": sets_seed,
            "rng": (
                f"numpy.random.default_rng({sets_seed})"
                if sets_seed is not None
                else f"numpy.random.default_rng([{sc.seed}, 1])"
            ),
            "file": "targets.npz" if state.written_targets else None,
        },
        "response": response_settings(state),
        "policies": {
            name: policy_entry(
                o, plan.speeds, sc.outputs.cost_history_points, response=sc.response is not None
            )
            for name, o in state.outcomes.items()
        },
        "figures": list(state.figures),
        "videos": list(state.videos),
        "files": {
            "scenario": "scenario.yaml",
            "provenance": "provenance.json",
            "trajectories": "trajectories.npz" if state.written_trajectories else None,
            "targets": "targets.npz" if state.written_targets else None,
            "response": "response.npz" if state.written_response else None,
            "tables": ["tables.md", "table1.csv", "table2.csv"]
            + (["response.csv"] if sc.response is not None else []),
        },
        "warnings": list(plan.warnings),
        "notes": list(state.notes) + list(state.failures),
    }


def response_settings(state: RunState) -> dict[str, Any] | None:
    """The top-level ``"response"`` object of results.json: the settings the response runs
    used (None without a ``response`` section)."""
    sc = state.plan.scenario
    spec = sc.response
    if spec is None:
        return None
    region = response_region(sc)
    b = sc.barrier
    rng = f"[{sc.seed}, 2]" if spec.seed is None else str(spec.seed)
    return {
        "modes": list(spec.modes),
        "events": spec.events,
        "stream_events": spec.stream_events,
        "rate": spec.rate,
        "rule": spec.rule,
        "capture_radius": spec.capture_radius,
        "dwell": spec.dwell,
        "wall_margin": spec.wall_margin,
        "region": None if region is None else list(region.as_tuple()),
        "walls": list(response_walls(sc)),
        "backend": spec.backend,
        "backend_options": response_backend_options(sc),
        "barrier": {
            "kind": "unicycle_with_boundary",
            "gain": b.gain,
            "safety_radius": response_safety_radius(sc),
            "projection_distance": b.projection_distance,
            "magnitude_limit": MAX_LINEAR_VELOCITY,
        },
        "give_up": list(DEFAULT_GIVE_UP),
        "seed": spec.seed,
        "rng": f"numpy.random.default_rng({rng}).spawn(2): single, stream",
        "max_time": spec.max_time,
        "paired": paired_response(state),
        "file": "response.npz" if state.written_response else None,
    }


def paired_response(state: RunState) -> dict[str, Any]:
    """Per mode, the means over the events that every policy run in that mode captured (an
    event any of them abandoned is left out for all, so the means compare the same events):
    ``{"policies", "events", "of", "predicted_mean", "measured_mean", "total_mean"}``, the
    means by policy (null when no event is common)."""
    out: dict[str, Any] = {}
    for mode, runs in _responses_by_mode(state).items():
        common = np.all([r.captured for r in runs.values()], axis=0)
        k = int(common.sum())

        def mean(values: FloatArray, keep: NDArray[np.bool_] = common, k: int = k) -> Any:
            return float(values[keep].mean()) if k else None

        out[mode] = {
            "policies": list(runs),
            "events": k,
            "of": int(common.size),
            "predicted_mean": {n: mean(r.predicted) for n, r in runs.items()},
            "measured_mean": {n: mean(r.measured) for n, r in runs.items()},
            "total_mean": {n: mean(r.waiting + r.measured) for n, r in runs.items()},
        }
    return out


def write_trajectories(path: Path, plan: Plan, outcomes: dict[str, PolicyOutcome]) -> None:
    """trajectories.npz: the start, speeds, and per policy its positions, headings, costs,
    distances to centroids and final poses."""
    arrays: dict[str, Any] = {
        "initial_poses": plan.initial_poses,
        "speeds": plan.speeds,
        "gains": plan.gains,
        "dt": np.float64(plan.dt),
        "policies": np.array(list(outcomes), dtype=str),
    }
    for name, o in outcomes.items():
        arrays[f"{name}_positions"] = o.run.positions
        arrays[f"{name}_headings"] = o.headings
        arrays[f"{name}_costs"] = o.run.costs
        arrays[f"{name}_distances"] = o.run.distances
        arrays[f"{name}_final_poses"] = o.final_poses
    atomic_write_npz(path, arrays)


def write_targets(path: Path, targets: TargetDraw) -> None:
    """targets.npz: ``sets`` (S, 100, 2), ``counts`` (K,), ``count_<n>`` (n, 2) each."""
    arrays: dict[str, Any] = {
        "sets": targets.sets,
        "counts": np.array(list(targets.counts), dtype=np.int64),
    }
    for count, q in targets.counts.items():
        arrays[f"count_{count}"] = q
    atomic_write_npz(path, arrays)


#: Per-event arrays of a `ResponseResult` written to response.npz.
RESPONSE_ARRAYS: tuple[str, ...] = (
    "arrival_times",
    "dispatch_times",
    "capture_times",
    "responders",
    "owners",
    "handed_over",
    "abandoned",
    "predicted",
    "predicted_from_station",
    "predicted_to_capture",
    "measured",
    "waiting",
    "heading_error",
    "barrier_steps",
    "min_clearance",
    "wall_distance",
)


def write_response(path: Path, state: RunState) -> None:
    """response.npz: ``policies`` and ``modes`` (names); per mode ``<mode>_events`` (M, 2)
    (the same for every policy) and, for the stream, ``stream_arrivals`` (M,); per policy and
    mode ``<policy>_<mode>_<array>`` for each of `RESPONSE_ARRAYS` (M,), ``..._stations``
    (3, N), ``..._speeds`` (N,), ``..._poses`` (steps + 1, 3, N) float32 (every step), and
    ``..._steps``, ``..._dt``, ``..._completed`` scalars."""
    events = state.response_events or {}
    arrays: dict[str, Any] = {
        "policies": np.array([n for n, o in state.outcomes.items() if o.responses], dtype=str),
        "modes": np.array(list(events), dtype=str),
    }
    for mode, ev in events.items():
        arrays[f"{mode}_events"] = ev.events
        if ev.arrival_times is not None:
            arrays[f"{mode}_arrivals"] = ev.arrival_times
    for name, o in state.outcomes.items():
        for mode, run in o.responses.items():
            r, key = run.result, f"{name}_{mode}"
            for attr in RESPONSE_ARRAYS:
                arrays[f"{key}_{attr}"] = getattr(r, attr)
            arrays[f"{key}_stations"] = r.stations
            arrays[f"{key}_speeds"] = r.speeds
            arrays[f"{key}_poses"] = r.poses.astype(np.float32)
            arrays[f"{key}_steps"] = np.int64(r.steps)
            arrays[f"{key}_dt"] = np.float64(r.dt)
            arrays[f"{key}_completed"] = np.bool_(r.completed)
    atomic_write_npz(path, arrays)


def write_state(state: RunState) -> None:
    """Write results.json, tables and (once per change) trajectories.npz, targets.npz and
    response.npz."""
    d = state.directory
    plan = state.plan
    if plan.scenario.outputs.trajectories and state.outcomes:
        names = tuple(state.outcomes)
        if names != state.written_trajectories:
            write_trajectories(d / "trajectories.npz", plan, state.outcomes)
            state.written_trajectories = names
    if state.targets is not None and not state.written_targets:
        write_targets(d / "targets.npz", state.targets)
        state.written_targets = True
    runs = state.response_runs()
    if runs and runs != state.written_response:
        write_response(d / "response.npz", state)
        state.written_response = runs
    results = build_results(state)
    atomic_write_json(d / "results.json", results)
    write_tables(d, results)


# -- rendering --------------------------------------------------------------------------------


def _fig3_pair(speeds: FloatArray) -> tuple[int, int] | None:
    slow, fast = int(np.argmin(speeds)), int(np.argmax(speeds))
    return None if math.isclose(speeds[slow], speeds[fast]) else (slow, fast)


def render_figures(state: RunState, progress: Progress) -> None:
    """The figures of the run into ``figures/``; missing renderers are noted, not fatal."""
    try:
        from robotarium_experiments import figures as fig
    except ImportError as error:
        state.notes.append(f"figures skipped: robotarium_experiments.figures unavailable ({error})")
        progress.note(state.notes[-1])
        return
    plan = state.plan
    density, domain = plan.settings.density, plan.settings.domain.as_tuple()
    p0 = plan.initial_poses[:2].T
    outcomes = state.outcomes
    jobs: list[tuple[str, str, Callable[[Path, Callable[..., Any]], Any]]] = [
        (
            "fig1_voronoi.png",
            "figure_partition",
            lambda path, f: f(
                path,
                p0,
                density,
                domain,
                kind="voronoi",
                title="Standard Voronoi cells at the initial poses (Fig. 1)",
            ),
        ),
        (
            "fig2_mw.png",
            "figure_partition",
            lambda path, f: f(
                path,
                p0,
                density,
                domain,
                kind="mw",
                weights=plan.speeds,
                title="MW Voronoi cells at the initial poses (Fig. 2)",
            ),
        ),
    ]
    pair = _fig3_pair(plan.speeds)
    if pair is not None:
        jobs.append(
            (
                "fig3_two_robots.png",
                "figure_two_robots",
                lambda path, f: f(path, p0[list(pair)], plan.speeds[list(pair)], domain),
            )
        )
    else:
        state.notes.append("fig3_two_robots.png skipped: all robots have the same speed")
    if outcomes:
        finals = {n: o.final_poses[:, :2] for n, o in outcomes.items()}
        cells = {n: (o.kind, o.cell_weights) for n, o in outcomes.items()}
        jobs.append(
            (
                "fig5_formations.png",
                "figure_formations",
                lambda path, f: f(path, finals, cells, density, domain),
            )
        )
        costs = {n: o.run.costs for n, o in outcomes.items()}
        jobs.append(("costs.png", "figure_costs", lambda path, f: f(path, costs, plan.dt)))
    if state.targets is not None and len(state.targets.sets):
        sets = list(state.targets.sets)
        jobs.append(
            (
                "fig6_target_sets.png",
                "figure_target_sets",
                lambda path, f: f(path, sets, density, domain),
            )
        )
    if state.scored and outcomes:
        key = _largest_target_key(plan)
        if key is not None:
            times = {n: _owner_times(o, key) for n, o in outcomes.items()}
            jobs.append(
                (
                    "time_distributions.png",
                    "figure_time_distributions",
                    lambda path, f: f(path, times),
                )
            )
    for mode, responses in _responses_by_mode(state).items():
        title = _response_title(plan, mode)
        jobs.append(
            (
                f"response_{mode}.png",
                "figure_response",
                lambda path, f, r=responses, t=title: f(path, r, title=t),
            )
        )
    directory = state.directory / "figures"
    for filename, function, call in jobs:
        render = getattr(fig, function, None)
        if render is None:
            state.notes.append(f"{filename} skipped: figures.{function} is not implemented")
            continue
        rel = f"figures/{filename}"
        try:
            with atomic_path(directory / filename) as tmp:
                call(tmp, render)
        except Exception as error:  # a broken figure must not lose the run
            state.failures.append(f"{rel} failed: {type(error).__name__}: {error}")
            progress.note(state.failures[-1])
            continue
        state.figures.append(rel)
    progress.note(f"figures: {len(state.figures)} written to {directory}")


def _responses_by_mode(state: RunState) -> dict[str, dict[str, ResponseResult]]:
    """mode -> policy -> `ResponseResult` of the finished response runs."""
    out: dict[str, dict[str, ResponseResult]] = {}
    for mode in state.response_events or {}:
        runs = {
            n: o.responses[mode].result for n, o in state.outcomes.items() if mode in o.responses
        }
        if runs:
            out[mode] = runs
    return out


def _response_title(plan: Plan, mode: str) -> str:
    spec = plan.scenario.response
    assert spec is not None
    if mode == "single":
        what = f"{spec.events} single events"
    else:
        what = f"a Poisson stream of {spec.stream_events} events at {spec.rate:g}/s"
    return f"Response on the testbed ({spec.backend}), {what}, {spec.rule} rule"


def response_video_window(
    result: ResponseResult, dwell: float, *, lead: float = 0.5
) -> tuple[int, tuple[float, float]] | None:
    """The typical event of a response run and the time window that shows it.

    The event is the captured one whose measured / predicted ratio is nearest the median
    (the first such); the window runs from ``lead`` seconds before its release to when its
    responder is back within `STATION_TOLERANCE` of its station after the dwell (the end of
    the run if never). None when no event was captured.
    """
    ratios = result.ratios
    ok = np.flatnonzero(np.isfinite(ratios))
    if ok.size == 0:
        return None
    j = int(ok[np.argmin(np.abs(ratios[ok] - np.median(ratios[ok])))])
    i = int(result.responders[j])
    dt = result.dt
    after = math.ceil((result.capture_times[j] + dwell) / dt - 1e-9)
    xy = result.poses[after:, :2, i]
    home = np.hypot(xy[:, 0] - result.stations[0, i], xy[:, 1] - result.stations[1, i])
    back = np.flatnonzero(home <= STATION_TOLERANCE)
    end = (after + int(back[0])) * dt if back.size else result.steps * dt
    return j, (max(0.0, float(result.arrival_times[j]) - lead), float(end))


def _largest_target_key(plan: Plan) -> str | int | None:
    counts = plan.scenario.targets.counts
    if counts:
        return str(max(counts))
    return 0 if plan.scenario.targets.sets_of_100 else None


def _owner_times(outcome: PolicyOutcome, key: str | int) -> FloatArray:
    if isinstance(key, int):
        return outcome.target_sets[key]["owner"].times
    return outcome.targets[key]["owner"].times


def render_videos(state: RunState, progress: Progress) -> None:
    """The top-down and camera MP4s of the video policy's run."""
    plan = state.plan
    name = plan.video_policy()
    outcome = state.outcomes.get(name)
    if outcome is None:
        state.notes.append(f"video skipped: policy {name!r} did not finish")
        return
    try:
        from robotarium_experiments import video
    except ImportError as error:
        state.notes.append(f"video skipped: robotarium_experiments.video unavailable ({error})")
        progress.note(state.notes[-1])
        return
    out = plan.scenario.outputs
    domain = plan.settings.domain.as_tuple()
    positions, headings = outcome.run.positions, outcome.headings
    jobs: list[tuple[str, str, Callable[[Path, Callable[..., Any]], dict[str, Any]]]] = [
        (
            f"video_topdown_{name}.mp4",
            "write_topdown_video",
            lambda path, f: {
                "frames": int(
                    f(
                        path,
                        positions,
                        headings,
                        plan.speeds,
                        plan.settings.density,
                        domain,
                        kind=outcome.kind,
                        weights=outcome.cell_weights,
                        fps=out.video_fps,
                        every=out.video_every,
                    )
                ),
                "view": "topdown",
            },
        ),
        (
            f"video_camera_{name}.mp4",
            "write_camera_video",
            lambda path, f: dict(
                zip(
                    ("frames", "renderer"),
                    f(
                        path,
                        positions,
                        headings,
                        domain,
                        fps=out.video_fps,
                        every=out.video_every,
                        renderer=out.camera_renderer,
                    ),
                    strict=True,
                ),
                view="camera",
            ),
        ),
    ]
    single = outcome.responses.get("single")
    spec = plan.scenario.response
    if single is not None and spec is not None:
        found = response_video_window(single.result, spec.dwell)
        if found is None:
            state.notes.append("video_response skipped: no event was captured")
        else:
            event, window = found
            jobs.append(
                (
                    f"video_response_{name}.mp4",
                    "write_response_video",
                    lambda path, f: {
                        "frames": int(
                            f(
                                path,
                                single.result,
                                domain,
                                window=window,
                                highlight=event,
                                density=plan.settings.density,
                                fps=out.video_fps,
                                every=out.video_every,
                            )
                        ),
                        "view": "response",
                        "mode": "single",
                        "event": event,
                        "window": list(window),
                    },
                )
            )
    elif spec is not None:
        state.notes.append(f"video_response skipped: {name!r} has no single-event response run")
    for filename, function, call in jobs:
        render = getattr(video, function, None)
        if render is None:
            state.notes.append(f"{filename} skipped: video.{function} is not implemented")
            continue
        try:
            with atomic_path(state.directory / filename) as tmp:
                info = call(tmp, render)
        except Exception as error:
            state.failures.append(f"{filename} failed: {type(error).__name__}: {error}")
            progress.note(state.failures[-1])
            continue
        state.videos.append({"file": filename, "policy": name, **info})
        progress.note(f"video: {filename} ({info['frames']} frames)")


# -- the whole run ----------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class RunReport:
    """How a run ended: its directory, status, exit code and results document."""

    directory: Path
    status: str
    exit_code: int
    results: dict[str, Any]


def _finish_line(name: str, o: PolicyOutcome) -> str:
    run = o.run
    how = "converged" if run.converged else "stopped at max_steps"
    s = o.safety
    return (
        f"{name}: {how} after {run.steps} steps ({run.duration:.1f} s simulated), cost "
        f"{run.costs[0]:.4g} -> {run.costs[-1]:.4g}, collisions {s['collisions']}, boundary "
        f"violations {s['boundary_violations']}; {run.wall_time:.1f} s"
    )


def _score_all(state: RunState, progress: Progress) -> None:
    plan = state.plan
    state.targets = draw_targets(plan)
    for o in state.outcomes.values():
        score(plan, o, state.targets)
    state.scored = True
    parts = [f"{len(state.targets.sets)} x {SET_SIZE}"] if len(state.targets.sets) else []
    parts += [f"{c:,}" for c in state.targets.counts]
    progress.note(f"targets: {' + '.join(parts)} drawn and scored")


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
        barrier_gain=sc.barrier.gain,
        safety_radius=response_safety_radius(sc),
        projection_distance=sc.barrier.projection_distance,
        boundary_points=response_walls(sc),
        max_time=max_time,
        on_event=on_event,
    )
    return ResponseRun(result=result, max_time=max_time, wall_time=time.perf_counter() - start)


def _response_line(name: str, mode: str, run: ResponseRun) -> str:
    r = run.result
    how = "" if r.completed else f" (stopped at max_time {run.max_time:.0f} s)"
    return (
        f"response {name} {mode}: {int(r.captured.sum())}/{r.events.shape[0]} captured, "
        f"{int(r.abandoned.sum())} abandoned, {int(r.handed_over.sum())} handed over; "
        f"measured mean {summarize(r.measured)['mean']:.3f} s, predicted "
        f"{summarize(r.predicted)['mean']:.3f} s, ratio median "
        f"{summarize(r.ratios)['median']:.3f}; collisions {r.safety.collisions}{how}; "
        f"{r.steps} steps, {run.wall_time:.1f} s"
    )


def _respond_all(state: RunState, progress: Progress, timer: PhaseTimer) -> None:
    """Every mode for every finished policy (mode by mode, so an interrupted phase keeps
    complete paired comparisons), skipping runs already done."""
    plan = state.plan
    if state.response_events is None:
        state.response_events = draw_response_events(plan)
    for mode, events in state.response_events.items():
        for name, outcome in state.outcomes.items():
            if mode in outcome.responses:
                continue
            observer = progress.response(name, mode, events.events.shape[0])
            with timer.phase(f"response:{name}:{mode}"):
                run = respond(plan, outcome, events, observer)
            outcome.responses[mode] = run
            progress.finish(_response_line(name, mode, run))
            if not run.result.completed:
                state.notes.append(
                    f"response {name} {mode}: stopped at max_time {run.max_time:g} s before "
                    "every event was served and every robot was home"
                )


def execute(
    plan: Plan,
    directory: str | Path,
    *,
    video: bool | None = None,
    progress: Progress | None = None,
    scenario_file: str | Path | None = None,
    overrides: Sequence[str] = (),
    argv: Sequence[str] | None = None,
) -> RunReport:
    """Run ``plan`` into the existing (empty) ``directory``.

    Parameters
    ----------
    plan : from `build_plan`.
    directory : the run directory; created by the caller after validation.
    video : write the MP4s (None: the scenario's ``outputs.video``).
    progress : where progress goes (silent by default).
    scenario_file, overrides, argv : recorded in provenance.json.

    Returns the `RunReport`; exit code 0, 1 (a figure or video failed) or 130 (interrupted).
    Exceptions other than KeyboardInterrupt are re-raised after results.json is written with
    ``"status": "failed"``.
    """
    progress = progress or Progress(quiet=True)
    d = Path(directory)
    sc = plan.scenario
    want_video = sc.outputs.video if video is None else video
    timer = PhaseTimer()
    started = now_iso()
    state = RunState(plan=plan, directory=d)

    def write_provenance(status: str) -> None:
        atomic_write_json(
            d / "provenance.json",
            provenance(
                seed=sc.seed,
                scenario_name=sc.run_name,
                scenario_file=scenario_file,
                overrides=overrides,
                started=started,
                phases=timer.phases,
                total=timer.total,
                status=status,
                argv=argv,
            ),
        )

    atomic_write_text(
        d / "scenario.yaml", f"# resolved scenario {sc.run_name}\n" + dump_scenario(sc)
    )
    write_provenance("running")
    for warning in plan.warnings:
        progress.note(f"warning: {warning}")
    phase = "policies"
    error: BaseException | None = None
    try:
        for policy in plan.policies:
            observer = progress.policy(policy.name, sc.stop.max_steps, sc.stop.tolerance)
            with timer.phase(f"policy:{policy.name}"):
                outcome = run_policy(plan, policy, observer)
            state.outcomes[policy.name] = outcome
            progress.finish(_finish_line(policy.name, outcome))
        phase = "targets"
        with timer.phase("targets"):
            _score_all(state, progress)
        if sc.response is not None:
            # The coverage results go to disk before the long response phase, then again.
            phase = "write"
            with timer.phase("write"):
                write_state(state)
            phase = "response"
            _respond_all(state, progress, timer)
        phase = "write"
        with timer.phase("write"):
            write_state(state)
        if sc.outputs.figures:
            phase = "figures"
            with timer.phase("figures"):
                render_figures(state, progress)
        if want_video:
            phase = "video"
            with timer.phase("video"):
                render_videos(state, progress)
    except KeyboardInterrupt:
        state.status, state.stopped_during = "interrupted", phase
        progress.note(f"interrupted during {phase}; writing what finished")
        if not state.scored and state.outcomes:
            try:
                with timer.phase("targets"):
                    _score_all(state, progress)
            except KeyboardInterrupt:
                state.targets, state.scored = None, False
                for o in state.outcomes.values():
                    o.targets, o.target_sets = {}, []
    except Exception as exc:
        state.status, state.stopped_during = "failed", phase
        state.error = f"{type(exc).__name__}: {exc}"
        atomic_write_text(d / "error.txt", traceback.format_exc())
        error = exc
    with timer.phase("write"):
        write_state(state)
    write_provenance(state.status)
    if error is not None:
        raise error
    if state.status == "interrupted":
        code = EXIT_INTERRUPTED
    elif state.failures:
        code = EXIT_OUTPUT_FAILED
    else:
        code = EXIT_OK
    return RunReport(directory=d, status=state.status, exit_code=code, results=build_results(state))
