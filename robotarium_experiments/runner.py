"""Run a scenario: every policy from the same start, then targets, tables, figures, video.

The phases live in their own modules: coverage_phase (policies, targets), response_phase,
run_state (results.json and the files), rendering (figures, videos); this one runs them in
order. Phases, each timed into provenance.json:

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

import traceback
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from robotarium_experiments.coverage_phase import SET_SIZE, draw_targets, run_policy, score
from robotarium_experiments.outputs import atomic_write_json, atomic_write_text
from robotarium_experiments.plan import Plan
from robotarium_experiments.progress import Progress
from robotarium_experiments.provenance import PhaseTimer, now_iso, provenance
from robotarium_experiments.rendering import render_figures, render_videos
from robotarium_experiments.response_phase import respond, response_line
from robotarium_experiments.response_plan import (
    draw_response_events,
)
from robotarium_experiments.results import PolicyOutcome
from robotarium_experiments.run_state import (
    RunState,
    build_results,
    mark_phase,
    write_marker,
    write_outputs,
    write_state,
)
from robotarium_experiments.scenario import dump_scenario

#: Exit codes of a run.
EXIT_OK = 0
EXIT_OUTPUT_FAILED = 1
EXIT_INTERRUPTED = 130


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


def non_convergence_warning(name: str, o: PolicyOutcome) -> str | None:
    """The warning for a policy that stopped at ``max_steps``, naming its largest distance to
    its centroid (None when it converged)."""
    run = o.run
    if run.converged:
        return None
    gap = float(run.distances[-1].max())
    return (
        f"{name} did not converge: stopped at max_steps after {run.steps} steps with the "
        f"largest centroid gap {gap:.4g} m (tolerance {run.tolerance:g} m); its formation "
        "is scored as it stands"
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
            progress.finish(response_line(name, mode, run))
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

    write_provenance = _provenance_writer(state, timer, started, scenario_file, overrides, argv)

    atomic_write_text(
        d / "scenario.yaml", f"# resolved scenario {sc.run_name}\n" + dump_scenario(sc)
    )
    write_provenance("running")
    for warning in plan.warnings:
        progress.warn(warning)
    error: BaseException | None = None
    entered = ["policies"]  # the phase an exception lands in: the last one fully entered
    try:
        _run_phases(state, progress, timer, entered, want_video=want_video)
        state.status = "complete"
    except KeyboardInterrupt:
        phase = entered[-1]
        state.status, state.stopped_during = "interrupted", phase
        progress.note(f"interrupted during {phase}; writing what finished")
        _score_what_finished(state, progress, timer)
    except Exception as exc:
        state.status, state.stopped_during = "failed", entered[-1]
        state.error = f"{type(exc).__name__}: {exc}"
        atomic_write_text(d / "error.txt", traceback.format_exc())
        error = exc
    # The files, provenance.json, then results.json with the final status: last of all, so
    # a directory whose results.json is final holds everything it lists.
    with timer.phase("write"):
        write_outputs(state)
    write_provenance(state.status)
    write_marker(state)
    if error is not None:
        raise error
    if state.status == "interrupted":
        code = EXIT_INTERRUPTED
    elif state.failures:
        code = EXIT_OUTPUT_FAILED
    else:
        code = EXIT_OK
    return RunReport(directory=d, status=state.status, exit_code=code, results=build_results(state))


def _run_phases(
    state: RunState,
    progress: Progress,
    timer: PhaseTimer,
    entered: list[str],
    *,
    want_video: bool,
) -> None:
    """The phases in order, each entered with `mark_phase` and then appended to ``entered``."""
    sc = state.plan.scenario

    def enter(name: str) -> None:
        mark_phase(state, name)
        entered.append(name)

    enter("policies")
    _run_policies(state, progress, timer)
    enter("targets")
    with timer.phase("targets"):
        _score_all(state, progress)
    if sc.response is not None:
        # The coverage results go to disk before the long response phase, then again.
        enter("write")
        with timer.phase("write"):
            write_state(state)
        enter("response")
        _respond_all(state, progress, timer)
    enter("write")
    with timer.phase("write"):
        write_state(state)
    if sc.outputs.figures:
        enter("figures")
        with timer.phase("figures"):
            render_figures(state, progress)
    if want_video:
        enter("video")
        with timer.phase("video"):
            render_videos(state, progress)


def _provenance_writer(
    state: RunState,
    timer: PhaseTimer,
    started: str,
    scenario_file: str | Path | None,
    overrides: Sequence[str],
    argv: Sequence[str] | None,
) -> Callable[[str], None]:
    """``write(status)``: provenance.json of the run so far, with ``status``."""
    sc = state.plan.scenario

    def write_provenance(status: str) -> None:
        atomic_write_json(
            state.directory / "provenance.json",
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
                rendering=state.video_renderers,
            ),
        )

    return write_provenance


def _run_policies(state: RunState, progress: Progress, timer: PhaseTimer) -> None:
    """Every policy of the plan from the same start, with its line and any non-convergence
    warning."""
    plan, sc = state.plan, state.plan.scenario
    for policy in plan.policies:
        observer = progress.policy(policy.name, sc.stop.max_steps, sc.stop.tolerance)
        with timer.phase(f"policy:{policy.name}"):
            outcome = run_policy(plan, policy, observer)
        state.outcomes[policy.name] = outcome
        progress.finish(_finish_line(policy.name, outcome))
        warning = non_convergence_warning(policy.name, outcome)
        if warning is not None:
            state.warnings.append(warning)
            progress.warn(warning)


def _score_what_finished(state: RunState, progress: Progress, timer: PhaseTimer) -> None:
    """After an interrupt: score the finished formations if the targets phase did not; a second
    interrupt there leaves them unscored."""
    if not state.scored and state.outcomes:
        try:
            with timer.phase("targets"):
                _score_all(state, progress)
        except KeyboardInterrupt:
            state.targets, state.scored = None, False
            for o in state.outcomes.values():
                o.targets, o.target_sets = {}, []
