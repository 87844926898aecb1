"""The response histogram figure and the response video: the numbers they write, the frames
they show, where the highlighted event is drawn, and the arguments they refuse."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from matplotlib.collections import PathCollection
from matplotlib.colors import to_rgb

from coverage_policies.domain import Domain
from coverage_policies.response import ResponseResult, run_response
from robotarium_experiments import video
from robotarium_experiments.figures import (
    FIGURE_SIZE,
    draw_response,
    figure_response,
    new_figure,
    policy_color,
)
from robotarium_experiments.video import (
    HIGHLIGHT_COLOR,
    HIGHLIGHT_LEAD,
    HIGHLIGHT_TAIL,
    TOPDOWN_SIZE,
    ResponseFrames,
    capture_radius_of,
    event_steps,
    response_steps,
    write_response_video,
)

STATIONS = np.array([[-1.0, 1.0, -1.0, 1.0], [-0.5, -0.5, 0.5, 0.5], [0.0, 2.0, -1.0, 3.0]])
SPEEDS = np.array([0.1, 0.2, 0.15, 0.2])
# Event 3 lies 0.02 m from the left wall: the walls' barrier keeps it out of reach.
EVENTS = np.array([[0.0, 0.0], [-0.6, 0.2], [0.7, -0.3], [-1.58, 0.0], [0.3, 0.5], [-0.4, -0.6]])
ARRIVALS = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0]
WALL_EVENT = 3
HIGHLIGHT = 0  # at the centre, 1.1 m from its responder when it appears
GOLD = np.array(to_rgb(HIGHLIGHT_COLOR)) * 255


def png_size(path: Path) -> tuple[int, int]:
    data = path.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and data[12:16] == b"IHDR"
    return int.from_bytes(data[16:20], "big"), int.from_bytes(data[20:24], "big")


@pytest.fixture(scope="module")
def responses() -> dict[str, ResponseResult]:
    """Kinematic runs of 4 robots and 6 events, one out of reach by the wall, per partition."""
    return {
        name: run_response(
            STATIONS,
            SPEEDS,
            EVENTS,
            ARRIVALS,
            kind=kind,
            backend="kinematic",
            dwell=0.3,
            give_up=(1.0, 2.0),
        )
        for name, kind in (("lloyd", "voronoi"), ("temporal", "mw"))
    }


@pytest.fixture(scope="module")
def result(responses: dict[str, ResponseResult]) -> ResponseResult:
    r = responses["temporal"]
    assert r.completed and r.abandoned[WALL_EVENT] and r.captured.sum() == 5
    return r


def gold_near(image: np.ndarray, u: float, v: float, radius: int = 4, atol: float = 40) -> bool:
    """Whether a pixel within ``radius`` of display point (u, v) (origin bottom left) is gold."""
    height = image.shape[0]
    col, row = round(u - 0.5), round(height - v - 0.5)
    patch = image[row - radius : row + radius + 1, col - radius : col + radius + 1, :3]
    return bool(np.any(np.all(np.abs(patch.astype(float) - GOLD) <= atol, axis=-1)))


# -- figure ---------------------------------------------------------------------------------


def test_response_figure_is_png_of_fixed_size_with_content(
    tmp_path: Path, responses: dict[str, ResponseResult]
) -> None:
    out = figure_response(tmp_path / "response.png", responses, title="two policies")
    assert out == tmp_path / "response.png"
    assert png_size(out) == FIGURE_SIZE
    assert list(tmp_path.iterdir()) == [out]
    image = imageio.imread(out)[..., :3].astype(float)
    # The same drawing on a new figure has the saved one's layout: where the panels are.
    fig = new_figure()
    drawing = draw_response(fig, responses, title="two policies")
    fig.canvas.draw()
    assert fig.get_suptitle() == "two policies"
    hist_axes, scatter = drawing.histogram_axes, drawing.scatter_axes
    height = image.shape[0]

    def colour_pixels(ax, color: str) -> int:
        box = ax.get_window_extent()
        rows = slice(round(height - box.y1), round(height - box.y0))
        cols = slice(round(box.x0), round(box.x1))
        area = image[rows, cols]
        # Bars at alpha 0.55 over white, markers opaque: within reach of either blend.
        target = np.array(to_rgb(color)) * 255
        blended = 0.55 * target + 0.45 * 255
        near = [np.all(np.abs(area - c) <= 12, axis=-1) for c in (target, blended)]
        return int(np.sum(near[0] | near[1]))

    for k, (ax, name) in enumerate(zip(hist_axes, responses, strict=True)):
        assert colour_pixels(ax, policy_color(name, k)) > 2000  # the bars
        assert colour_pixels(scatter, policy_color(name, k)) > 25  # five markers


def test_medians_written_are_the_nanmedians(responses: dict[str, ResponseResult]) -> None:
    drawing = draw_response(new_figure(), responses)
    assert list(drawing.medians) == list(responses)
    for ax, (name, r) in zip(drawing.histogram_axes, responses.items(), strict=True):
        median = float(np.nanmedian(r.ratios))
        assert drawing.medians[name] == pytest.approx(median, rel=1e-12)
        texts = " ".join(t.get_text() for t in ax.texts)
        assert f"median {median:.3f}" in texts
        assert "1 abandoned" in texts and "5 ratios of 6 events" in texts
        dashed = [line for line in ax.lines if line.get_linestyle() == "--"]
        assert len(dashed) == 1 and dashed[0].get_xdata()[0] == pytest.approx(median)
        assert any(line.get_xdata()[0] == 1.0 for line in ax.lines)  # ratio 1
        assert drawing.counts[name] == {
            "events": 6, "captured": 5, "ratios": 5, "abandoned": 1, "unserved": 0,
        }  # fmt: skip
        finite = r.ratios[np.isfinite(r.ratios)]
        inside = (finite >= drawing.bins[0]) & (finite <= drawing.bins[-1])
        assert drawing.clipped[name] == int(np.sum(~inside))
    assert drawing.bins[0] < 1.0 < drawing.bins[-1]


def test_abandoned_events_are_crosses_on_the_top_edge(
    responses: dict[str, ResponseResult],
) -> None:
    drawing = draw_response(new_figure(), responses)
    ax = drawing.scatter_axes
    top = ax.get_ylim()[1]
    crosses = [c for c in ax.collections if isinstance(c, PathCollection) and not c.get_clip_on()]
    assert len(crosses) == len(responses)
    for c, r in zip(crosses, responses.values(), strict=True):
        np.testing.assert_allclose(c.get_offsets(), [[r.predicted[WALL_EVENT], top]])
    labels = ax.get_legend_handles_labels()[1]
    assert "temporal (MW Voronoi): 5 reached, 1 abandoned" in labels
    # y = x spans the axes; every reached event lies inside them.
    for r in responses.values():
        assert np.all(r.measured[r.captured] <= top)


def test_figure_refuses_bad_responses(tmp_path: Path, responses: dict[str, ResponseResult]) -> None:
    with pytest.raises(ValueError, match="responses must map at least one policy"):
        figure_response(tmp_path / "x.png", {})
    short = dataclasses.replace(responses["lloyd"], events=EVENTS[:-1])
    with pytest.raises(ValueError, match=r"responses must all serve the same events: 'b' has 5"):
        figure_response(tmp_path / "x.png", {"a": responses["temporal"], "b": short})
    with pytest.raises(TypeError, match=r"responses\['a'\] must be a ResponseResult"):
        figure_response(tmp_path / "x.png", {"a": EVENTS})  # type: ignore[dict-item]
    assert not list(tmp_path.iterdir())


# -- video ----------------------------------------------------------------------------------


def test_capture_radius_and_event_steps(result: ResponseResult) -> None:
    assert capture_radius_of(result) == pytest.approx(0.05, abs=1e-12)
    wide = run_response(
        np.array([[-0.5], [0.0], [0.0]]), [0.2], [[0.3, 0.0]], backend="kinematic",
        capture_radius=0.08, dwell=0.0,
    )  # fmt: skip
    assert capture_radius_of(wide) == pytest.approx(0.08, abs=1e-12)
    s = event_steps(result)
    np.testing.assert_array_equal(s["capture"][result.captured], s["trip_end"][result.captured])
    np.testing.assert_allclose(s["capture"][result.captured] * result.dt,
                               result.capture_times[result.captured], atol=1e-9)  # fmt: skip
    assert np.all(s["release"] * result.dt >= np.asarray(ARRIVALS) - 1e-9)
    assert np.all((s["release"] - 1) * result.dt < np.asarray(ARRIVALS))
    # The abandoned trip ends when its robot gave up, before going home.
    j = WALL_EVENT
    end = int(s["trip_end"][j])
    assert s["dispatch"][j] < end <= result.steps and s["capture"][j] == result.steps + 1
    assert end * result.dt == pytest.approx(result.abandon_times[j], abs=1e-9)


def test_frames_show_events_appear_travel_and_go(result: ResponseResult) -> None:
    frames = ResponseFrames(result, Domain(), highlight=HIGHLIGHT)
    s = frames.steps
    j = HIGHLIGHT
    u, v = frames.axes.transData.transform(EVENTS[j])
    responder = result.responders[j]
    release, capture = int(s["release"][j]), int(s["capture"][j])
    # Appears at its release: gold there, the robot far away.
    image = frames.frame(release)
    assert image.shape == (TOPDOWN_SIZE[1], TOPDOWN_SIZE[0], 3)
    assert math.dist(result.poses[release, :2, responder], EVENTS[j]) > 0.5
    assert gold_near(image, u, v, atol=2)
    assert frames.states(release)["travelling"][j]
    # Once reached and the robot has left, the star is gone; the caption gives both times.
    far = capture + int(np.argmax(
        np.hypot(*(result.poses[capture:, :2, responder] - EVENTS[j]).T) > 0.15
    ))  # fmt: skip
    assert far > capture
    image = frames.frame(far)
    assert not gold_near(image, u, v, radius=8, atol=60)
    assert frames.states(far)["reached"][j]
    caption = frames.caption(far)
    expected = f"predicted d/v = {result.predicted[j]:.2f} s, measured {result.measured[j]:.2f} s"
    assert expected in caption and caption == frames._caption.get_text()
    assert "measured" not in frames.caption(capture - 1)
    # The abandoned event turns into a cross at the end of its trip.
    w = WALL_EVENT
    end = int(s["trip_end"][w])
    assert frames.states(end - 1)["travelling"][w] and frames.states(end)["abandoned"][w]
    frames.frame(end)
    np.testing.assert_allclose(frames._abandoned.get_offsets(), EVENTS[[w]])
    assert "1 of 6 reached" in frames.clock(int(s["capture"][1]))


def test_video_frames_match_window_every_and_dt(tmp_path: Path, result: ResponseResult) -> None:
    out = tmp_path / "response.mp4"
    window, every = (0.5, 3.2), 3
    n = write_response_video(out, result, (-1.6, 1.6, -1.0, 1.0), window=window,
                             highlight=HIGHLIGHT, every=every, fps=20)  # fmt: skip
    k0, k1 = math.ceil(0.5 / result.dt), math.floor(3.2 / result.dt)
    assert n == len(range(k0, k1 + 1, every)) == 27
    decoded = imageio.mimread(out, format="FFMPEG", memtest=False)
    assert len(decoded) == n
    assert decoded[0].shape == (TOPDOWN_SIZE[1], TOPDOWN_SIZE[0], 3)
    assert list(tmp_path.iterdir()) == [out]
    # The highlighted event, released at 0 s, is gold where it lies (after the encoder too).
    frames = ResponseFrames(result, Domain(), highlight=HIGHLIGHT)
    u, v = frames.axes.transData.transform(EVENTS[HIGHLIGHT])
    assert gold_near(decoded[0], u, v)
    assert gold_near(decoded[-1], u, v)


def test_default_window(monkeypatch: pytest.MonkeyPatch, result: ResponseResult) -> None:
    last = result.steps
    assert response_steps(result) == range(0, last + 1, 2)
    assert response_steps(result, every=5) == range(0, last + 1, 5)
    monkeypatch.setattr(video.response, "RESPONSE_MAX_FRAMES", 50)
    assert response_steps(result, every=2) == range(0, 100, 2)  # the first 50 frames
    j = 1  # appears at 1 s, reached at about 4 s
    s = event_steps(result)
    steps = response_steps(result, highlight=j, every=2)
    start = math.ceil((ARRIVALS[j] - HIGHLIGHT_LEAD) / result.dt - 1e-9)
    stop = int(s["capture"][j]) + math.ceil(HIGHLIGHT_TAIL / result.dt)
    assert steps == range(max(0, start), stop + 1, 2)
    assert response_steps(result, (1.0, 1e9), every=1) == range(
        math.ceil(1.0 / result.dt - 1e-9), last + 1
    )


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"window": (2.0, 2.0)}, ValueError, r"window must have 0 <= t0 < t1"),
        ({"window": (3.0, 1.0)}, ValueError, r"window must have 0 <= t0 < t1"),
        ({"window": (-1.0, 1.0)}, ValueError, r"window must have 0 <= t0 < t1"),
        ({"window": (0.0, 1.0, 2.0)}, ValueError, r"window must be \(t0, t1\)"),
        ({"window": (0.0, math.nan)}, ValueError, r"window must be \(t0, t1\)"),
        ({"window": (1e4, 2e4)}, ValueError, r"window starts at 10000.0 s, after the run"),
        ({"window": (0.01, 0.02)}, ValueError, r"window .* holds no logged pose"),
        ({"highlight": 6}, ValueError, r"highlight must be None or an event index in \[0, 6\)"),
        ({"highlight": -1}, ValueError, r"highlight must be None or an event index"),
        ({"highlight": True}, ValueError, r"highlight must be None or an event index"),
        ({"every": 0}, ValueError, r"every must be positive; got 0"),
        ({"every": True}, TypeError, r"every must be an integer; got True"),
        ({"fps": 0}, ValueError, r"fps must be finite and positive; got 0"),
    ],
)
def test_video_refuses_bad_arguments(
    tmp_path: Path, result: ResponseResult, kwargs: dict, error: type, message: str
) -> None:
    with pytest.raises(error, match=message):
        write_response_video(tmp_path / "x.mp4", result, (-1.6, 1.6, -1.0, 1.0), **kwargs)
    assert not list(tmp_path.iterdir())


def test_video_refuses_what_is_not_a_response(tmp_path: Path) -> None:
    with pytest.raises(TypeError, match="result must be a ResponseResult"):
        write_response_video(tmp_path / "x.mp4", EVENTS, (-1.6, 1.6, -1.0, 1.0))  # type: ignore[arg-type]
