"""The PyBullet scene of the 3-D video (`CameraScene`): the arena's floor and low walls, the
GRITSbot URDF for each robot with a heading arrow on top, in a private ``DIRECT`` client, drawn
through one renderer (OSMesa, EGL or TinyRenderer) by the camera of
:mod:`~robotarium_experiments.video.camera_view`; the density image laid on its floor. Re-exported
by :mod:`robotarium_experiments.video.camera`, which picks the renderer."""

from __future__ import annotations

import contextlib
import math
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import colormaps
from numpy.typing import NDArray
from PIL import Image

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import Density, as_density
from coverage_policies.domain import Domain
from robotarium_experiments.figures import density_image, robot_colors
from robotarium_experiments.video.camera_view import (
    ARROW_COLOR,
    ARROW_OUTLINE,
    ARROW_THICKNESS,
    ARROW_Z,
    TINY_PIXEL_OFFSET,
    WALL_HEIGHT,
    WALL_THICKNESS,
    base_placement,
    camera_matrices,
)
from robotarium_experiments.video.egl import (
    EGL_PLUGIN_MODULE,
    EGL_PLUGIN_NAME,
    egl_info,
    egl_plugin_path,
    quiet_fds,
)
from robotarium_experiments.video.gl_scene import GLSceneRenderer
from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.model import gritsbot_urdf

#: The renderers a scene can use.
RENDERERS: tuple[str, ...] = ("osmesa", "egl", "tiny")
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
#: Cell boundary lines: height over the floor (m), width (pixels at 640 x 400) and colour.
CELL_LINE_Z = 0.002
CELL_LINE_WIDTH = 1.6
CELL_LINE_COLOR = (0.06, 0.06, 0.1, 0.85)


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
        image = self._camera_image(flags=pybullet.ER_NO_SEGMENTATION_MASK)
        return np.asarray(image[2], dtype=np.uint8).reshape(height, width, 4)

    def segmentation(self, positions: FloatArray, headings: FloatArray) -> NDArray[np.int64]:
        """Body id of each pixel ``(height, width)`` (-1: none) with the robots at
        ``positions`` ``(N, 2)`` and ``headings`` ``(N,)``, by this scene's renderer; for
        checks."""
        self.place(positions, headings)
        width, height = self.size
        if self._gl is not None:
            return self._gl.segmentation(self.view, self.projection)
        image = self._camera_image()
        return np.asarray(image[4], dtype=np.int64).reshape(height, width)

    def _camera_image(self, **flags: int) -> Any:
        """PyBullet's ``getCameraImage`` of the scene by its renderer (EGL or TinyRenderer)."""
        width, height = self.size
        # The EGL plugin prints GL details on its first renders.
        with quiet_fds(1) if self._plugin is not None else contextlib.nullcontext():
            return pybullet.getCameraImage(
                width,
                height,
                viewMatrix=self.view,
                projectionMatrix=self.projection,
                renderer=self._flag,
                **flags,
                shadow=0,
                physicsClientId=self._require(),
                **LIGHT,
            )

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
