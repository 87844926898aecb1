"""The camera video through OSMesa: robots where the projection puts them, in their colours,
heading arrows, the density and the cells on the floor, every PyBullet body drawn, and the same
silhouettes as TinyRenderer. Skipped (with the reason) where OSMesa does not work."""

from __future__ import annotations

import math
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest

from coverage_policies.densities import paper_density
from coverage_policies.domain import Domain
from robotarium_experiments.figures import robot_colors
from robotarium_experiments.video import (
    CameraScene,
    cell_lines,
    floor_image,
    osmesa_info,
    osmesa_status,
    project,
    write_camera_video,
)
from robotarium_experiments.video.camera import ARROW_Z, TINY_PIXEL_OFFSET, camera_matrices
from robotarium_experiments.video.meshes import (
    box_mesh,
    cylinder_mesh,
    read_obj,
    read_stl,
    round_segments,
    sphere_mesh,
)
from robotarium_sim.backends.pybullet_import import pybullet

OK, REASON = osmesa_status()
needs_osmesa = pytest.mark.skipif(not OK, reason=f"OSMesa does not work here: {REASON}")

SIZE = (640, 400)
#: Robots at the far and near corners, the middle and between, headings all round.
POSES = np.array(
    [
        [-1.55, 0.95, 0.3],
        [1.55, 0.95, 2.0],
        [-1.55, -0.95, -1.2],
        [1.55, -0.95, 3.0],
        [0.0, 0.0, -2.5],
        [-0.7, 0.4, 1.0],
        [0.8, -0.45, -0.4],
        [0.35, 0.65, 1.6],
    ]
)


def robot_masks(seg: np.ndarray, bodies: list[tuple[int, int]]) -> list[np.ndarray]:
    return [np.isin(seg, pair) for pair in bodies]


@pytest.fixture(scope="module")
def osmesa_frames() -> dict:
    """One 640 x 400 frame of `POSES` through OSMesa (image and body ids) and TinyRenderer's
    body ids of the same scene."""
    if not OK:
        pytest.skip(f"OSMesa does not work here: {REASON}")
    p, h = POSES[:, :2], POSES[:, 2]
    out: dict = {}
    for renderer in ("osmesa", "tiny"):
        with CameraScene(Domain(), len(POSES), SIZE, renderer=renderer) as scene:
            out[renderer] = scene.segmentation(p, h)
            if renderer == "osmesa":
                out["image"] = scene.render(p, h)
                out["bodies"] = scene.robot_bodies
                out["view"], out["projection"] = scene.view, scene.projection
                out["gl"] = scene.gl
    return out


@needs_osmesa
def test_osmesa_reports_gl_strings() -> None:
    info = osmesa_info()
    assert info is not None
    assert set(info) == {"vendor", "renderer", "version"}
    assert all(isinstance(v, str) and v for v in info.values())


@needs_osmesa
def test_robot_pixels_where_the_projection_puts_them(osmesa_frames: dict) -> None:
    seg = osmesa_frames["osmesa"]
    view, projection = osmesa_frames["view"], osmesa_frames["projection"]
    top = project(
        np.column_stack([POSES[:, :2], np.full(len(POSES), ARROW_Z)]), view, projection, SIZE
    )
    # The body's centre at mid height, moved as TinyRenderer's image is.
    middle = project(
        np.column_stack([POSES[:, :2], np.full(len(POSES), 0.048)]), view, projection, SIZE
    )
    middle += TINY_PIXEL_OFFSET
    masks = robot_masks(seg, osmesa_frames["bodies"])
    for (u, v), (mu, mv), mask in zip(top, middle, masks, strict=True):
        assert mask[int(v), int(u)]
        ys, xs = np.nonzero(mask)
        # Pixel (row r, column c) has its centre at (c + 0.5, r + 0.5).
        assert math.hypot(xs.mean() + 0.5 - mu, ys.mean() + 0.5 - mv) < 1.0
        # At least 20 px wide everywhere in the arena, far corners included.
        assert xs.max() - xs.min() + 1 >= 20


@needs_osmesa
def test_robots_show_their_own_colours(osmesa_frames: dict) -> None:
    """Beside the arrow on each robot's top face the pixel is the robot's colour: the top face
    is lit to exactly its colour (within 6 levels), nearer its own than any other robot's."""
    image = osmesa_frames["image"][..., :3].astype(float)
    palette = np.round(robot_colors(len(POSES))[:, :3] * 255)
    view, projection = osmesa_frames["view"], osmesa_frames["projection"]
    for i, (x, y, theta) in enumerate(POSES):
        side = np.array([x - 0.04 * math.sin(theta), y + 0.04 * math.cos(theta), ARROW_Z])
        u, v = project(side[None], view, projection, SIZE)[0]
        pixel = image[int(v), int(u)]
        np.testing.assert_allclose(pixel, palette[i], atol=6)
        assert int(np.argmin(np.abs(palette - pixel).sum(axis=1))) == i


@needs_osmesa
def test_heading_arrow_points_where_the_robot_faces(osmesa_frames: dict) -> None:
    """Each robot's white chevron (tip 0.048 m ahead of its centre, notch 0.012 m behind) is
    where its heading says: on the axis 0.02 m ahead the pixel is the arrow's; 0.03 m behind,
    and 0.03 m to either side, the robot's own top."""
    seg, image = osmesa_frames["osmesa"], osmesa_frames["image"][..., :3]
    view, projection = osmesa_frames["view"], osmesa_frames["projection"]
    probes = np.array([[0.02, 0.0], [-0.03, 0.0], [0.005, 0.03], [0.005, -0.03]])
    for (x, y, theta), (robot, arrow) in zip(POSES, osmesa_frames["bodies"], strict=True):
        ys, xs = np.nonzero(seg == arrow)
        assert xs.size > 40  # a chevron of about 14 x 13 px
        assert image[ys, xs].mean() > 200  # white on the robot's colour
        c, s_ = math.cos(theta), math.sin(theta)
        world = np.column_stack(
            [x + c * probes[:, 0] - s_ * probes[:, 1], y + s_ * probes[:, 0] + c * probes[:, 1]]
        )
        points = np.column_stack([world, np.full(len(probes), ARROW_Z)])
        pixels = project(points, view, projection, SIZE) + TINY_PIXEL_OFFSET
        got = [int(seg[int(v), int(u)]) for u, v in pixels]
        assert got == [arrow, robot, robot, robot]


@needs_osmesa
def test_silhouettes_agree_with_tiny_renderer(osmesa_frames: dict) -> None:
    bodies = osmesa_frames["bodies"]
    a = robot_masks(osmesa_frames["osmesa"], bodies)
    b = robot_masks(osmesa_frames["tiny"], bodies)
    iou = [(x & y).sum() / (x | y).sum() for x, y in zip(a, b, strict=True)]
    assert min(iou) >= 0.95, iou


def test_the_camera_keeps_robots_20_pixels_wide() -> None:
    """Without rendering: a robot's body (0.11 m) at the far corners spans at least 20 px at
    640 x 400, and the walls stay in the frame."""
    view, projection = camera_matrices(Domain(), SIZE)
    d = Domain()
    for x, y in ((d.xmin, d.ymax), (d.xmax, d.ymax), (0.0, d.ymax)):
        ends = project(
            np.array([[x - 0.055, y, 0.048], [x + 0.055, y, 0.048]]), view, projection, SIZE
        )
        assert ends[1, 0] - ends[0, 0] >= 20.3
    corners = np.array([[x, y, 0.0] for x in (-1.63, 1.63) for y in (-1.03, 1.03)])
    px = project(corners, view, projection, SIZE)
    assert px[:, 0].min() >= 1.9 and px[:, 0].max() <= 638.1
    assert px[:, 1].min() >= 1.9 and px[:, 1].max() <= 398.1


@needs_osmesa
def test_floor_shows_density_and_cells_without_glare() -> None:
    """The floor is the density's colour (blue low, yellow high) exactly, nowhere brightened by
    a highlight, and the cells' boundary is drawn dark on it."""
    size = (320, 200)
    density = paper_density()
    p = np.array([[-0.4, 0.0], [0.4, 0.0]])
    h = np.zeros(2)
    with CameraScene(Domain(), 2, size, renderer="osmesa", density=density) as scene:
        lines = cell_lines(p, "voronoi", None, Domain(), None)
        plain = scene.render(p, h)[..., :3].astype(int)
        celled = scene.render(p, h, lines=lines)[..., :3].astype(int)
        view, projection = scene.view, scene.projection
    texture = floor_image(density, Domain(), (200, 320)).astype(int)

    def at(x: float, y: float) -> tuple[int, int]:
        u, v = project(np.array([[x, y, 0.0]]), view, projection, size)[0]
        return int(v), int(u)

    peak, low = plain[at(0.8, 0.8)], plain[at(1.4, -0.8)]
    assert peak[0] > 180 and peak[1] > 180 and peak[2] < 120  # yellow
    assert low[2] > low[0] + 40  # blue
    # Lit floor == texture colour at points all over it (no glare spot anywhere).
    rng = np.random.default_rng(0)
    for x, y in rng.uniform([-1.4, -0.85], [1.4, 0.85], (40, 2)):
        row = int((y + 1.0) / 2.0 * 200)
        col = int((x + 1.6) / 3.2 * 320)
        np.testing.assert_allclose(plain[at(x, y)], texture[row, col], atol=10)
    # The Voronoi boundary x = 0: darker than the floor beside it; nothing there without cells.
    for y in (-0.6, 0.3, 0.7):
        r, c = at(0.0, y)
        line = celled[r, c - 1 : c + 2].sum(axis=1).min()
        assert line < plain[r, c - 1 : c + 2].sum(axis=1).min() - 150
        assert np.abs(celled[r, c + 6] - plain[r, c + 6]).max() <= 2


@needs_osmesa
def test_every_pybullet_body_is_drawn() -> None:
    """A body added to the client (an obstacle: a red box, a blue sphere) appears where
    PyBullet holds it, with no code naming it."""
    size = (320, 200)
    with CameraScene(Domain(), 1, size, renderer="osmesa") as scene:
        cid = scene.client
        box = pybullet.createMultiBody(
            baseMass=0.0,
            baseVisualShapeIndex=pybullet.createVisualShape(
                pybullet.GEOM_BOX, halfExtents=[0.1, 0.05, 0.05], rgbaColor=[0.9, 0.1, 0.1, 1],
                physicsClientId=cid,
            ),
            basePosition=[0.8, 0.3, 0.05],
            physicsClientId=cid,
        )  # fmt: skip
        ball = pybullet.createMultiBody(
            baseMass=0.0,
            baseVisualShapeIndex=pybullet.createVisualShape(
                pybullet.GEOM_SPHERE, radius=0.08, rgbaColor=[0.1, 0.2, 0.9, 1], physicsClientId=cid
            ),
            basePosition=[-0.9, -0.4, 0.08],
            physicsClientId=cid,
        )
        scene.refresh()
        robot = np.array([[0.0, 0.0]])
        seg = scene.segmentation(robot, np.zeros(1))
        image = scene.render(robot, np.zeros(1))
        for body, centre, colour in ((box, [0.8, 0.3, 0.1], 0), (ball, [-0.9, -0.4, 0.16], 2)):
            u, v = project(np.array([centre]), scene.view, scene.projection, size)[0]
            assert seg[int(v), int(u)] == body
            assert int(np.argmax(image[int(v), int(u), :3])) == colour
        # Moved in PyBullet, drawn where it went.
        pybullet.resetBasePositionAndOrientation(
            box, [-0.3, 0.6, 0.05], [0, 0, 0, 1], physicsClientId=cid
        )
        seg = scene.segmentation(robot, np.zeros(1))
        u, v = project(np.array([[-0.3, 0.6, 0.1]]), scene.view, scene.projection, size)[0]
        assert seg[int(v), int(u)] == box


@needs_osmesa
def test_camera_video_osmesa(tmp_path: Path) -> None:
    t = np.linspace(0.0, 1.0, 4)[:, None, None]
    start = POSES[None, :, :2]
    positions = start * (1 - 0.1 * t)
    out = tmp_path / "cam.mp4"
    got = write_camera_video(
        out, positions, None, None, size=(320, 200), renderer="osmesa", density=paper_density(),
        kind="voronoi",
    )  # fmt: skip
    assert (got.frames, got.renderer) == (4, "osmesa")
    assert got.gl == osmesa_info()
    reader = imageio.get_reader(out, format="FFMPEG")
    try:
        frames = [np.asarray(f) for f in reader]
    finally:
        reader.close()
    assert len(frames) == 4 and frames[0].shape == (200, 320, 3)
    assert len(np.unique(frames[0].reshape(-1, 3), axis=0)) > 500  # shaded, smoothed, textured


def test_meshes() -> None:
    box = box_mesh(np.array([0.2, 0.4, 0.6]))
    assert box.vertices == 36
    np.testing.assert_allclose(box.positions.max(axis=0), [0.1, 0.2, 0.3])
    # Outward normals: each face's normal points away from the centre.
    centres = box.positions.reshape(-1, 3, 3).mean(axis=1)
    assert np.all((centres * box.normals[::3]).sum(axis=1) > 0)
    cyl = cylinder_mesh(0.065, 0.055)
    assert round_segments(0.055) == 29 and round_segments(0.016) == 12
    radius = np.hypot(cyl.positions[:, 0], cyl.positions[:, 1])
    assert radius.max() == pytest.approx(0.055)
    np.testing.assert_allclose(np.abs(cyl.positions[:, 2]).max(), 0.0325)
    sphere = sphere_mesh(0.3)
    np.testing.assert_allclose(np.linalg.norm(sphere.positions, axis=1), 0.3)
    np.testing.assert_allclose(np.linalg.norm(sphere.normals, axis=1), 1.0)


def test_mesh_files(tmp_path: Path) -> None:
    obj = tmp_path / "quad.obj"
    obj.write_text(
        "v 0 0 0\nv 2 0 0\nv 2 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nf 1/1 2/2 3/3 4/4\n"
    )
    mesh = read_obj(obj)
    assert mesh.vertices == 6  # the quad as a fan of two triangles
    np.testing.assert_allclose(mesh.normals, np.tile([0, 0, 1.0], (6, 1)))
    np.testing.assert_allclose(mesh.uv.max(axis=0), [1, 1])
    scaled = mesh.scaled(np.array([0.5, 2.0, 1.0]))
    np.testing.assert_allclose(scaled.positions.max(axis=0), [1.0, 2.0, 0.0])
    stl = tmp_path / "tri.stl"
    stl.write_text(
        "solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 1 0 0\nvertex 0 1 0\n"
        "endloop\nendfacet\nendsolid t\n"
    )
    np.testing.assert_allclose(read_stl(stl).positions, [[0, 0, 0], [1, 0, 0], [0, 1, 0]])
    empty = tmp_path / "empty.obj"
    empty.write_text("v 0 0 0\n")
    with pytest.raises(ValueError, match="has no face"):
        read_obj(empty)
