"""Response runs in scenarios: the `response` section, its seeded events, the runner's
response phase, results.json, response.npz, the response table, and interrupts."""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np
import pytest

from coverage_policies.partitions import owners_of_points, score_coefficients
from coverage_policies.response import poisson_arrivals, run_response
from coverage_policies.targets import sample_targets
from robotarium_experiments import runner
from robotarium_experiments.plan import build_plan
from robotarium_experiments.progress import Progress
from robotarium_experiments.rendering import response_video_window
from robotarium_experiments.response_plan import (
    ResponseBarrier,
    draw_response_events,
    response_barrier,
    response_region,
    response_safety_radius,
)
from robotarium_experiments.results import check_results
from robotarium_experiments.runner import execute
from robotarium_experiments.scenario import (
    ResponseSpec,
    ScenarioError,
    apply_overrides,
    validate_data,
)

#: 4 robots, a short ideal coverage phase, 3 single events and a stream of 4 on the
#: kinematic testbed: a few seconds.
RESPONSE = {
    "modes": ["single", "stream"],
    "events": 3,
    "stream_events": 4,
    "rate": 1.0,
    "dwell": 0.3,
    "backend": "kinematic",
}
TINY = {
    "name": "tiny",
    "robots": {"count": 4, "speeds": [0.2, 0.1, 0.15, 0.2]},
    "partition": {"resolution": [50, 80]},
    "backend": {"kind": "ideal"},
    "stop": {"max_steps": 80},
    "targets": {"counts": [200], "sets_of_100": 0},
    "outputs": {"figures": False, "cost_history_points": 10, "video_every": 10},
    "response": RESPONSE,
}
POLICY_NAMES = ("lloyd", "temporal", "power")


def tiny(**changes: object) -> dict:
    return {**TINY, **changes}


def problems_of(data: dict) -> list[str]:
    with pytest.raises(ScenarioError) as info:
        build_plan(validate_data(data))
    return info.value.problems


def wall_distance(points: np.ndarray, walls: tuple[float, float, float, float]) -> np.ndarray:
    x, y = points[:, 0], points[:, 1]
    return np.min(np.stack([x - walls[0], walls[1] - x, y - walls[2], walls[3] - y]), axis=0)


# -- the schema -------------------------------------------------------------------------------


def test_defaults_and_no_section() -> None:
    spec = validate_data({"response": {}}).response
    assert spec == ResponseSpec()
    assert spec is not None and spec.modes == ["single"]
    assert (spec.events, spec.stream_events, spec.rate, spec.rule) == (200, 100, None, "owner")
    assert (spec.capture_radius, spec.dwell, spec.wall_margin) == (0.05, 1.0, 0.1)
    assert (spec.backend, spec.seed, spec.max_time) == ("pybullet", None, None)
    assert validate_data({}).response is None
    # --set creates the section.
    data = apply_overrides({}, ["response.modes=[stream]", "response.rate=0.5"])
    assert validate_data(data).response == ResponseSpec(modes=["stream"], rate=0.5)


@pytest.mark.parametrize(
    ("response", "expected"),
    [
        ({"modes": ["single", "stream"], "rate": 0}, "response.rate: must be > 0, got 0"),
        ({"modes": ["stream"], "rate": -0.5}, "response.rate: must be > 0, got -0.5"),
        (
            {"modes": ["burst"]},
            "response.modes[0]: must be 'single' or 'stream', got 'burst'",
        ),
        ({"modes": []}, "response.modes: must have at least 1 items, got 0"),
        ({"modes": ["single", "single"]}, "response.modes[1]: 'single' is listed twice"),
        ({"capture_radius": -0.1}, "response.capture_radius: must be > 0, got -0.1"),
        ({"capture_radius": 0}, "response.capture_radius: must be > 0, got 0"),
        ({"modes": ["stream"]}, "response.rate: required when modes contains 'stream'"),
        ({"event": 5}, "response.event: unknown field (did you mean 'events'?)"),
        ({"rate": "0.5"}, "response.rate: must be a number, got '0.5'"),
        ({"dwell": float("nan")}, "response.dwell: must be a finite number, got nan"),
        ({"dwell": -1.0}, "response.dwell: must be >= 0, got -1.0"),
        ({"events": 0}, "response.events: must be >= 1, got 0"),
        ({"events": 2.5}, "response.events: must be an integer, got 2.5"),
        ({"rule": "nearest"}, "response.rule: must be 'owner' or 'fastest', got 'nearest'"),
        (
            {"backend": "ideal"},
            "response.backend: must be 'pybullet' or 'kinematic', got 'ideal'",
        ),
        ({"wall_margin": -0.1}, "response.wall_margin: must be >= 0, got -0.1"),
    ],
)
def test_bad_values_name_the_field(response: dict, expected: str) -> None:
    with pytest.raises(ScenarioError) as info:
        validate_data({"response": response})
    assert expected in info.value.problems, info.value.problems


def test_plan_checks_of_the_response_section() -> None:
    # Faster than the GRITSbot: refused for every run (tests/test_scenarios.py).
    (fast,) = problems_of({"robots": {"speed_scale": 1.52}, "response": {}})
    assert fast.startswith("robots.top_speed: robots [1, 6, 9] would drive at up to 0.228 m/s")
    (margin,) = problems_of({"response": {"wall_margin": 1.0}})
    assert margin.startswith("response.wall_margin: 1 m from the walls")
    rps = {"certificate": "unicycle_with_boundary"}
    (radius,) = problems_of({"barrier": {"safety_radius": 0.05}, "response": rps})
    assert radius.startswith("barrier.safety_radius: must be > barrier.projection_distance")
    # The body-safe certificate (the default) has no radius of its own: nothing to refuse.
    build_plan(validate_data({"barrier": {"safety_radius": 0.05}, "response": {}}))
    # The coverage phase may be ideal outside the arena, the response runs may not.
    big = {"xmin": -2.0, "xmax": 2.0, "ymin": -1.0, "ymax": 1.0}
    base = {"domain": big, "backend": {"kind": "ideal"}}
    build_plan(validate_data(base))
    with pytest.raises(ScenarioError) as info:
        validate_data({**base, "response": {}})
    (domain,) = info.value.problems
    assert domain.startswith("domain: must lie inside the arena")
    assert "for the response runs" in domain


def test_barrier_settings_of_the_response_runs() -> None:
    sc = validate_data({"response": {}})
    # The SI certificate's 0.17 m at the projected points is the unicycle certificate's 0.12.
    assert response_safety_radius(sc) == 0.12
    sc = validate_data({"barrier": {"safety_radius": 0.2, "projection_distance": 0.04}})
    assert response_safety_radius(sc) == 0.16


def test_the_response_certificate_and_its_gain() -> None:
    # Default body-safe with its own gain; the SI barrier's gain 100 is rps' unicycle one's.
    sc = validate_data({"response": {}, "barrier": {"gain": 50.0, "liveness": False}})
    assert response_barrier(sc) == ResponseBarrier(
        "body_safe", 5.0, {"recovery_speed": 0.05, "safety_margin": 0.005, "liveness": False}
    )
    sc = validate_data(
        {"response": {"certificate": "unicycle_with_boundary"}, "barrier": {"gain": 50.0}}
    )
    assert response_barrier(sc) == ResponseBarrier("unicycle_with_boundary", 50.0, None)
    sc = validate_data({"response": {}, "barrier": {"kind": "body_safe", "gain": 8.0}})
    assert response_barrier(sc).gain == 8.0
    sc = validate_data(
        {"response": {"certificate": "unicycle_with_boundary"}, "barrier": {"kind": "body_safe"}}
    )
    assert response_barrier(sc).gain == 100.0
    (bad,) = problems_of({"response": {"certificate": "cbf"}})
    assert bad.startswith("response.certificate: ") and "'body_safe'" in bad


# -- the events -------------------------------------------------------------------------------


def test_events_keep_the_wall_margin_and_are_seeded() -> None:
    data = tiny(
        density={"kind": "uniform"},
        response={**RESPONSE, "events": 400, "stream_events": 300, "wall_margin": 0.3},
    )
    plan = build_plan(validate_data(data))
    a, b = draw_response_events(plan), draw_response_events(plan)
    assert list(a) == ["single", "stream"]
    assert a["single"].events.shape == (400, 2) and a["single"].arrival_times is None
    assert a["stream"].events.shape == (300, 2) and a["stream"].arrival_times.shape == (300,)
    walls = (-1.6, 1.6, -1.0, 1.0)
    for mode in a:
        d = wall_distance(a[mode].events, walls)
        assert d.min() >= 0.3
        assert d.min() < 0.32  # uniform: the margin is reached, not far more
        np.testing.assert_array_equal(a[mode].events, b[mode].events)
    np.testing.assert_array_equal(a["stream"].arrival_times, b["stream"].arrival_times)
    # The documented generator: default_rng([seed, 2]).spawn(2), one child per mode.
    single, stream = np.random.default_rng([0, 2]).spawn(2)
    region = response_region(plan.scenario)
    assert region is not None and region.as_tuple() == pytest.approx((-1.3, 1.3, -0.7, 0.7))
    density = plan.settings.density
    np.testing.assert_array_equal(a["single"].events, sample_targets(density, 400, region, single))
    np.testing.assert_array_equal(a["stream"].events, sample_targets(density, 300, region, stream))
    np.testing.assert_array_equal(a["stream"].arrival_times, poisson_arrivals(1.0, 300, stream))
    # Another seed, other events; dropping the stream leaves the single events as they are.
    other = draw_response_events(build_plan(validate_data({**data, "seed": 1})))
    assert not np.array_equal(other["single"].events, a["single"].events)
    own = {**data["response"], "seed": 7}
    seeded = draw_response_events(build_plan(validate_data({**data, "response": own})))
    assert not np.array_equal(seeded["single"].events, a["single"].events)
    only = {**data["response"], "modes": ["single"]}
    alone = draw_response_events(build_plan(validate_data({**data, "response": only})))
    assert list(alone) == ["single"]
    np.testing.assert_array_equal(alone["single"].events, a["single"].events)


def test_events_keep_off_a_barrier_boundary_inside_the_domain() -> None:
    data = tiny(
        density={"kind": "uniform"},
        barrier={"boundary": {"xmin": -1.0, "xmax": 1.6, "ymin": -1.0, "ymax": 0.5}},
        response={**RESPONSE, "events": 300, "wall_margin": 0.2},
    )
    plan = build_plan(validate_data(data))
    q = draw_response_events(plan)["single"].events
    assert wall_distance(q, (-1.0, 1.6, -1.0, 0.5)).min() >= 0.2
    assert q[:, 0].min() < -0.7 and q[:, 1].max() > 0.2


# -- a run ------------------------------------------------------------------------------------


def _fake_renderer(calls: list[str], name: str):
    def render(path, *args, **kwargs):
        calls.append(name)
        Path(path).write_bytes(b"fake")
        if name == "write_camera_video":
            from robotarium_experiments.video import CameraVideo

            return CameraVideo(7, "tiny")
        return 7

    return render


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory: pytest.TempPathFactory):
    """The tiny scenario with figures and video; only the response figure and video are
    really rendered (the coverage ones are faked: other tests cover them)."""
    import robotarium_experiments.figures as figures
    import robotarium_experiments.video as video

    plan = build_plan(validate_data(tiny(outputs={**TINY["outputs"], "figures": True})))
    d = tmp_path_factory.mktemp("tiny")
    stderr = io.StringIO()
    calls: list[str] = []
    with pytest.MonkeyPatch.context() as mp:
        for name in (
            "figure_partition",
            "figure_two_robots",
            "figure_formations",
            "figure_costs",
            "figure_target_sets",
            "figure_time_distributions",
        ):
            mp.setattr(figures, name, _fake_renderer(calls, name))
        for name in ("write_topdown_video", "write_camera_video", "write_compare_video"):
            mp.setattr(video, name, _fake_renderer(calls, name))
        report = execute(plan, d, video=True, progress=Progress(stderr))
    return plan, d, report, stderr.getvalue()


def test_run_writes_conforming_response_results(tiny_run) -> None:
    _, d, report, _ = tiny_run
    assert report.status == "complete" and report.exit_code == 0, report.results["notes"]
    data = json.loads((d / "results.json").read_text())
    assert check_results(data) == []
    top = data["response"]
    assert top["modes"] == ["single", "stream"] and top["file"] == "response.npz"
    # The default certificate of the response runs: body-safe, its own gain (the scenario's
    # barrier is the SI one, gain 100).
    assert top["barrier"] == {
        "kind": "body_safe",
        "gain": 5.0,
        "projection_distance": 0.05,
        "recovery_speed": 0.05,
        "safety_margin": 0.005,
        "liveness": True,
    }
    assert top["walls"] == [-1.6, 1.6, -1.0, 1.0]
    assert top["region"] == pytest.approx([-1.5, 1.5, -0.9, 0.9])
    assert data["files"]["response"] == "response.npz"
    assert "response.csv" in data["files"]["tables"]
    for name in POLICY_NAMES:
        runs = data["policies"][name]["response"]
        assert list(runs) == ["single", "stream"]
        for mode, count in (("single", 3), ("stream", 4)):
            e = runs[mode]
            assert e["events"] == count and e["captured"] + e["abandoned"] == count
            assert e["completed"] and e["unserved"] == 0
            assert e["safety"]["collisions"] == 0 and e["safety"]["boundary_violations"] == 0
            assert e["measured"]["count"] == e["captured"]
            assert e["measured"]["median"] <= e["measured"]["p95"]
        # One at a time from home: no waiting, no hand-over, the station is where it starts.
        single = runs["single"]
        assert single["waiting"]["max"] == 0.0 and single["served_by_non_owner"] == 0
        assert single["total"]["mean"] == pytest.approx(single["measured"]["mean"], abs=1e-12)
    prov = json.loads((d / "provenance.json").read_text())
    assert {f"response:{n}:{m}" for n in POLICY_NAMES for m in ("single", "stream")} <= set(
        prov["phases_s"]
    )


def test_numbers_equal_a_direct_run_on_the_same_stations_and_events(tiny_run) -> None:
    _, d, _, _ = tiny_run
    data = json.loads((d / "results.json").read_text())
    z = np.load(d / "response.npz")
    speeds = np.array(data["robots"]["speeds"])
    entry = data["policies"]["temporal"]
    stations = np.array(entry["final_poses"]).T
    for mode, arrivals in (("single", None), ("stream", z["stream_arrivals"])):
        direct = run_response(
            stations,
            speeds,
            z[f"{mode}_events"],
            arrivals,
            kind="mw",
            weights=speeds,
            rule="owner",
            capture_radius=0.05,
            dwell=0.3,
            backend="kinematic",
            barrier_gain=5.0,
            safety_radius=0.12,
            projection_distance=0.05,
            boundary_points=(-1.6, 1.6, -1.0, 1.0),
            max_time=entry["response"][mode]["max_time_s"],
            barrier_kind="body_safe",
        )
        got = entry["response"][mode]
        assert got["measured"]["mean"] == float(np.nanmean(direct.measured))
        assert got["predicted"]["mean"] == float(np.nanmean(direct.predicted))
        assert got["ratio"]["median"] == float(np.nanmedian(direct.ratios))
        assert got["served_by_non_owner"] == int(direct.handed_over.sum())
        assert got["steps"] == direct.steps
        np.testing.assert_array_equal(z[f"temporal_{mode}_capture_times"], direct.capture_times)
        np.testing.assert_array_equal(z[f"temporal_{mode}_responders"], direct.responders)
        np.testing.assert_array_equal(z[f"temporal_{mode}_stations"], stations)


def test_every_policy_serves_the_same_events(tiny_run) -> None:
    _, d, _, _ = tiny_run
    data = json.loads((d / "results.json").read_text())
    z = np.load(d / "response.npz")
    speeds = np.array(data["robots"]["speeds"])
    assert z["policies"].tolist() == list(POLICY_NAMES)
    assert z["modes"].tolist() == ["single", "stream"]
    for mode in ("single", "stream"):
        q = z[f"{mode}_events"]
        walls = wall_distance(q, (-1.6, 1.6, -1.0, 1.0))
        assert walls.min() >= 0.1
        for name in POLICY_NAMES:
            entry = data["policies"][name]
            # The stored owners are those of these very events in the policy's partition.
            weights = None if entry["cell_weights"] is None else np.array(entry["cell_weights"])
            a, b = score_coefficients(entry["kind"], speeds.size, weights)
            owners = owners_of_points(q, np.array(entry["final_poses"])[:, :2], a, b)
            np.testing.assert_array_equal(z[f"{name}_{mode}_owners"], owners)
            np.testing.assert_allclose(z[f"{name}_{mode}_wall_distance"], walls, rtol=1e-15)
    for name in POLICY_NAMES:
        np.testing.assert_array_equal(z[f"{name}_stream_arrival_times"], z["stream_arrivals"])


def test_response_npz_shapes(tiny_run) -> None:
    _, d, _, _ = tiny_run
    data = json.loads((d / "results.json").read_text())
    z = np.load(d / "response.npz")
    assert z["single_events"].shape == (3, 2) and z["stream_events"].shape == (4, 2)
    assert z["stream_arrivals"].shape == (4,) and "single_arrivals" not in z.files
    for name in POLICY_NAMES:
        for mode, m in (("single", 3), ("stream", 4)):
            key = f"{name}_{mode}"
            steps = int(z[f"{key}_steps"])
            assert steps == data["policies"][name]["response"][mode]["steps"]
            assert z[f"{key}_poses"].shape == (steps + 1, 3, 4)
            assert z[f"{key}_poses"].dtype == np.float32
            assert z[f"{key}_measured"].shape == (m,) and z[f"{key}_stations"].shape == (3, 4)
            assert z[f"{key}_handed_over"].dtype == bool and bool(z[f"{key}_completed"])
            # A capture is the responder's centre within the capture radius at that step.
            for j in range(m):
                k = round(float(z[f"{key}_capture_times"][j]) / float(z[f"{key}_dt"]))
                i = int(z[f"{key}_responders"][j])
                x = z[f"{key}_poses"][k, :2, i]
                assert math.dist(x, z[f"{mode}_events"][j]) <= 0.05 + 1e-6


def test_tables_and_csv_show_the_response_numbers(tiny_run) -> None:
    _, d, _, _ = tiny_run
    data = json.loads((d / "results.json").read_text())
    md = (d / "tables.md").read_text()
    assert "## Response (measured on the testbed)" in md
    assert "drives at its v_i through the body-safe unicycle certificate, dwells 0.3 s" in md
    assert md.index("## Table II analogue") < md.index("## Response") < md.index("## Fastest")
    for name, title in (("lloyd", "Lloyd"), ("temporal", "Temporal"), ("power", "Power")):
        e = data["policies"][name]["response"]["single"]
        row = (
            f"| {title} | single | {e['predicted']['mean']:.4f} | {e['measured']['mean']:.4f} "
            f"| {e['ratio']['median']:.3f} | {e['measured']['p95']:.4f} |"
        )
        assert row in md
    # The ratios compare the events every controller captured.
    pair = data["response"]["paired"]["stream"]
    z = np.load(d / "response.npz")
    common = np.all([np.isfinite(z[f"{n}_stream_capture_times"]) for n in POLICY_NAMES], axis=0)
    assert pair["events"] == common.sum() and pair["of"] == 4
    means = {n: z[f"{n}_stream_measured"][common].mean() for n in POLICY_NAMES}
    assert pair["measured_mean"] == pytest.approx(means, rel=1e-12)
    ratio = means["lloyd"] / means["temporal"]
    assert f"| stream ({pair['events']} of 4) | measured | {ratio:.3f} |" in md
    lines = (d / "response.csv").read_text().splitlines()
    assert lines[0].startswith("policy,mode,events,predicted_mean,")
    assert len(lines) == 1 + 6
    cells = dict(zip(lines[0].split(","), lines[3].split(","), strict=True))  # temporal single
    assert (cells["policy"], cells["mode"]) == ("temporal", "single")
    single = data["policies"]["temporal"]["response"]["single"]
    assert float(cells["measured_mean"]) == pytest.approx(single["measured"]["mean"], abs=1e-6)
    assert int(cells["served_by_non_owner"]) == single["served_by_non_owner"]


def test_progress_lines(tiny_run) -> None:
    _, _, _, err = tiny_run
    for name in POLICY_NAMES:
        assert f"response {name} single: 0/3 events" in err
        assert f"response {name} stream: 4/4 captured, 0 abandoned" in err
    assert "measured mean" in err and "ratio median" in err


def test_response_figures_and_video(tiny_run) -> None:
    _, d, report, _ = tiny_run
    data = report.results
    assert "figures/response_single.png" in data["figures"]
    assert "figures/response_stream.png" in data["figures"]
    for rel in ("figures/response_single.png", "figures/response_stream.png"):
        assert (d / rel).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    (item,) = [v for v in data["videos"] if v["view"] == "response"]
    assert item["file"] == "video_response_temporal.mp4" and item["policy"] == "temporal"
    assert item["frames"] > 0 and (d / item["file"]).stat().st_size > 0
    # One frame per control step of the window (outputs.video_every is for the coverage runs).
    t0, t1 = item["window"]
    assert abs(item["frames"] - (t1 - t0) / 0.033) <= 2
    # The window is the typical single event's: release - 0.5 s to back at the station.
    entry = data["policies"]["temporal"]["response"]["single"]
    z = np.load(d / "response.npz")
    ratios = z["temporal_single_measured"] / z["temporal_single_predicted"]
    j = int(np.argmin(np.abs(ratios - np.median(ratios))))
    assert item["event"] == j
    t0, t1 = item["window"]
    assert t0 == pytest.approx(max(0.0, z["temporal_single_arrival_times"][j] - 0.5))
    assert t1 >= z["temporal_single_capture_times"][j] + 0.3
    assert t1 <= entry["simulated_time_s"] + 1e-9


def test_video_window_ends_with_the_responder_home() -> None:
    stations = np.array([[-0.6, 0.6], [0.0, 0.0], [0.0, math.pi]])
    events = np.array([[-0.6, 0.5], [0.6, 0.5], [-0.2, -0.4]])
    r = run_response(stations, [0.2, 0.1], events, backend="kinematic", dwell=0.3)
    j, (t0, t1) = response_video_window(r, 0.3)
    ratios = r.ratios
    assert abs(ratios[j] - np.median(ratios)) == np.min(np.abs(ratios - np.median(ratios)))
    assert t0 == pytest.approx(max(0.0, r.arrival_times[j] - 0.5))
    k = round(t1 / r.dt)
    i = r.responders[j]
    assert math.dist(r.poses[k, :2, i], stations[:2, i]) <= 0.02
    assert math.dist(r.poses[k - 1, :2, i], stations[:2, i]) > 0.02  # the first step home
    assert t1 > r.capture_times[j] + 0.3
    if j + 1 < events.shape[0]:  # single mode: the next event waits for everyone home
        assert t1 <= r.arrival_times[j + 1] + 1e-9


# -- without a response section, interrupts, the checker --------------------------------------


def test_no_response_section_no_response_phase(tmp_path: Path) -> None:
    data = {k: v for k, v in TINY.items() if k != "response"}
    data["stop"] = {"max_steps": 5}
    report = execute(build_plan(validate_data(data)), tmp_path)
    results = json.loads((tmp_path / "results.json").read_text())
    assert check_results(results) == []
    assert results["response"] is None and results["files"]["response"] is None
    assert results["files"]["tables"] == ["tables.md", "table1.csv", "table2.csv"]
    assert all("response" not in e for e in results["policies"].values())
    assert not (tmp_path / "response.npz").exists() and not (tmp_path / "response.csv").exists()
    assert "## Response" not in (tmp_path / "tables.md").read_text()
    prov = json.loads((tmp_path / "provenance.json").read_text())
    assert not any(p.startswith("response") for p in prov["phases_s"])
    assert report.status == "complete"
    # Schema version 2 writes the key; a version-1 file of before the response runs (no
    # top-level key) still conforms.
    del results["response"]
    assert check_results(results) == ["response: missing"]
    assert check_results({**results, "schema_version": 1}) == []


def test_interrupt_in_the_response_phase_keeps_what_finished(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    real = runner.respond
    calls: list[tuple[str, str]] = []

    def stop_at_power(plan, outcome, events, on_event=None):
        name = outcome.run.policy
        calls.append((name, events.mode))
        if name == "power":
            raise KeyboardInterrupt
        return real(plan, outcome, events, on_event)

    monkeypatch.setattr(runner, "respond", stop_at_power)
    data = tiny(response={**RESPONSE, "events": 1})
    report = execute(build_plan(validate_data(data)), tmp_path)
    assert report.exit_code == 130
    # Mode by mode: every policy's single run comes before any stream run.
    assert calls == [("lloyd", "single"), ("temporal", "single"), ("power", "single")]
    results = json.loads((tmp_path / "results.json").read_text())
    assert results["status"] == "interrupted" and results["stopped_during"] == "response"
    assert check_results(results) == []
    assert list(results["policies"]) == list(POLICY_NAMES)  # coverage results kept
    assert set(results["policies"]["power"]["targets"]) == {"200"}
    assert list(results["policies"]["lloyd"]["response"]) == ["single"]
    assert results["policies"]["power"]["response"] == {}
    z = np.load(tmp_path / "response.npz")
    assert z["policies"].tolist() == ["lloyd", "temporal"]
    assert "temporal_single_measured" in z.files and "power_single_measured" not in z.files
    csv = (tmp_path / "response.csv").read_text().splitlines()
    assert [line.split(",")[:2] for line in csv[1:]] == [
        ["lloyd", "single"],
        ["temporal", "single"],
    ]


def test_check_results_finds_response_problems(tiny_run) -> None:
    _, d, _, _ = tiny_run
    good = json.loads((d / "results.json").read_text())
    bad = json.loads(json.dumps(good))
    del bad["policies"]["lloyd"]["response"]["single"]["measured"]["mean"]
    bad["policies"]["lloyd"]["response"]["stream"]["captured"] = 0.5
    bad["policies"]["power"]["response"]["single"]["safety"] = None
    bad["response"]["barrier"]["kind"] = "cbf"
    assert check_results(bad) == [
        "response.barrier: Input tag 'cbf' found using 'kind' does not match any of the "
        "expected tags: 'unicycle_with_boundary', 'body_safe'",
        "policies.lloyd.response.single.measured.mean: missing",
        "policies.lloyd.response.stream.captured: Input should be a valid integer",
        "policies.power.response.single.safety: Input should be a valid dictionary or "
        "instance of Safety",
    ]
    bad = json.loads(json.dumps(good))
    bad["policies"]["lloyd"]["response"]["stream"]["captured"] += 1
    del bad["policies"]["temporal"]["response"]["stream"]
    bad["policies"]["power"]["response"]["single"]["ratio"]["median"] = None
    assert check_results(bad) == [
        "policies.lloyd.response.stream: needs captured + abandoned + unserved == events",
        "policies.temporal.response: missing modes ['stream']",
        "policies.power.response.single.ratio.median: null only when count is 0",
    ]
    other = json.loads(json.dumps(good))
    other["response"] = None
    assert check_results(other)[0] == (
        "policies.lloyd.response: present but the top-level response is null"
    )
    other = json.loads(json.dumps(good))
    other["response"]["modes"] = ["burst"]
    assert check_results(other) == ["response.modes[0]: Input should be 'single' or 'stream'"]
