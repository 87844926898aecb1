"""Rendering a run's figures and videos; a renderer that is missing or fails is noted, never
fatal (the run's results are on disk before this)."""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from coverage_policies.array_types import FloatArray
from coverage_policies.response import STATION_TOLERANCE, ResponseResult
from robotarium_experiments.plan import Plan
from robotarium_experiments.progress import Progress
from robotarium_experiments.results import PolicyOutcome
from robotarium_experiments.results_schema import VideoEntry
from robotarium_experiments.run_state import RunState
from robotarium_experiments.tables import PUBLISHED_TABLE2


def _fig3_pair(speeds: FloatArray) -> tuple[int, int] | None:
    slow, fast = int(np.argmin(speeds)), int(np.argmax(speeds))
    return None if math.isclose(speeds[slow], speeds[fast]) else (slow, fast)


def render_figures(state: RunState, progress: Progress) -> None:
    """The figures of the run into ``figures/``; one that fails is noted, not fatal.

    Each job is a file name and a call that writes that figure to the path it is given (the
    figure functions write atomically). The figure functions are looked up in
    `robotarium_experiments.figures` when a job runs.
    """
    from robotarium_experiments import figures as fig

    jobs = _start_jobs(state, fig) + _run_jobs(state, fig) + _target_jobs(state, fig)
    for mode, responses in state.responses_by_mode().items():
        title = _response_title(state.plan, mode)
        jobs.append(
            (
                f"response_{mode}.png",
                lambda path, r=responses, t=title: fig.figure_response(path, r, title=t),
            )
        )
    directory = state.directory / "figures"
    directory.mkdir(exist_ok=True)
    for filename, write in jobs:
        rel = f"figures/{filename}"
        try:
            write(directory / filename)
        except Exception as error:  # a broken figure must not lose the run
            state.failures.append(f"{rel} failed: {type(error).__name__}: {error}")
            progress.note(state.failures[-1])
            continue
        state.figures.append(rel)
    progress.note(f"figures: {len(state.figures)} written to {directory}")


_Job = tuple[str, Callable[[Path], Any]]


def _start_jobs(state: RunState, fig: Any) -> list[_Job]:
    """Fig. 1 and 2 (the cells at the initial poses), Fig. 3 and 4 (two robots) unless every
    robot has the same speed (then a note says so)."""
    plan = state.plan
    density, domain = plan.settings.density, plan.settings.domain.as_tuple()
    p0 = plan.initial_poses[:2].T
    jobs: list[_Job] = [
        (
            "fig1_voronoi.png",
            lambda path: fig.figure_partition(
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
            lambda path: fig.figure_partition(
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
        # Fig. 3 and 4 as the paper draws them: the fastest robot's speed on the left, the
        # slowest's on the right.
        slow, fast = plan.speeds[pair[0]], plan.speeds[pair[1]]
        layout = fig.paper_pair_layout(domain)
        jobs += [
            (
                "fig3_two_robots.png",
                lambda path: fig.figure_two_robots(path, layout, [fast, slow], domain),
            ),
            (
                "fig4_lemma2.png",
                lambda path: fig.figure_lemma2(path, layout[1], layout[0], slow, fast),
            ),
        ]
    else:
        state.notes.append(
            "fig3_two_robots.png and fig4_lemma2.png skipped: all robots have the same speed"
        )
    return jobs


def _run_jobs(state: RunState, fig: Any) -> list[_Job]:
    """Fig. 5 (the final formations), the trajectories and the costs of the finished runs."""
    plan, outcomes = state.plan, state.outcomes
    density, domain = plan.settings.density, plan.settings.domain.as_tuple()
    jobs: list[_Job] = []
    if outcomes:
        finals = {n: o.final_poses[:, :2] for n, o in outcomes.items()}
        cells = {n: (o.kind, o.cell_weights) for n, o in outcomes.items()}
        paths = {n: o.run.positions for n, o in outcomes.items()}
        jobs += [
            (
                "fig5_formations.png",
                lambda path: fig.figure_formations(
                    path, finals, cells, density, domain, trajectories=paths
                ),
            ),
            (
                "trajectories.png",
                lambda path: fig.figure_trajectories(path, paths, density, domain),
            ),
        ]
        costs = {n: o.run.costs for n, o in outcomes.items()}
        jobs.append(("costs.png", lambda path: fig.figure_costs(path, costs, plan.dt)))
    return jobs


def _target_jobs(state: RunState, fig: Any) -> list[_Job]:
    """Fig. 6 (the target sets), Table II and the time distributions once targets are scored."""
    plan, outcomes = state.plan, state.outcomes
    density, domain = plan.settings.density, plan.settings.domain.as_tuple()
    jobs: list[_Job] = []
    if state.targets is not None and len(state.targets.sets):
        sets = list(state.targets.sets)
        jobs.append(
            (
                "fig6_target_sets.png",
                lambda path: fig.figure_target_sets(path, sets, density, domain),
            )
        )
    if state.scored and outcomes and plan.scenario.targets.counts:
        ours = {
            c: {n: o.targets[str(c)]["owner"].mean for n, o in outcomes.items()}
            for c in plan.scenario.targets.counts
        }
        published = PUBLISHED_TABLE2 if plan.paper_setting else {}
        jobs.append(("table2.png", lambda path: fig.figure_table2(path, ours, published)))
    if state.scored and outcomes:
        key = _largest_target_key(plan)
        if key is not None:
            times = {n: _owner_times(o, key) for n, o in outcomes.items()}
            jobs.append(
                (
                    "time_distributions.png",
                    lambda path: fig.figure_time_distributions(path, times),
                )
            )
    return jobs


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


#: What draws the videos other than the camera's: matplotlib's Agg canvas.
AGG_RENDERER = "agg"


@dataclass(frozen=True)
class VideoWritten:
    """What writing one video gave, for results.json and provenance.json.

    Attributes
    ----------
    frames : int
        Frames in the MP4.
    view : str
        ``"topdown"``, ``"camera"``, ``"response"`` or ``"compare"``.
    renderer : str
        What drew it (:data:`AGG_RENDERER`, or the camera's "osmesa", "egl", "tiny").
    gl : dict of str or None
        An OpenGL renderer's vendor, renderer and version strings (provenance.json only).
    said : tuple of str
        The renderer's fallback warnings, noted in the run.
    details : Mapping[str, Any]
        The view's own results.json fields (``mode``, ``event``, ``window``; ``policies``).
    """

    frames: int
    view: str
    renderer: str = AGG_RENDERER
    gl: dict[str, str] | None = None
    said: tuple[str, ...] = ()
    details: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class VideoJob:
    """One video of a run.

    Attributes
    ----------
    filename : str
        Its file in the run directory.
    policy : str or None
        The policy it shows (``None`` for the side-by-side video).
    write : callable
        ``write(path)`` writes the video to ``path`` (atomically: every video writer goes
        through `video.encoding.mp4_writer`) and says what it wrote.
    """

    filename: str
    policy: str | None
    write: Callable[[Path], VideoWritten]


def _write_topdown(state: RunState, outcome: PolicyOutcome, path: Path) -> VideoWritten:
    from robotarium_experiments import video

    plan, out = state.plan, state.plan.scenario.outputs
    frames = video.write_topdown_video(
        path,
        outcome.run.positions,
        outcome.headings,
        plan.speeds,
        plan.settings.density,
        plan.settings.domain.as_tuple(),
        kind=outcome.kind,
        weights=outcome.cell_weights,
        fps=out.video_fps,
        every=out.video_every,
    )
    return VideoWritten(frames=int(frames), view="topdown")


def _write_camera(state: RunState, outcome: PolicyOutcome, path: Path) -> VideoWritten:
    from robotarium_experiments import video

    plan, out = state.plan, state.plan.scenario.outputs
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        got = video.write_camera_video(
            path,
            outcome.run.positions,
            outcome.headings,
            plan.settings.domain.as_tuple(),
            fps=out.video_fps,
            every=out.video_every,
            renderer=out.camera_renderer,
            density=plan.settings.density,
            kind=outcome.kind,
            weights=outcome.cell_weights,
        )
    said = tuple(str(w.message) for w in caught if issubclass(w.category, RuntimeWarning))
    for w in caught:  # what is not the renderer's fallback is shown as usual
        if not issubclass(w.category, RuntimeWarning):
            warnings.showwarning(w.message, w.category, w.filename, w.lineno)
    return VideoWritten(
        frames=int(got.frames), view="camera", renderer=got.renderer, gl=got.gl, said=said
    )


def _write_response(
    state: RunState, result: ResponseResult, event: int, window: tuple[float, float], path: Path
) -> VideoWritten:
    from robotarium_experiments import video

    plan = state.plan
    frames = video.write_response_video(
        path,
        result,
        plan.settings.domain.as_tuple(),
        window=window,
        highlight=event,
        density=plan.settings.density,
        fps=plan.scenario.outputs.video_fps,
        # Every step: a clip of seconds, at 30 fps in real time.
        every=1,
    )
    details = {"mode": "single", "event": event, "window": list(window)}
    return VideoWritten(frames=int(frames), view="response", details=details)


def _write_compare(state: RunState, path: Path) -> VideoWritten:
    from robotarium_experiments import video

    plan, out = state.plan, state.plan.scenario.outputs
    runs = {
        name: video.CompareRun(o.run.positions, o.headings, o.run.costs, o.kind, o.cell_weights)
        for name, o in state.outcomes.items()
    }
    frames = video.write_compare_video(
        path,
        runs,
        plan.speeds,
        plan.settings.density,
        plan.settings.domain.as_tuple(),
        fps=out.video_fps,
        every=out.video_every,
        dt=plan.dt,
    )
    return VideoWritten(frames=int(frames), view="compare", details={"policies": list(runs)})


def _policy_jobs(state: RunState, name: str, outcome: PolicyOutcome) -> list[VideoJob]:
    """A policy's videos: top-down, camera and (with a response section) response."""
    jobs = [
        VideoJob(
            f"video_topdown_{name}.mp4", name, functools.partial(_write_topdown, state, outcome)
        ),
        VideoJob(
            f"video_camera_{name}.mp4", name, functools.partial(_write_camera, state, outcome)
        ),
    ]
    single = outcome.responses.get("single")
    spec = state.plan.scenario.response
    if single is not None and spec is not None:
        found = response_video_window(single.result, spec.dwell)
        if found is None:
            state.notes.append(f"video_response_{name} skipped: no event was captured")
        else:
            event, window = found
            write = functools.partial(_write_response, state, single.result, event, window)
            jobs.append(VideoJob(f"video_response_{name}.mp4", name, write))
    elif spec is not None:
        state.notes.append(f"video_response skipped: {name!r} has no single-event response run")
    return jobs


def video_jobs(state: RunState) -> list[VideoJob]:
    """The run's videos in order: per video policy `_policy_jobs`, then the controllers side
    by side (``video_compare.mp4``) when more than one finished; what is skipped is noted."""
    jobs: list[VideoJob] = []
    for name in state.plan.video_policies():
        outcome = state.outcomes.get(name)
        if outcome is None:
            state.notes.append(f"video skipped: policy {name!r} did not finish")
            continue
        jobs += _policy_jobs(state, name, outcome)
    if state.plan.scenario.outputs.video_compare:
        if len(state.outcomes) >= 2:
            jobs.append(
                VideoJob("video_compare.mp4", None, functools.partial(_write_compare, state))
            )
        else:
            state.notes.append("video_compare.mp4 skipped: fewer than two policies finished")
    return jobs


def render_videos(state: RunState, progress: Progress) -> None:
    """The MP4s of `video_jobs`; one that fails is noted, not fatal. Each video's renderer
    goes into results.json, with the GL strings of an OpenGL one into
    ``state.video_renderers`` (provenance.json); a camera renderer passed over is noted in
    one line."""
    for job in video_jobs(state):
        try:
            written = job.write(state.directory / job.filename)
        except Exception as error:  # a broken video must not lose the run
            state.failures.append(f"{job.filename} failed: {type(error).__name__}: {error}")
            progress.note(state.failures[-1])
            continue
        for line in written.said:
            state.notes.append(f"{job.filename}: {line}")
            progress.note(state.notes[-1])
        state.video_renderers[job.filename] = {"renderer": written.renderer, "gl": written.gl}
        state.videos.append(
            VideoEntry(
                file=job.filename,
                policy=job.policy,
                frames=written.frames,
                view=written.view,
                renderer=written.renderer,
                **written.details,
            )
        )
        progress.note(f"video: {job.filename} ({written.frames} frames, {written.renderer})")
