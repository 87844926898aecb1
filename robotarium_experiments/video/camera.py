"""The 3-D video of a run: the arena's floor and low walls and the GRITSbot URDF reset to each
frame's poses in a private PyBullet ``DIRECT`` client (`CameraScene`), a heading arrow on each
robot, numbers and clock drawn on with Pillow, `write_camera_video`.

Three renderers draw the same PyBullet scene through the same camera:

- ``"osmesa"``: every body's visual shapes drawn with OpenGL in Mesa's off-screen context
  (`gl_scene`, `osmesa`): per-pixel lighting, 4x multisampling, the floor textured with the
  density (blue low to yellow high) and the current cells' boundaries drawn on it.
- ``"egl"``: PyBullet's EGL plugin (`egl`; on Mesa's llvmpipe without a GPU).
- ``"tiny"``: PyBullet's TinyRenderer (CPU, always there).

EGL and TinyRenderer show the density on the floor too, but not the cells. ``"auto"`` takes the
first that works of OSMesa, EGL, TinyRenderer and says in one warning why it passed over the
others.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from matplotlib import colormaps
from numpy.typing import ArrayLike, NDArray
from PIL import Image, ImageDraw

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from coverage_policies.kinds import CELL_KINDS, check_kind
from coverage_policies.partitions import GridPartitioner
from robotarium_experiments.figures import (
    check_figure_weights,
    density_image,
    exact_loops,
    inside,
    robot_colors,
)
from robotarium_experiments.video.checks import check_trajectory, frame_size
from robotarium_experiments.video.egl import (
    EGL_PLUGIN_MODULE,
    EGL_PLUGIN_NAME,
    egl_info,
    egl_plugin_path,
    egl_status,
    quiet_fds,
)
from robotarium_experiments.video.encoding import mp4_writer
from robotarium_experiments.video.frames import headings_from_motion, label_font
from robotarium_experiments.video.gl_scene import GLSceneRenderer
from robotarium_experiments.video.osmesa import OSMesaUnavailable, osmesa_status
from robotarium_experiments.video.topdown import (
    EXACT_OUTLINE_ROBOTS,
    OUTLINE_STEP,
    grid_outline_segments,
)
from robotarium_sim.backends.pybullet_backend import REST_PENETRATION
from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.constants import TIME_STEP, WHEEL_RADIUS
from robotarium_sim.model import gritsbot_urdf
from robotarium_sim.validation import count, real

Renderer = Literal["auto", "osmesa", "egl", "tiny"]
#: The renderers a scene can use, and what may be asked for.
RENDERERS: tuple[str, ...] = ("osmesa", "egl", "tiny")
RENDERER_CHOICES: tuple[str, ...] = ("auto", *RENDERERS)

#: Camera video frame size, (width, height) pixels.
CAMERA_SIZE: tuple[int, int] = (640, 400)
#: Arena walls of the camera view: height and thickness, m.
WALL_HEIGHT = 0.05
WALL_THICKNESS = 0.03
#: Camera: vertical field of view (degrees) and elevation of its axis above the floor (degrees),
#: looking at the arena from its lower (-y) edge. A long lens from high up: the whole arena fills
#: the frame with little perspective, so a robot at the far edge is still 20.5 pixels wide at
#: 640 x 400 (21.4 at the near edge); the arena's own aspect (1.6) is the frame's, so no view
#: of the whole arena can make it much wider than the 21.6 pixels of a view from straight above.
CAMERA_FOV = 10.0
CAMERA_ELEVATION = 74.0
#: Frame pixels kept clear around the arena's walls.
CAMERA_MARGIN = 2.0
#: TinyRenderer's and EGL's light (direction towards the light; no specular highlight).
LIGHT: dict[str, Any] = {
    "lightDirection": [0.5, -1.0, 2.0],
    "lightAmbientCoeff": 0.6,
    "lightDiffuseCoeff": 0.45,
    "lightSpecularCoeff": 0.0,
}
#: Floor colours of the density: this part of viridis (blue low, yellow high, as the paper's
#: Fig. 5), mixed with this much white so the robots' colours and the cell lines stand out.
FLOOR_COLORMAP = colormaps["viridis"]
FLOOR_RANGE = (0.22, 1.0)
FLOOR_WHITE = 0.2
#: Plain floor colour when there is no density.
FLOOR_COLOR = (0.93, 0.93, 0.9)
#: Heading arrow on each robot's top: a chevron in the robot frame (x forward), m, its height
#: over the ground and thickness.
ARROW_OUTLINE: tuple[tuple[float, float], ...] = (
    (0.048, 0.0),
    (-0.03, 0.034),
    (-0.012, 0.0),
    (-0.03, -0.034),
)
ARROW_Z = 0.0805
ARROW_THICKNESS = 0.004
ARROW_COLOR = (0.98, 0.98, 0.98, 1.0)
#: TinyRenderer samples pixel corners, so its image sits half a pixel right of and above where
#: pixel centres put it; the OSMesa camera is moved as much, so the renderers' frames agree.
TINY_PIXEL_OFFSET = (0.5, -0.5)
#: Cell boundary lines: height over the floor (m), width (pixels at 640 x 400) and colour.
CELL_LINE_Z = 0.002
CELL_LINE_WIDTH = 1.6
CELL_LINE_COLOR = (0.06, 0.06, 0.1, 0.85)


def base_placement(
    pose: Sequence[float], com_offset: Sequence[float]
) -> tuple[list[float], list[float]]:
    """PyBullet base position and orientation (quaternion) of a GRITSbot at ``pose``
    ``(x, y, theta)``.

    The URDF's base frame sits at the wheel axle, ``WHEEL_RADIUS - REST_PENETRATION`` above the
    pose point (where the PyBullet backend loads it, the wheels sunk to their resting depth),
    and PyBullet places a base by its centre of mass, ``com_offset`` in that frame.
    """
    x, y, theta = (float(c) for c in pose)
    c, s = math.cos(theta), math.sin(theta)
    ox, oy, oz = (float(c_) for c_ in com_offset)
    position = [x + c * ox - s * oy, y + s * ox + c * oy, WHEEL_RADIUS - REST_PENETRATION + oz]
    orientation = list(pybullet.getQuaternionFromEuler([0.0, 0.0, theta]))
    return position, orientation


def _frame_points(domain: Domain) -> FloatArray:
    """What the camera keeps in the frame: the walls' outer corners, bottom and top, and the
    top of a robot at each far corner."""
    d, t = domain, WALL_THICKNESS
    corners = [
        [x, y, z]
        for x in (d.xmin - t, d.xmax + t)
        for y in (d.ymin - t, d.ymax + t)
        for z in (0.0, WALL_HEIGHT)
    ]
    tops = [[x, d.ymax, ARROW_Z] for x in (d.xmin, d.xmax)]
    return np.array(corners + tops, dtype=float)


def _look(
    domain: Domain, size: tuple[int, int], distance: float, shift: float
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    xm = 0.5 * (domain.xmin + domain.xmax)
    ym = 0.5 * (domain.ymin + domain.ymax) + shift
    a = math.radians(CAMERA_ELEVATION)
    eye = [xm, ym - distance * math.cos(a), distance * math.sin(a)]
    view = pybullet.computeViewMatrix(eye, [xm, ym, 0.0], [0.0, 0.0, 1.0])
    width, height = size
    reach = math.hypot(domain.width, domain.height)
    near, far = max(0.05, distance - reach), distance + reach
    projection = pybullet.computeProjectionMatrixFOV(CAMERA_FOV, width / height, near, far)
    return tuple(view), tuple(projection)


def camera_matrices(
    domain: Domain, size: tuple[int, int]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """PyBullet view and projection matrices of the camera: from the arena's lower edge at
    `CAMERA_ELEVATION`, as close as keeps the walls (and robots at the far corners) in the
    frame with `CAMERA_MARGIN` pixels to spare, the arena centred vertically."""
    points = _frame_points(domain)
    width, height = size
    scale = CAMERA_MARGIN * 640.0 / width  # the margin is in pixels at 640 wide

    def fitted(distance: float) -> tuple[bool, float]:
        shift = 0.0
        for _ in range(6):  # centre the arena vertically: move the point looked at
            px = project(points, *_look(domain, size, distance, shift), size)
            top, bottom = float(px[:, 1].min()), float(px[:, 1].max())
            metres_per_pixel = domain.height / max(bottom - top, 1.0)
            shift -= (0.5 * (top + bottom) - 0.5 * height) * metres_per_pixel
        px = project(points, *_look(domain, size, distance, shift), size)
        m = scale * width / 640.0
        ok = bool(
            px[:, 0].min() >= m
            and px[:, 0].max() <= width - m
            and px[:, 1].min() >= m
            and px[:, 1].max() <= height - m
        )
        return ok, shift

    near, far = 0.1, 1000.0 * math.hypot(domain.width, domain.height)
    for _ in range(48):  # the closest camera that fits, by bisection
        middle = math.sqrt(near * far)
        if fitted(middle)[0]:
            far = middle
        else:
            near = middle
    return _look(domain, size, far, fitted(far)[1])


def project(
    points: FloatArray, view: Sequence[float], projection: Sequence[float], size: tuple[int, int]
) -> FloatArray:
    """Pixel coordinates ``(K, 2)`` (x right, y down; pixel centres at half-integers) of world
    points ``(K, 3)``."""
    # PyBullet's matrices are column-major 4 x 4.
    v = np.asarray(view, dtype=float).reshape(4, 4).T
    pr = np.asarray(projection, dtype=float).reshape(4, 4).T
    clip = np.column_stack([points, np.ones(points.shape[0])]) @ (pr @ v).T
    ndc = clip[:, :2] / clip[:, 3:4]
    width, height = size
    return np.column_stack([(ndc[:, 0] + 1) * 0.5 * width, (1 - ndc[:, 1]) * 0.5 * height])


def floor_image(density: Density, domain: Domain, resolution: tuple[int, int]) -> NDArray[np.uint8]:
    """RGB ``(rows, cols, 3)`` of the density on the floor (row 0 at ymin): `FLOOR_COLORMAP`
    over `FLOOR_RANGE`, 0 to the density's maximum, lightened by `FLOOR_WHITE`."""
    values = density_image(density, domain, resolution)
    top = max(float(values.max()), 1e-12)
    lo, hi = FLOOR_RANGE
    rgb = FLOOR_COLORMAP(lo + (hi - lo) * np.clip(values / top, 0.0, 1.0))[..., :3]
    rgb = (1.0 - FLOOR_WHITE) * rgb + FLOOR_WHITE
    return np.round(rgb * 255).astype(np.uint8)


def _arrow_obj() -> str:
    """The heading arrow as a Wavefront OBJ: the chevron's top face and its sides."""
    outline = ARROW_OUTLINE
    k = len(outline)
    lines = [f"v {x!r} {y!r} {ARROW_THICKNESS!r}" for x, y in outline]
    lines += [f"v {x!r} {y!r} 0.0" for x, y in outline]
    lines.append("vn 0 0 1")
    for i in range(k):
        (x0, y0), (x1, y1) = outline[i], outline[(i + 1) % k]
        length = math.hypot(x1 - x0, y1 - y0)
        lines.append(f"vn {(y0 - y1) / length!r} {(x1 - x0) / length!r} 0")
    # Top: the concave chevron as two triangles through the tip (vertex 1) and the notch (3).
    lines += ["f 1//1 2//1 3//1", "f 1//1 3//1 4//1"]
    for i in range(k):
        a, b = i + 1, (i + 1) % k + 1
        n = i + 2
        lines.append(f"f {a}//{n} {b + k}//{n} {b}//{n}")
        lines.append(f"f {a}//{n} {a + k}//{n} {b + k}//{n}")
    return "\n".join(lines) + "\n"


class CameraScene:
    """The arena and ``n`` GRITSbots, each with a heading arrow, in a private PyBullet
    ``DIRECT`` client, seen by the fixed camera of `camera_matrices` through one renderer.

    Every body has an explicit visual, the first ones boxes, and with EGL the plugin is loaded
    before any body exists and its shadows are off: on this pybullet (3.2.7) the EGL plugin
    crashes the process on a body without a visual shape (a bare plane) or on a mesh visual
    created first, renders nothing for bodies created before it, and its shadow map streaks
    the floor. Mesh files (the floor, the arrows) stay on disk while the scene is open, since
    the OpenGL renderer reads them from where PyBullet says they are.

    Parameters
    ----------
    domain : the arena.
    n : number of robots.
    size : (width, height) of the frames.
    renderer : "osmesa", "egl" or "tiny" (the caller checked that it works here; see
        `open_camera_scene`). `OSMesaUnavailable` or RuntimeError if it does not.
    density : shown on the floor (None: a plain floor).
    quiet : silence what the EGL plugin prints while it loads.
    """

    def __init__(
        self,
        domain: Domain,
        n: int,
        size: tuple[int, int],
        *,
        renderer: str = "tiny",
        density: Density | None = None,
        quiet: bool = True,
    ) -> None:
        if renderer not in RENDERERS:
            raise ValueError(f"renderer must be one of {RENDERERS}, got {renderer!r}")
        self.size = size
        self.domain = domain
        self.renderer = renderer
        self.gl: dict[str, str] | None = None
        self._plugin: int | None = None
        self._gl: GLSceneRenderer | None = None
        self._files = tempfile.TemporaryDirectory(prefix="robotarium-camera-")
        cid = pybullet.connect(pybullet.DIRECT)
        if cid < 0:
            self._files.cleanup()
            raise RuntimeError("could not start a PyBullet server for the camera view")
        self._client: int | None = cid
        try:
            if renderer == "egl":
                plugin_path = egl_plugin_path()
                if plugin_path is None:
                    raise RuntimeError(f"this pybullet has no {EGL_PLUGIN_MODULE} plugin")
                with quiet_fds(1, 2) if quiet else contextlib.nullcontext():
                    plugin = pybullet.loadPlugin(plugin_path, EGL_PLUGIN_NAME, physicsClientId=cid)
                if plugin < 0:
                    raise RuntimeError(f"loading the EGL plugin returned {plugin}")
                self._plugin = plugin
                pybullet.configureDebugVisualizer(
                    pybullet.COV_ENABLE_SHADOWS, 0, physicsClientId=cid
                )
                self.gl = egl_info()
            self._flag = (
                pybullet.ER_BULLET_HARDWARE_OPENGL
                if renderer == "egl"
                else pybullet.ER_TINY_RENDERER
            )
            self.floor = self._build_arena(cid, density is not None)
            self._robots, self._com = self._load_robots(cid, n)
            self._arrows = self._add_arrows(cid, n)
            self.view, self.projection = camera_matrices(domain, size)
            texture = None
            if density is not None:
                # About a texel per pixel of the floor: the frame's height in rows.
                rows = max(2, min(800, size[1]))
                cols = max(2, round(rows * domain.width / domain.height))
                texture = floor_image(as_density(density), domain, (rows, cols))
            if renderer == "osmesa":
                self._gl = GLSceneRenderer(
                    cid, size, textured=(self.floor,), pixel_offset=TINY_PIXEL_OFFSET
                )
                self.gl = dict(self._gl.info)
                if texture is not None:
                    self._gl.set_texture(texture)
            elif texture is not None:
                png = Path(self._files.name) / "floor.png"
                Image.fromarray(texture[::-1]).save(png)  # image rows run top (ymax) down
                tex = pybullet.loadTexture(str(png), physicsClientId=cid)
                pybullet.changeVisualShape(
                    self.floor, -1, textureUniqueId=tex, rgbaColor=[1, 1, 1, 1],
                    physicsClientId=cid,
                )  # fmt: skip
        except BaseException:
            self.close()
            raise

    def _box(
        self,
        cid: int,
        half: Sequence[float],
        centre: Sequence[float],
        rgba: Sequence[float],
        collision: int | None = None,
    ) -> int:
        if collision is None:
            collision = pybullet.createCollisionShape(
                pybullet.GEOM_BOX, halfExtents=list(half), physicsClientId=cid
            )
        visual = pybullet.createVisualShape(
            pybullet.GEOM_BOX, halfExtents=list(half), rgbaColor=list(rgba), physicsClientId=cid
        )
        return pybullet.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=collision,
            baseVisualShapeIndex=visual,
            basePosition=list(centre),
            physicsClientId=cid,
        )

    def _build_arena(self, cid: int, textured: bool) -> int:
        """Four low walls, then the arena's surface: one upward-facing quad (a box's top face
        would be shaded by its corners' slanted normals in the EGL renderer) on the ground
        plane's collision shape. Returns the floor's body id."""
        d = self.domain
        xm, ym = 0.5 * (d.xmin + d.xmax), 0.5 * (d.ymin + d.ymax)
        hw, hh = 0.5 * d.width, 0.5 * d.height
        t, z = WALL_THICKNESS, 0.5 * WALL_HEIGHT
        wall = (0.25, 0.27, 0.3, 1.0)
        self._box(cid, (hw + t, 0.5 * t, z), (xm, d.ymin - 0.5 * t, z), wall)
        self._box(cid, (hw + t, 0.5 * t, z), (xm, d.ymax + 0.5 * t, z), wall)
        self._box(cid, (0.5 * t, hh, z), (d.xmin - 0.5 * t, ym, z), wall)
        self._box(cid, (0.5 * t, hh, z), (d.xmax + 0.5 * t, ym, z), wall)
        # The EGL plugin reads meshes only from files, so the quad is a small OBJ file.
        obj = Path(self._files.name) / "floor.obj"
        obj.write_text(
            f"v {d.xmin!r} {d.ymin!r} 0\nv {d.xmax!r} {d.ymin!r} 0\n"
            f"v {d.xmax!r} {d.ymax!r} 0\nv {d.xmin!r} {d.ymax!r} 0\n"
            "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
            "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
        )
        floor = pybullet.createVisualShape(
            pybullet.GEOM_MESH,
            fileName=str(obj),
            rgbaColor=[1.0, 1.0, 1.0, 1.0] if textured else [*FLOOR_COLOR, 1.0],
            physicsClientId=cid,
        )
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=cid)
        return pybullet.createMultiBody(
            baseMass=0.0,
            baseCollisionShapeIndex=plane,
            baseVisualShapeIndex=floor,
            physicsClientId=cid,
        )

    @staticmethod
    def _load_robots(cid: int, n: int) -> tuple[list[int], tuple[float, float, float]]:
        urdf = gritsbot_urdf()
        colors = robot_colors(n)
        flags = pybullet.URDF_ENABLE_CACHED_GRAPHICS_SHAPES | pybullet.URDF_USE_INERTIA_FROM_FILE
        robots = []
        for i in range(n):
            body = pybullet.loadURDF(urdf, useFixedBase=True, flags=flags, physicsClientId=cid)
            # The body (the base's first visual) in the robot's colour; the marker stays white.
            pybullet.changeVisualShape(
                body, -1, shapeIndex=0, rgbaColor=list(colors[i]), physicsClientId=cid
            )
            robots.append(body)
        com = pybullet.getDynamicsInfo(robots[0], -1, physicsClientId=cid)[3]
        return robots, tuple(com)

    def _add_arrows(self, cid: int, n: int) -> list[int]:
        obj = Path(self._files.name) / "arrow.obj"
        obj.write_text(_arrow_obj())
        visual = pybullet.createVisualShape(
            pybullet.GEOM_MESH, fileName=str(obj), rgbaColor=list(ARROW_COLOR), physicsClientId=cid
        )
        return [
            pybullet.createMultiBody(baseMass=0.0, baseVisualShapeIndex=visual, physicsClientId=cid)
            for _ in range(n)
        ]

    @property
    def robot_bodies(self) -> list[tuple[int, int]]:
        """``(robot, arrow)`` PyBullet body ids of each robot."""
        return list(zip(self._robots, self._arrows, strict=True))

    @property
    def client(self) -> int:
        """The PyBullet client holding the scene."""
        return self._require()

    def refresh(self) -> None:
        """Draw the client's bodies as they are now after bodies were added or removed (the
        OSMesa renderer reads the set of bodies once; PyBullet's renderers always look)."""
        if self._gl is not None:
            self._gl.refresh()

    def place(self, positions: FloatArray, headings: FloatArray) -> None:
        """Move the robots and their arrows to ``positions`` ``(N, 2)`` with ``headings``
        ``(N,)``."""
        cid = self._require()
        for body, arrow, (x, y), theta in zip(
            self._robots, self._arrows, positions.tolist(), headings.tolist(), strict=True
        ):
            position, orientation = base_placement((x, y, theta), self._com)
            pybullet.resetBasePositionAndOrientation(
                body, position, orientation, physicsClientId=cid
            )
            pybullet.resetBasePositionAndOrientation(
                arrow, [x, y, ARROW_Z], orientation, physicsClientId=cid
            )

    def render(
        self,
        positions: FloatArray,
        headings: FloatArray,
        *,
        lines: FloatArray | None = None,
    ) -> NDArray[np.uint8]:
        """RGBA image ``(height, width, 4)`` (opaque) of the robots at ``positions`` ``(N, 2)``
        with ``headings`` ``(N,)``; ``lines`` ``(K, 2, 2)`` (floor segments, e.g. the cells'
        boundaries) are drawn on the floor by the OSMesa renderer and ignored by the others."""
        self.place(positions, headings)
        width, height = self.size
        if self._gl is not None:
            world = None
            if lines is not None and len(lines):
                segs = np.asarray(lines, dtype=float).reshape(-1, 2, 2)
                world = np.concatenate([segs, np.full((*segs.shape[:2], 1), CELL_LINE_Z)], axis=2)
            return self._gl.render(
                self.view,
                self.projection,
                lines=world,
                line_color=CELL_LINE_COLOR,
                line_width=CELL_LINE_WIDTH * max(1.0, width / 640.0),
            )
        # The EGL plugin prints GL details on its first renders.
        with quiet_fds(1) if self._plugin is not None else contextlib.nullcontext():
            image = pybullet.getCameraImage(
                width,
                height,
                viewMatrix=self.view,
                projectionMatrix=self.projection,
                renderer=self._flag,
                flags=pybullet.ER_NO_SEGMENTATION_MASK,
                shadow=0,
                physicsClientId=self._require(),
                **LIGHT,
            )
        return np.asarray(image[2], dtype=np.uint8).reshape(height, width, 4)

    def segmentation(self, positions: FloatArray, headings: FloatArray) -> NDArray[np.int64]:
        """Body id of each pixel ``(height, width)`` (-1: none) with the robots at
        ``positions`` ``(N, 2)`` and ``headings`` ``(N,)``, by this scene's renderer; for
        checks."""
        self.place(positions, headings)
        width, height = self.size
        if self._gl is not None:
            return self._gl.segmentation(self.view, self.projection)
        with quiet_fds(1) if self._plugin is not None else contextlib.nullcontext():
            image = pybullet.getCameraImage(
                width,
                height,
                viewMatrix=self.view,
                projectionMatrix=self.projection,
                renderer=self._flag,
                shadow=0,
                physicsClientId=self._require(),
                **LIGHT,
            )
        return np.asarray(image[4], dtype=np.int64).reshape(height, width)

    def base_poses(self) -> FloatArray:
        """Where PyBullet holds the robots' bases (centres of mass), ``(N, 3)``; for checks."""
        cid = self._require()
        return np.array(
            [
                pybullet.getBasePositionAndOrientation(b, physicsClientId=cid)[0]
                for b in self._robots
            ]
        )

    def _require(self) -> int:
        if self._client is None:
            raise RuntimeError("this CameraScene is closed")
        return self._client

    def close(self) -> None:
        """Free the OpenGL context, unload the plugin, disconnect the client and remove the
        mesh files. Safe to call more than once."""
        if self._gl is not None:
            self._gl.close()
            self._gl = None
        cid, self._client = self._client, None
        if cid is not None:
            with quiet_fds(1, 2):
                if self._plugin is not None:
                    pybullet.unloadPlugin(self._plugin, physicsClientId=cid)
                if pybullet.isConnected(physicsClientId=cid):
                    pybullet.disconnect(physicsClientId=cid)
        self._files.cleanup()

    def __enter__(self) -> CameraScene:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def annotate_frame(
    rgb: NDArray[np.uint8],
    positions: FloatArray,
    view: Sequence[float],
    projection: Sequence[float],
    caption: str,
) -> NDArray[np.uint8]:
    """``rgb`` (RGB or RGBA) with each robot's number (from 1) drawn above it and ``caption``
    top left."""
    height, width = rgb.shape[:2]
    font = label_font(max(10, height // 26))
    # Above and beside the robot (up and to the right in the frame), clear of its arrow.
    beside = np.column_stack([positions + 0.045, np.full(positions.shape[0], ARROW_Z)])
    pixels = project(beside, view, projection, (width, height))
    picture = Image.fromarray(rgb)
    draw = ImageDraw.Draw(picture)
    for i, (u, v) in enumerate(pixels.tolist()):
        draw.text(
            (u, v), str(i + 1), fill="black", font=font, anchor="lb", stroke_width=2,
            stroke_fill="white",
        )  # fmt: skip
    draw.text((8, 6), caption, fill="white", font=font, stroke_width=2, stroke_fill="black")
    return np.asarray(picture)


def _passed_over(renderer: str, reasons: list[tuple[str, str]], used: str) -> None:
    names = {"osmesa": "OSMesa", "egl": "EGL", "tiny": "TinyRenderer"}
    why = "; ".join(f"{names[r]} is not available ({reason})" for r, reason in reasons)
    final = "PyBullet's TinyRenderer" if used == "tiny" else names[used]
    warnings.warn(f"renderer={renderer!r}: {why}; using {final}", RuntimeWarning, stacklevel=3)


def open_camera_scene(
    domain: Domain,
    n: int,
    size: tuple[int, int],
    renderer: Renderer,
    *,
    density: Density | None = None,
) -> CameraScene:
    """A `CameraScene` with the renderer asked for, or the next that works here.

    "tiny" is TinyRenderer; "osmesa" and "auto" try OSMesa, then EGL, then TinyRenderer; "egl"
    tries EGL, then TinyRenderer. Passing over one issues a `RuntimeWarning` (one line) that
    says why.
    """
    if renderer not in RENDERER_CHOICES:
        raise ValueError(f"renderer must be one of {RENDERER_CHOICES}, got {renderer!r}")
    order = {"auto": RENDERERS, "osmesa": RENDERERS, "egl": ("egl", "tiny"), "tiny": ("tiny",)}
    reasons: list[tuple[str, str]] = []
    for candidate in order[renderer]:
        if candidate != "tiny":
            ok, reason = osmesa_status() if candidate == "osmesa" else egl_status()
            if not ok:
                reasons.append((candidate, reason))
                continue
        try:
            scene = CameraScene(domain, n, size, renderer=candidate, density=density)
        except (OSMesaUnavailable, RuntimeError) as exc:
            if candidate == "tiny":
                raise
            reasons.append((candidate, str(exc)))
            continue
        if reasons:
            _passed_over(renderer, reasons, candidate)
        return scene
    raise AssertionError("unreachable: TinyRenderer is always tried last")


@dataclass(frozen=True)
class CameraVideo:
    """What `write_camera_video` wrote: ``frames``, the ``renderer`` used ("osmesa", "egl",
    "tiny") and, for OpenGL renderers, its ``gl`` vendor, renderer and version strings."""

    frames: int
    renderer: str
    gl: dict[str, str] | None = None


def cell_lines(
    positions: FloatArray,
    kind: str,
    weights: FloatArray | None,
    domain: Domain,
    grid: GridPartitioner | None,
) -> FloatArray:
    """The cells' boundaries at ``positions`` ``(N, 2)`` as floor segments ``(K, 2, 2)``: exact
    outlines when ``grid`` is None, else the label grid's staircase edges."""
    clipped = inside(positions, domain)
    if grid is None:
        loops = exact_loops(clipped, kind, weights, domain, max_step=OUTLINE_STEP)
        segments = [
            np.stack([loop, np.roll(loop, -1, axis=0)], axis=1) for cell in loops for loop in cell
        ]
        return np.concatenate(segments) if segments else np.zeros((0, 2, 2))
    labels = grid.partition(clipped, kind, weights, labels=True).labels
    if labels is None:  # the partitioner always returns labels when asked
        raise RuntimeError("the grid partitioner returned no labels")
    return grid_outline_segments(labels, domain)


def write_camera_video(
    path: str | os.PathLike[str],
    positions: ArrayLike,
    headings: ArrayLike,
    domain: Domain | Sequence[float] | None,
    *,
    fps: float = 30,
    every: int = 1,
    size: Sequence[int] = CAMERA_SIZE,
    renderer: Renderer = "auto",
    dt: float = TIME_STEP,
    numbers: bool = True,
    density: Density | object | None = None,
    kind: str | None = None,
    weights: ArrayLike | None = None,
    outlines: Literal["auto", "exact", "grid"] = "auto",
) -> CameraVideo:
    """3-D MP4 of a run rendered without a display; returns a `CameraVideo` (frames:
    ``len(range(0, T+1, every))``, the renderer used and its GL strings).

    Parameters
    ----------
    path : where the MP4 goes (its directory must exist).
    positions : (T+1, N, 2) robot positions, m.
    headings : (T+1, N) headings, rad, or None: the direction of motion (`headings_from_motion`;
        an ideal single-integrator run has no headings).
    domain : the arena (None: the Robotarium's).
    fps, every : as in `write_topdown_video`.
    size : (width, height) of the frames, even pixels.
    renderer : "osmesa" (Mesa's off-screen OpenGL), "egl" (PyBullet's EGL plugin), "tiny"
        (TinyRenderer) or "auto" (the first that works of OSMesa, EGL, TinyRenderer). One that
        does not work here falls back to the next with a `RuntimeWarning` naming the reason.
    dt : seconds per step, for the clock drawn on the frames.
    numbers : draw each robot's number (from 1) beside it, and the clock.
    density : shown on the floor (None: a plain floor).
    kind, weights : the cells whose boundaries the OSMesa renderer draws on the floor
        ("voronoi", "power" with the power weights, "mw" with the speeds; None: no cells).
    outlines : the cells' boundaries from the exact geometry ("exact"), the label grid
        ("grid") or "auto" (exact up to `EXACT_OUTLINE_ROBOTS` robots).
    """
    p, h = check_trajectory(positions, headings)
    if h is None:
        h = headings_from_motion(p)
    steps, n = p.shape[:2]
    fps = real("fps", fps, positive=True)
    every = count("every", every, positive=True)
    dt = real("dt", dt, positive=True)
    width, height = frame_size(size)
    if renderer not in RENDERER_CHOICES:
        raise ValueError(f"renderer must be one of {RENDERER_CHOICES}, got {renderer!r}")
    if outlines not in ("auto", "exact", "grid"):
        raise ValueError(f"outlines must be 'auto', 'exact' or 'grid', got {outlines!r}")
    d = Domain.from_any(domain)
    phi = None if density is None else as_density(density)
    w = None
    if kind is not None:
        kind = check_kind(kind, CELL_KINDS)
        w = check_figure_weights(kind, weights, n)
    indices = range(0, steps, every)
    with open_camera_scene(d, n, (width, height), renderer, density=phi) as scene:
        grid = None
        draw_cells = kind is not None and scene.renderer == "osmesa"
        if draw_cells and (outlines == "grid" or (outlines == "auto" and n > EXACT_OUTLINE_ROBOTS)):
            grid = GridPartitioner(d, phi if phi is not None else 1.0, (200, 320))
        with mp4_writer(path, fps) as writer:
            for k in indices:
                lines = cell_lines(p[k], kind, w, d, grid) if draw_cells and kind else None
                rgb = scene.render(p[k], h[k], lines=lines)
                if numbers:
                    caption = f"t = {k * dt:.2f} s"
                    rgb = annotate_frame(rgb, p[k], scene.view, scene.projection, caption)
                writer.append_data(rgb)
        return CameraVideo(len(indices), scene.renderer, scene.gl)
