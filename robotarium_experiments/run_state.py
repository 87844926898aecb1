"""What a run has produced so far (`RunState`), its results.json document, and the files
written from it (results.json, tables, trajectories.npz, targets.npz, response.npz)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from coverage_policies.array_types import FloatArray
from coverage_policies.response import DEFAULT_GIVE_UP, ResponseResult
from robotarium_experiments.coverage_phase import TargetDraw
from robotarium_experiments.outputs import atomic_write_json, atomic_write_npz, write_tables
from robotarium_experiments.plan import Plan
from robotarium_experiments.response_plan import (
    ResponseEvents,
    response_backend_options,
    response_barrier,
    response_region,
    response_safety_radius,
    response_walls,
)
from robotarium_experiments.results import SCHEMA_VERSION, PolicyOutcome, policy_entry
from robotarium_experiments.results_schema import (
    BodySafeBarrier,
    Densities,
    DensityEntry,
    Files,
    PairedMeans,
    ResponseSettings,
    Results,
    Robots,
    SingleIntegratorBarrier,
    TargetsEntry,
    VideoEntry,
)
from robotarium_experiments.scenario import DensitySpec
from robotarium_sim.constants import MAX_LINEAR_VELOCITY


@dataclass(eq=False)
class RunState:
    """What a run has produced so far."""

    plan: Plan
    directory: Path
    outcomes: dict[str, PolicyOutcome] = field(default_factory=dict)
    targets: TargetDraw | None = None
    scored: bool = False
    figures: list[str] = field(default_factory=list)
    videos: list[VideoEntry] = field(default_factory=list)
    #: Per video file: the renderer and, for OpenGL ones, the GL strings (provenance.json).
    video_renderers: dict[str, dict[str, Any]] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    #: Warnings found while running (a controller that did not converge), after the plan's.
    warnings: list[str] = field(default_factory=list)
    failures: list[str] = field(default_factory=list)
    #: ``running`` until the last write; then ``complete``, ``interrupted`` or ``failed``.
    status: str = "running"
    #: The phase being run (results.json names it while the run is ``running``).
    phase: str | None = None
    stopped_during: str | None = None
    error: str | None = None
    written_trajectories: tuple[str, ...] = ()
    written_targets: bool = False
    response_events: dict[str, ResponseEvents] | None = None
    written_response: tuple[tuple[str, str], ...] = ()
    written_tables: bool = False

    def response_runs(self) -> tuple[tuple[str, str], ...]:
        """``(policy, mode)`` of every finished response run, by policy."""
        return tuple((name, mode) for name, o in self.outcomes.items() for mode in o.responses)

    def responses_by_mode(self) -> dict[str, dict[str, ResponseResult]]:
        """mode -> policy -> `ResponseResult` of the finished response runs."""
        out: dict[str, dict[str, ResponseResult]] = {}
        for mode in self.response_events or {}:
            runs = {
                n: o.responses[mode].result for n, o in self.outcomes.items() if mode in o.responses
            }
            if runs:
                out[mode] = runs
        return out


def build_results(state: RunState) -> dict[str, Any]:
    """The results.json document of ``state`` (`results_schema.Results`, schema version
    `SCHEMA_VERSION`)."""
    return results_model(state).document()


def results_model(state: RunState) -> Results:
    """``state`` as a `results_schema.Results`."""
    plan = state.plan
    sc = plan.scenario
    sets_seed = sc.targets.seed
    return Results(
        schema_version=SCHEMA_VERSION,
        scenario=sc.run_name,
        status=state.status,
        interrupted=state.status == "interrupted",
        phase=state.phase if state.status == "running" else None,
        stopped_during=state.stopped_during,
        error=state.error,
        backend=sc.backend.kind,
        paper_setting=plan.paper_setting,
        seed=sc.seed,
        dt=plan.dt,
        tolerance=sc.stop.tolerance,
        max_steps=sc.stop.max_steps,
        robots=Robots(
            count=plan.number_of_robots,
            speeds=plan.speeds.tolist(),
            gains=plan.gains.tolist(),
            power_weights=plan.settings.power_weight_vector().tolist(),
            initial_poses=plan.initial_poses.T.tolist(),
        ),
        density=Densities(
            policies=density_entry(sc.density),
            targets=density_entry(sc.targets.density or sc.density),
        ),
        targets=TargetsEntry(
            counts=list(sc.targets.counts),
            sets_of_100=sc.targets.sets_of_100,
            seed=sets_seed,
            rng=(
                f"numpy.random.default_rng({sets_seed})"
                if sets_seed is not None
                else f"numpy.random.default_rng([{sc.seed}, 1])"
            ),
            file="targets.npz" if state.written_targets else None,
        ),
        response=response_settings(state),
        policies={
            name: policy_entry(
                o, plan.speeds, sc.outputs.cost_history_points, response=sc.response is not None
            )
            for name, o in state.outcomes.items()
        },
        figures=list(state.figures),
        videos=list(state.videos),
        files=Files(
            scenario="scenario.yaml",
            provenance="provenance.json",
            trajectories="trajectories.npz" if state.written_trajectories else None,
            targets="targets.npz" if state.written_targets else None,
            response="response.npz" if state.written_response else None,
            tables=(
                ["tables.md", "table1.csv", "table2.csv"]
                + (["response.csv"] if sc.response is not None else [])
                if state.written_tables
                else []
            ),
        ),
        warnings=list(plan.warnings) + list(state.warnings),
        notes=list(state.notes) + list(state.failures),
    )


def density_entry(spec: DensitySpec) -> DensityEntry:
    """results.json's description of a density: its kind, the Sigma reading of (23), and the
    mixture's parameters where it has them."""
    if spec.kind == "gaussian_mixture":
        return DensityEntry(
            kind=spec.kind,
            sigma_reading=spec.reading,
            weights=spec.weights,
            means=spec.means,
            covariances=spec.covariances,
        )
    return DensityEntry(kind=spec.kind, sigma_reading=spec.reading)


def response_settings(state: RunState) -> ResponseSettings | None:
    """The top-level ``"response"`` object of results.json: the settings the response runs
    used (None without a ``response`` section)."""
    sc = state.plan.scenario
    spec = sc.response
    if spec is None:
        return None
    region = response_region(sc)
    b = sc.barrier
    chosen = response_barrier(sc)
    rng = f"[{sc.seed}, 2]" if spec.seed is None else str(spec.seed)
    barrier: SingleIntegratorBarrier | BodySafeBarrier
    if chosen.kind == "unicycle_with_boundary":
        barrier = SingleIntegratorBarrier(
            kind="unicycle_with_boundary",
            gain=chosen.gain,
            safety_radius=response_safety_radius(sc),
            projection_distance=b.projection_distance,
            magnitude_limit=MAX_LINEAR_VELOCITY,
        )
    else:
        barrier = BodySafeBarrier(
            kind="body_safe",
            gain=chosen.gain,
            projection_distance=b.projection_distance,
            **(chosen.body_safe_options or {}),
        )
    return ResponseSettings(
        modes=list(spec.modes),
        events=spec.events,
        stream_events=spec.stream_events,
        rate=spec.rate,
        rule=spec.rule,
        capture_radius=spec.capture_radius,
        dwell=spec.dwell,
        wall_margin=spec.wall_margin,
        region=None if region is None else list(region.as_tuple()),
        walls=list(response_walls(sc)),
        backend=spec.backend,
        backend_options=response_backend_options(sc),
        barrier=barrier,
        give_up=list(DEFAULT_GIVE_UP),
        seed=spec.seed,
        rng=f"numpy.random.default_rng({rng}).spawn(2): single, stream",
        max_time=spec.max_time,
        paired=paired_response(state),
        file="response.npz" if state.written_response else None,
    )


def paired_response(state: RunState) -> dict[str, PairedMeans]:
    """Per mode, the means over the events that every policy run in that mode captured (an
    event any of them abandoned is left out for all, so the means compare the same events):
    the policies, ``events`` common of ``of``, and the means by policy (null when no event is
    common)."""
    out: dict[str, PairedMeans] = {}
    for mode, runs in state.responses_by_mode().items():
        common = np.all([r.captured for r in runs.values()], axis=0)
        k = int(common.sum())

        def mean(values: FloatArray, keep: NDArray[np.bool_] = common, k: int = k) -> Any:
            return float(values[keep].mean()) if k else None

        out[mode] = PairedMeans(
            policies=list(runs),
            events=k,
            of=int(common.size),
            predicted_mean={n: mean(r.predicted) for n, r in runs.items()},
            measured_mean={n: mean(r.measured) for n, r in runs.items()},
            total_mean={n: mean(r.waiting + r.measured) for n, r in runs.items()},
        )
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
    "abandon_times",
    "detours",
)


def write_response(path: Path, state: RunState) -> None:
    """response.npz: ``policies`` and ``modes`` (names); per mode ``<mode>_events`` (M, 2)
    (the same for every policy) and, for the stream, ``stream_arrivals`` (M,); per policy and
    mode ``<policy>_<mode>_<array>`` for each of `RESPONSE_ARRAYS` (M,), ``..._stations``
    (3, N), ``..._speeds`` (N,), ``..._poses`` (steps + 1, 3, N) float32 (every step), and
    ``..._steps``, ``..._dt``, ``..._completed``, ``..._capture_radius``,
    ``..._return_detours`` scalars."""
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
            arrays[f"{key}_capture_radius"] = np.float64(r.capture_radius)
            arrays[f"{key}_return_detours"] = np.int64(r.return_detours)
    atomic_write_npz(path, arrays)


def mark_phase(state: RunState, phase: str) -> None:
    """Enter ``phase``: results.json says ``running`` in it (the run directory's marker)."""
    state.phase = phase
    atomic_write_json(state.directory / "results.json", build_results(state))


def write_state(state: RunState) -> None:
    """Write (once per change) trajectories.npz, targets.npz and response.npz, then the
    tables, then results.json last, so every file it lists is on disk before it."""
    write_outputs(state)
    write_marker(state)


def write_marker(state: RunState) -> None:
    """results.json from ``state`` (the run directory's marker: see `run_directory`)."""
    atomic_write_json(state.directory / "results.json", build_results(state))


def write_outputs(state: RunState) -> None:
    """Everything of `write_state` but results.json."""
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
    state.written_tables = True  # the tables list themselves
    write_tables(d, build_results(state))
