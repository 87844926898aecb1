"""Offline videos: playable MP4s with the expected frames, robots where the poses say."""

from __future__ import annotations

import warnings
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pybullet
import pytest

from coverage_policies.densities import paper_density
from coverage_policies.domain import Domain
from coverage_policies.policies import paper_setting
from coverage_policies.runs import initial_poses
from robotarium_experiments import video
from robotarium_experiments.figures import CELL_ALPHA, robot_colors
from robotarium_experiments.video import (
    CameraScene,
    TopDownFrames,
    base_placement,
    egl_status,
    grid_outline_segments,
    headings_from_motion,
    trail_polylines,
    write_camera_video,
    write_topdown_video,
)
from robotarium_sim.backends.pybullet_backend import REST_PENETRATION, PyBulletBackend
from robotarium_sim.constants import WHEEL_RADIUS

# Makes glvnd find no EGL vendor library: the EGL plugin then fails as on a machine without
# Mesa's EGL (it calls exit(1), which the probe's child process absorbs).
NO_EGL = {"__EGL_VENDOR_LIBRARY_FILENAMES": "/nonexistent/egl_vendor.json"}


def read_frames(path: Path) -> list[np.ndarray]:
    reader = imageio.get_reader(path, format="FFMPEG")
    try:
        return [np.asarray(frame) for frame in reader]
    finally:
        reader.close()


@pytest.fixture(scope="module")
def run() -> dict:
    """31 steps of 10 robots moving in straight lines, headings along the motion."""
    start = initial_poses(10, np.random.default_rng(1))[:2].T
    goal = np.clip(start + np.random.default_rng(0).normal(0, 0.3, start.shape), -0.9, 0.9)
    a = np.linspace(0.0, 1.0, 31)[:, None, None]
    positions = start * (1 - a) + goal * a
    d = goal - start
    headings = np.broadcast_to(np.arctan2(d[:, 1], d[:, 0]), (31, 10)).copy()
    return {"positions": positions, "headings": headings, "speeds": paper_setting().speeds}


def test_topdown_video_has_every_frame(tmp_path: Path, run: dict) -> None:
    out = tmp_path / "top.mp4"
    n = write_topdown_video(
        out, run["positions"], run["headings"], run["speeds"], paper_density(), None, kind="mw",
        every=1,
    )  # fmt: skip
    assert n == 31
    frames = read_frames(out)
    assert len(frames) == 31
    assert frames[0].shape == (800, 1280, 3)
    assert list(tmp_path.iterdir()) == [out]


def test_topdown_video_every_and_size(tmp_path: Path, run: dict) -> None:
    out = tmp_path / "top.mp4"
    n = write_topdown_video(
        out, run["positions"], None, run["speeds"], paper_density(), None, kind="voronoi",
        every=4, size=(640, 400), outlines="grid", trail=0,
    )  # fmt: skip
    assert n == len(range(0, 31, 4)) == 8
    frames = read_frames(out)
    assert len(frames) == 8
    assert frames[0].shape == (400, 640, 3)


def test_topdown_frame_shows_robots_where_they_are(run: dict) -> None:
    # Robots 0.6 m apart, so no robot's number or arrow covers another's body.
    x, y = np.meshgrid(np.linspace(-1.2, 1.2, 5), [-0.45, 0.45])
    grid = np.column_stack([x.ravel(), y.ravel()])
    p = np.stack([grid, grid + np.array([0.05, 0.02])])
    h = np.stack([np.linspace(-3, 3, 10)] * 2)
    frames = TopDownFrames(
        p, h, run["speeds"], paper_density(), Domain(), kind="mw", weights=run["speeds"],
        trail_steps=30, dt=0.033, size=(1280, 800), resolution=(100, 160), exact=True,
    )  # fmt: skip
    image = frames.frame(1)
    assert image.shape == (800, 1280, 3)
    assert image.dtype == np.uint8
    colors = np.round(robot_colors(10)[:, :3] * 255)
    # 3 cm behind each robot's centre (away from its heading arrow): its body colour.
    behind = p[1] - 0.03 * np.column_stack([np.cos(h[1]), np.sin(h[1])])
    u, v = frames.axes.transData.transform(behind).T
    pixels = image[np.round(800 - v - 0.5).astype(int), np.round(u - 0.5).astype(int)]
    np.testing.assert_allclose(pixels, colors, atol=2)


def test_tints_blend_exactly(run: dict) -> None:
    """The integer blend of the cell tints equals the rounded float blend."""
    frames = TopDownFrames(
        run["positions"], None, run["speeds"], paper_density(), Domain(), kind="voronoi",
        weights=None, trail_steps=0, dt=0.033, size=(320, 200), resolution=(20, 32),
        exact=False,
    )  # fmt: skip
    canvas = frames.figure.canvas
    canvas.restore_region(frames._background)
    buffer = np.asarray(canvas.buffer_rgba())
    rows, cols = frames._region
    before = buffer[rows, cols, :3].astype(float)
    labels = frames.labels(0)
    frames._blend_tints(buffer, labels)
    after = buffer[rows, cols, :3].astype(float)
    a = round(CELL_ALPHA * 255) / 255  # the tint's opacity in 8 bits
    tint = np.round(robot_colors(10)[:, :3] * 255)[labels.ravel().take(frames._flat)]
    np.testing.assert_array_equal(after, np.round(before * (1 - a) + tint * a))


def test_grid_outline_segments() -> None:
    labels = np.zeros((4, 6), dtype=np.intp)
    labels[:, 3:] = 1
    segs = grid_outline_segments(labels, Domain(0.0, 6.0, 0.0, 4.0))
    assert segs.shape == (4, 2, 2)
    np.testing.assert_array_equal(segs[:, :, 0], 3.0)  # all on x = 3
    np.testing.assert_array_equal(np.sort(segs[:, 0, 1]), [0, 1, 2, 3])


def test_trail_polylines() -> None:
    p = np.arange(1000 * 2 * 2, dtype=float).reshape(1000, 2, 2)
    trails = trail_polylines(p, 900, 600)
    assert len(trails) == 2
    assert 100 <= trails[0].shape[0] <= video.TRAIL_POINTS + 2
    np.testing.assert_array_equal(trails[1][-1], p[900, 1])
    np.testing.assert_array_equal(trails[0][0], p[300, 0])
    assert trail_polylines(p, 0, 60)[0].shape == (1, 2)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"every": 0}, "every must be positive; got 0"),
        ({"size": (641, 400)}, "size must be even"),
        ({"fps": -1}, "fps must be finite and positive; got -1"),
        ({"kind": "general"}, "kind must be one of"),
        ({"outlines": "smooth"}, "outlines must be"),
    ],
)
def test_topdown_video_errors(tmp_path: Path, run: dict, kwargs: dict, message: str) -> None:
    args = {"kind": "mw", **kwargs}
    with pytest.raises(ValueError, match=message):
        write_topdown_video(
            tmp_path / "x.mp4", run["positions"], run["headings"], run["speeds"],
            paper_density(), None, **args,
        )  # fmt: skip
    assert not list(tmp_path.iterdir())


def test_headings_from_motion() -> None:
    p = np.zeros((5, 3, 2))
    p[:, 0, 0] = np.arange(5)  # robot 1 moves along +x
    p[2:, 1, 1] = [0.0, -1.0, -2.0]  # robot 2 waits two steps, then moves along -y
    # robot 3 never moves
    h = headings_from_motion(p)
    assert h.shape == (5, 3)
    np.testing.assert_allclose(h[:, 0], 0.0)
    np.testing.assert_allclose(h[:, 1], -np.pi / 2)
    np.testing.assert_allclose(h[:, 2], 0.0)
    # +x, a stop (keeps facing +x), +y, a stop (keeps facing +y).
    q = np.array([[0, 0], [1, 0], [1, 0], [1, 1], [1, 1]], dtype=float)[:, None, :]
    np.testing.assert_allclose(
        headings_from_motion(q)[:, 0], [0, 0, np.pi / 2, np.pi / 2, np.pi / 2]
    )
    assert headings_from_motion(p[:1]).shape == (1, 3)


def test_trajectory_shape_errors(tmp_path: Path, run: dict) -> None:
    with pytest.raises(ValueError, match=r"positions must have shape \(T\+1, N, 2\)"):
        write_camera_video(tmp_path / "x.mp4", run["positions"][0], run["headings"], None)
    with pytest.raises(ValueError, match=r"headings must have shape \(31, 10\)"):
        write_camera_video(tmp_path / "x.mp4", run["positions"], run["headings"][:, :3], None)
    with pytest.raises(ValueError, match="renderer must be"):
        write_camera_video(
            tmp_path / "x.mp4", run["positions"], run["headings"], None, renderer="opengl"
        )


def test_base_placement_matches_the_backend() -> None:
    """Reset to a pose, a replayed GRITSbot's base sits where the PyBullet backend puts a robot
    loaded at that pose (its centre of mass, 12 mm below the axle)."""
    poses = np.array([[0.3, -0.7, 1.2], [0.2, 0.4, -0.5], [2.0, -2.5, 3.0]])
    backend = PyBulletBackend(poses)
    try:
        expected = np.array(
            [
                pybullet.getBasePositionAndOrientation(body, physicsClientId=backend._client)[0]
                for body in backend._robots
            ]
        )
    finally:
        backend.close()
    with CameraScene(Domain(), 3, (32, 20), renderer="tiny") as scene:
        scene.place(poses[:2].T, poses[2])
        placed = scene.base_poses()
    np.testing.assert_allclose(placed, expected, atol=1e-9)
    rest = WHEEL_RADIUS - REST_PENETRATION - 0.012
    np.testing.assert_allclose(placed[:, 2], rest, atol=1e-12)
    position, orientation = base_placement((0.0, 0.0, np.pi / 2), (0.01, 0.0, -0.012))
    np.testing.assert_allclose(position, [0.0, 0.01, rest], atol=1e-15)
    np.testing.assert_allclose(orientation, [0, 0, np.sqrt(0.5), np.sqrt(0.5)], atol=1e-12)


def test_camera_video_without_headings(tmp_path: Path, run: dict) -> None:
    out = write_camera_video(
        tmp_path / "cam.mp4", run["positions"][:3], None, None, size=(160, 100), renderer="tiny"
    )
    assert (out.frames, out.renderer, out.gl) == (3, "tiny", None)


def test_camera_video_tiny(tmp_path: Path, run: dict) -> None:
    out = tmp_path / "cam.mp4"
    p, h = run["positions"][:6], run["headings"][:6]
    video_info = write_camera_video(out, p, h, None, size=(320, 200), renderer="tiny", every=1)
    assert (video_info.frames, video_info.renderer) == (6, "tiny")
    frames = read_frames(out)
    assert len(frames) == 6
    assert frames[0].shape == (200, 320, 3)
    # Robots are visible: the frame differs from the empty arena around each robot.
    with CameraScene(Domain(), 10, (320, 200), renderer="tiny") as scene:
        empty = scene.render(np.full((10, 2), 50.0), np.zeros(10))[..., :3].astype(int)
        with_robots = scene.render(p[0], h[0])[..., :3].astype(int)
        pixels = video.project(np.column_stack([p[0], np.full(10, 0.05)]), scene.view,
                               scene.projection, (320, 200))  # fmt: skip
    assert len(np.unique(empty.reshape(-1, 3), axis=0)) > 1
    changed = np.abs(with_robots - empty).max(axis=2) > 30
    for u, v in np.round(pixels).astype(int):
        assert changed[v - 2 : v + 3, u - 2 : u + 3].any()
    # ... and through the encoder: the first frame is far from the empty arena there too.
    decoded = frames[0].astype(int)
    assert (np.abs(decoded - empty).max(axis=2) > 30).sum() > 100


def no_osmesa(monkeypatch: pytest.MonkeyPatch) -> None:
    """As on a machine without libOSMesa: the dynamic linker finds none."""
    monkeypatch.setattr(video.osmesa, "osmesa_library", lambda: None)


def test_egl_missing_falls_back_to_tiny_with_a_warning(
    tmp_path: Path, run: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    for name, value in NO_EGL.items():
        monkeypatch.setenv(name, value)
    ok, reason = egl_status()
    assert not ok
    assert "exit code" in reason
    out = tmp_path / "cam.mp4"
    p, h = run["positions"][:3], run["headings"][:3]
    with pytest.warns(RuntimeWarning, match=r"renderer='egl': EGL is not available \(the EGL"):
        got = write_camera_video(out, p, h, None, size=(160, 100), renderer="egl")
    assert (got.frames, got.renderer, got.gl) == (3, "tiny", None)
    assert len(read_frames(out)) == 3


def test_auto_without_osmesa_or_egl_plugin_falls_back_to_tiny(
    tmp_path: Path, run: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    no_osmesa(monkeypatch)
    monkeypatch.setattr(video.egl, "egl_plugin_path", lambda: None)
    assert egl_status() == (False, "this pybullet has no eglRenderer plugin")
    with pytest.warns(RuntimeWarning) as caught:
        got = write_camera_video(
            tmp_path / "cam.mp4", run["positions"][:2], run["headings"][:2], None,
            size=(160, 100), renderer="auto",
        )  # fmt: skip
    assert (got.frames, got.renderer) == (2, "tiny")
    # One line that says why each was passed over, and what was used.
    assert len(caught) == 1
    message = str(caught[0].message)
    assert "\n" not in message
    assert message == (
        "renderer='auto': OSMesa is not available (libOSMesa was not found; install Mesa's "
        "libOSMesa (Debian/Ubuntu: apt-get install libosmesa6)); EGL is not available (this "
        "pybullet has no eglRenderer plugin); using PyBullet's TinyRenderer"
    )


def test_tiny_renderer_asks_nothing_of_egl_or_osmesa(
    tmp_path: Path, run: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    def fail() -> tuple[bool, str]:
        raise AssertionError("renderer='tiny' must not probe EGL or OSMesa")

    monkeypatch.setattr(video.camera, "egl_status", fail)
    monkeypatch.setattr(video.camera, "osmesa_status", fail)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = write_camera_video(
            tmp_path / "cam.mp4", run["positions"][:2], run["headings"][:2], None,
            size=(160, 100), renderer="tiny", numbers=False,
        )  # fmt: skip
    assert (got.frames, got.renderer) == (2, "tiny")


def test_egl_probe_starts_one_child_and_that_child_starts_none(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """The probe's child renders a camera scene, which asks for the GL strings: that must not
    start a probe of its own (a chain of children, each ~300 MB, until the machine runs out)."""
    if video.egl.egl_plugin_path() is None:
        pytest.skip("this pybullet has no eglRenderer plugin")
    started: list[list[str]] = []
    real_run = video.egl.subprocess.run

    def counting_run(args, **kwargs):
        started.append(args)
        assert kwargs["env"][video.egl._IN_PROBE_ENV] == "1"
        return real_run(args, **kwargs)

    monkeypatch.setattr(video.egl.subprocess, "run", counting_run)
    monkeypatch.setenv("LIBGL_ALWAYS_SOFTWARE", "1")  # a new environment: not the cached probe
    monkeypatch.setattr(video.egl, "EGL_PROBE_TIMEOUT", 60.0)
    _, reason = egl_status()
    assert len(started) == 1, started
    assert "did not finish" not in reason
    # Inside the child, neither question starts anything.
    monkeypatch.setenv(video.egl._IN_PROBE_ENV, "1")
    assert egl_status() == (True, "this is the EGL test process")
    assert video.egl.egl_info() is None
    assert len(started) == 1


def test_camera_video_egl_when_available(
    tmp_path: Path, run: dict, monkeypatch: pytest.MonkeyPatch
) -> None:
    ok, reason = egl_status()
    if not ok:
        pytest.skip(f"EGL does not work here: {reason}")
    out = tmp_path / "cam.mp4"
    got = write_camera_video(
        out, run["positions"][:4], run["headings"][:4], None, size=(160, 100), renderer="egl",
        density=paper_density(),
    )  # fmt: skip
    assert (got.frames, got.renderer) == (4, "egl")
    assert got.gl is not None and got.gl["renderer"]  # what the plugin reported
    frames = read_frames(out)
    assert len(frames) == 4
    assert len(np.unique(frames[0].reshape(-1, 3), axis=0)) > 10
    # Without OSMesa, "auto" takes EGL and says why in one warning.
    no_osmesa(monkeypatch)
    with pytest.warns(
        RuntimeWarning, match=r"^renderer='auto': OSMesa is not available .*; using EGL$"
    ):
        got = write_camera_video(
            out, run["positions"][:2], run["headings"][:2], None, size=(160, 100),
        )  # fmt: skip
    assert got.renderer == "egl"
