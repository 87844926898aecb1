"""The comparison video (three panels on one clock, the cost so far) and the videos of a run:
which controllers are filmed, the renderer recorded in results.json and provenance.json, and
the fallback when libOSMesa is missing."""

from __future__ import annotations

import io
import json
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from coverage_policies.densities import paper_density
from coverage_policies.domain import Domain
from coverage_policies.policies import paper_setting
from coverage_policies.runs import initial_poses
from robotarium_experiments import video
from robotarium_experiments.figures import robot_colors
from robotarium_experiments.plan import build_plan
from robotarium_experiments.progress import Progress
from robotarium_experiments.results import check_results
from robotarium_experiments.runner import execute
from robotarium_experiments.scenario import validate_data
from robotarium_experiments.video import CompareFrames, CompareRun, write_compare_video

NAMES = ("lloyd", "temporal", "power")
LENGTHS = {"lloyd": 24, "temporal": 12, "power": 30}  # steps of each run; temporal stops first
PANEL = (320, 210)
STRIP = 90


@pytest.fixture(scope="module")
def runs() -> dict[str, CompareRun]:
    """Three runs of 10 robots from one start, each to its own goals, of different lengths."""
    start = initial_poses(10, np.random.default_rng(1))[:2].T
    out = {}
    for i, name in enumerate(NAMES):
        goal = np.clip(start + np.random.default_rng(i).normal(0, 0.3, start.shape), -0.9, 0.9)
        steps = LENGTHS[name]
        a = np.linspace(0.0, 1.0, steps + 1)[:, None, None]
        p = start * (1 - a) + goal * a
        d = goal - start
        h = np.broadcast_to(np.arctan2(d[:, 1], d[:, 0]), (steps + 1, 10)).copy()
        kind = {"lloyd": "voronoi", "temporal": "mw", "power": "power"}[name]
        weights = np.full(10, 0.3) if kind == "power" else None
        out[name] = CompareRun(p, h, np.linspace(3.0, 1.0 + 0.4 * i, steps + 1), kind, weights)
    return out


def frames_of(runs: dict[str, CompareRun]) -> CompareFrames:
    return CompareFrames(
        runs, paper_setting().speeds, paper_density(), Domain(), trail_steps=6, dt=0.033,
        panel=PANEL, strip=STRIP, resolution=(50, 80),
    )  # fmt: skip


def test_compare_video_three_panels_one_clock(tmp_path: Path, runs: dict) -> None:
    out = tmp_path / "compare.mp4"
    n = write_compare_video(
        out, runs, paper_setting().speeds, paper_density(), None, every=6, trail=1, panel=PANEL,
        strip=STRIP, resolution=(50, 80),
    )  # fmt: skip
    # One clock: frames run to the longest run's last step (30), every 6 steps.
    assert n == len(range(0, 31, 6)) == 6
    reader = imageio.get_reader(out, format="FFMPEG")
    try:
        decoded = [np.asarray(f) for f in reader]
    finally:
        reader.close()
    assert len(decoded) == 6
    assert decoded[0].shape == (PANEL[1] + STRIP, 3 * PANEL[0], 3)
    frames = frames_of(runs)
    assert frames.clock(12) == "t = 0.40 s   (step 12, every controller from the same start)"
    colors = np.round(robot_colors(10)[:, :3] * 255)
    for j, image in enumerate(decoded):
        k = 6 * j
        for i, (name, panel) in enumerate(zip(NAMES, frames.panels, strict=True)):
            # Each panel shows its own run at the common step, a stopped run its last poses.
            own = min(k, LENGTHS[name])
            p = np.asarray(runs[name].positions)[own]
            h = np.asarray(runs[name].headings)[own]
            behind = p - 0.03 * np.column_stack([np.cos(h), np.sin(h)])
            u, v = panel.axes.transData.transform(behind).T
            rows = np.round(PANEL[1] - v - 0.5).astype(int)
            cols = np.round(u - 0.5).astype(int) + i * PANEL[0]
            # The robot's colour within a pixel or two of the point (small robots, H.264).
            hits = [
                (
                    np.abs(image[r - 2 : r + 3, c - 2 : c + 3].astype(float) - color).max(axis=2)
                    < 40
                ).any()
                for r, c, color in zip(rows, cols, colors, strict=True)
            ]
            hits = np.array(hits)
            assert hits.mean() >= 0.8, (j, name)  # robots may overlap one another
        # The three panels' titles come from one step: the temporal run says it stopped.
        assert [p.clock(k).endswith("(converged)") for p in frames.panels] == [
            k >= 24,
            k >= 12,
            k >= 30,
        ]


def test_compare_strip_draws_the_costs_so_far(runs: dict) -> None:
    frames = frames_of(runs)
    early, late = frames.strip(3).astype(int), frames.strip(30).astype(int)
    assert early.shape == (STRIP, 3 * PANEL[0], 4)
    # The curves grow to the right with time: more coloured pixels later.
    lloyd = np.round(np.array([31, 119, 180]))  # tab:blue
    count = [int((np.abs(x[..., :3] - lloyd).max(axis=2) < 30).sum()) for x in (early, late)]
    assert count[1] > 3 * max(count[0], 1)
    panel_titles = [p.clock(30) for p in frames.panels]
    assert panel_titles[1] == "temporal (MW Voronoi)   cost 1.4   (converged)"


def test_compare_video_checks_its_runs(tmp_path: Path, runs: dict) -> None:
    bad = {**runs, "power": CompareRun(runs["power"].positions, None, [1.0, 2.0], "power", None)}
    with pytest.raises(ValueError, match=r"runs\['power'\].costs must be finite with shape"):
        write_compare_video(tmp_path / "x.mp4", bad, paper_setting().speeds, paper_density(), None)
    with pytest.raises(ValueError, match="runs must name at least one run"):
        write_compare_video(tmp_path / "x.mp4", {}, paper_setting().speeds, paper_density(), None)
    assert not list(tmp_path.iterdir())


# -- a run's videos ---------------------------------------------------------------------------

SCENARIO = {
    "name": "small",
    "robots": {"count": 4, "speeds": [0.2, 0.1, 0.15, 0.2]},
    "partition": {"resolution": [50, 80]},
    "backend": {"kind": "ideal"},
    "stop": {"max_steps": 20},
    "targets": {"counts": [100], "sets_of_100": 0},
    "outputs": {"figures": False, "video_every": 10, "video_policy": ["lloyd", "power"]},
}


def run_videos(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, **outputs: object) -> dict:
    """A small run whose top-down and compare writers are faked (tested above), so only the
    camera videos are rendered, at 160 x 100."""

    def fake(path, *args, **kwargs):
        Path(path).write_bytes(b"fake")
        return 3

    real_camera = video.write_camera_video
    monkeypatch.setattr(video, "write_topdown_video", fake)
    monkeypatch.setattr(video, "write_compare_video", fake)
    monkeypatch.setattr(
        video, "write_camera_video", lambda *a, **k: real_camera(*a, size=(160, 100), **k)
    )
    data = {**SCENARIO, "outputs": {**SCENARIO["outputs"], **outputs}}
    d = tmp_path / "run"
    d.mkdir()
    report = execute(
        build_plan(validate_data(data)), d, video=True, progress=Progress(io.StringIO())
    )
    assert report.exit_code == 0, report.results["notes"]
    results = json.loads((d / "results.json").read_text())
    assert check_results(results) == []
    return {"results": results, "provenance": json.loads((d / "provenance.json").read_text())}


def test_run_films_the_listed_controllers_and_the_comparison(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    got = run_videos(tmp_path, monkeypatch, camera_renderer="tiny")
    videos = got["results"]["videos"]
    assert [(v["file"], v["policy"], v["renderer"]) for v in videos] == [
        ("video_topdown_lloyd.mp4", "lloyd", "agg"),
        ("video_camera_lloyd.mp4", "lloyd", "tiny"),
        ("video_topdown_power.mp4", "power", "agg"),
        ("video_camera_power.mp4", "power", "tiny"),
        ("video_compare.mp4", None, "agg"),
    ]
    assert videos[-1]["policies"] == ["lloyd", "temporal", "power"]
    assert videos[1]["frames"] == len(range(0, 21, 10))
    assert got["provenance"]["rendering"]["video_camera_power.mp4"] == {
        "renderer": "tiny",
        "gl": None,
    }


def test_run_records_the_osmesa_renderer(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    ok, reason = video.osmesa_status()
    if not ok:
        pytest.skip(f"OSMesa does not work here: {reason}")
    got = run_videos(tmp_path, monkeypatch, video_policy="temporal", video_compare=False)
    (camera,) = [v for v in got["results"]["videos"] if v["view"] == "camera"]
    assert camera["renderer"] == "osmesa"
    gl = got["provenance"]["rendering"]["video_camera_temporal.mp4"]
    assert gl == {"renderer": "osmesa", "gl": video.osmesa_info()}
    assert gl["gl"]["vendor"] and gl["gl"]["renderer"]
    assert got["results"]["notes"] == []


def test_run_without_libosmesa_falls_back_and_says_why(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(video.osmesa, "osmesa_library", lambda: None)
    monkeypatch.setattr(video.egl, "egl_plugin_path", lambda: None)  # and no EGL either
    got = run_videos(tmp_path, monkeypatch, video_policy="temporal", camera_renderer="osmesa")
    (camera,) = [v for v in got["results"]["videos"] if v["view"] == "camera"]
    assert camera["renderer"] == "tiny"
    (note,) = got["results"]["notes"]
    assert note.startswith(
        "video_camera_temporal.mp4: renderer='osmesa': OSMesa is not available (libOSMesa was "
        "not found; install Mesa's libOSMesa (Debian/Ubuntu: apt-get install libosmesa6))"
    )
    assert note.endswith("using PyBullet's TinyRenderer")


def test_a_failing_video_is_noted_and_leaves_no_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def broken(path, *args, **kwargs):
        # As a writer fails midway: mp4_writer's temporary file is removed, nothing is renamed.
        with video.mp4_writer(path, 10.0) as writer:
            writer.append_data(np.zeros((16, 16, 3), np.uint8))
            raise RuntimeError("disk full")

    monkeypatch.setattr(video, "write_topdown_video", broken)
    monkeypatch.setattr(
        video, "write_camera_video", lambda path, *a, **k: video.CameraVideo(0, "tiny")
    )
    data = {**SCENARIO, "outputs": {**SCENARIO["outputs"], "video_policy": "lloyd"}}
    data["outputs"]["video_compare"] = False
    d = tmp_path / "run"
    d.mkdir()
    report = execute(
        build_plan(validate_data(data)), d, video=True, progress=Progress(io.StringIO())
    )
    assert report.exit_code != 0
    assert "video_topdown_lloyd.mp4 failed: RuntimeError: disk full" in report.results["notes"]
    assert [v["file"] for v in report.results["videos"]] == ["video_camera_lloyd.mp4"]
    assert not list(d.glob("*topdown*")) and not list(d.glob(".*tmp*"))


def test_video_policy_must_be_compared() -> None:
    from robotarium_experiments.scenario import ScenarioError

    bad = {**SCENARIO, "outputs": {"video_policy": ["lloyd", "lloyd"]}}
    with pytest.raises(ScenarioError, match=r"outputs.video_policy\[1\]: 'lloyd' is listed twice"):
        validate_data(bad)
    bad = {**SCENARIO, "policies": {"names": ["lloyd"]}, "outputs": {"video_policy": ["power"]}}
    with pytest.raises(ScenarioError, match=r"video_policy\[0\]: 'power' is not in policies.names"):
        validate_data(bad)
