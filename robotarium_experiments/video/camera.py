"""The 3-D video of a run rendered by PyBullet in a private ``DIRECT`` client: the arena's
floor and low walls, the GRITSbot URDF reset to each frame's poses (`CameraScene`), numbers and
clock drawn on with Pillow, `write_camera_video`.

TinyRenderer (CPU, always there) or the EGL plugin (`egl`); without a GPU EGL runs on Mesa's
software rasteriser and on a 2-core machine is no faster than TinyRenderer at 640 x 400.
"""

from __future__ import annotations

import contextlib
import math
import os
import tempfile
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import ArrayLike, NDArray
from PIL import Image, ImageDraw

from coverage_policies.domain import Domain
from robotarium_experiments.figures import robot_colors
from robotarium_experiments.video.checks import (
    _check_int,
    _check_positive,
    _check_size,
    _check_trajectory,
)
from robotarium_experiments.video.egl import (
    _EGL_PLUGIN_MODULE,
    _EGL_PLUGIN_NAME,
    _egl_plugin_path,
    _quiet,
    egl_status,
)
from robotarium_experiments.video.encoding import mp4_writer
from robotarium_experiments.video.frames import headings_from_motion, label_font
from robotarium_sim.backends.pybullet_backend import REST_PENETRATION
from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.constants import TIME_STEP, WHEEL_RADIUS
from robotarium_sim.model import gritsbot_urdf

FloatArray = NDArray[np.float64]
Renderer = Literal["auto", "tiny", "egl"]

#: Camera video frame size, (width, height) pixels.
CAMERA_SIZE: tuple[int, int] = (640, 400)
#: Arena walls of the camera view: height and thickness, m.
WALL_HEIGHT = 0.05
WALL_THICKNESS = 0.03
#: Camera: vertical field of view (degrees); the eye sits this many arena heights behind the
#: arena's centre (towards -y) and this many above the floor, looking at its centre.
CAMERA_FOV = 40.0
CAMERA_BACK = 1.0
CAMERA_UP = 1.55
#: Light of both renderers (direction towards the light; no specular highlight on the floor).
LIGHT: dict[str, Any] = {
    "lightDirection": [0.5, -1.0, 2.0],
    "lightAmbientCoeff": 0.6,
    "lightDiffuseCoeff": 0.45,
    "lightSpecularCoeff": 0.0,
}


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


def camera_matrices(
    domain: Domain, size: tuple[int, int]
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """PyBullet view and projection matrices of the camera behind the arena's lower edge,
    looking down at its centre."""
    xm = 0.5 * (domain.xmin + domain.xmax)
    ym = 0.5 * (domain.ymin + domain.ymax)
    eye = [xm, ym - CAMERA_BACK * domain.height, CAMERA_UP * domain.height]
    view = pybullet.computeViewMatrix(eye, [xm, ym, 0.0], [0.0, 0.0, 1.0])
    width, height = size
    far = 4.0 * math.hypot(domain.width, domain.height) + eye[2]
    projection = pybullet.computeProjectionMatrixFOV(CAMERA_FOV, width / height, 0.05, far)
    return tuple(view), tuple(projection)


def project(
    points: FloatArray, view: Sequence[float], projection: Sequence[float], size: tuple[int, int]
) -> FloatArray:
    """Pixel coordinates ``(K, 2)`` (x right, y down) of world points ``(K, 3)``."""
    # PyBullet's matrices are column-major 4 x 4.
    v = np.asarray(view, dtype=float).reshape(4, 4).T
    pr = np.asarray(projection, dtype=float).reshape(4, 4).T
    clip = np.column_stack([points, np.ones(points.shape[0])]) @ (pr @ v).T
    ndc = clip[:, :2] / clip[:, 3:4]
    width, height = size
    return np.column_stack([(ndc[:, 0] + 1) * 0.5 * width, (1 - ndc[:, 1]) * 0.5 * height])


class CameraScene:
    """The arena and ``n`` GRITSbots in a private PyBullet ``DIRECT`` client, rendered by a
    fixed camera.

    Every body has an explicit visual, the first ones boxes, and with EGL the plugin is loaded
    before any body exists and its shadows are off: on this pybullet (3.2.7) the EGL plugin
    crashes the process on a body without a visual shape (a bare plane) or on a mesh visual
    created first, renders nothing for bodies created before it, and its shadow map streaks
    the floor.

    Parameters
    ----------
    domain : the arena.
    n : number of robots.
    size : (width, height) of the frames.
    egl : render with the EGL plugin (the caller checked `egl_status`) instead of
        TinyRenderer. RuntimeError if the plugin does not load.
    quiet : silence what the EGL plugin prints while it loads.
    """

    def __init__(
        self, domain: Domain, n: int, size: tuple[int, int], *, egl: bool, quiet: bool = True
    ) -> None:
        self.size = size
        self.domain = domain
        self.renderer = "egl" if egl else "tiny"
        self._plugin: int | None = None
        cid = pybullet.connect(pybullet.DIRECT)
        if cid < 0:
            raise RuntimeError("could not start a PyBullet server for the camera view")
        self._client: int | None = cid
        try:
            if egl:
                plugin_path = _egl_plugin_path()
                if plugin_path is None:
                    raise RuntimeError(f"this pybullet has no {_EGL_PLUGIN_MODULE} plugin")
                with _quiet(1, 2) if quiet else contextlib.nullcontext():
                    plugin = pybullet.loadPlugin(plugin_path, _EGL_PLUGIN_NAME, physicsClientId=cid)
                if plugin < 0:
                    raise RuntimeError(f"loading the EGL plugin returned {plugin}")
                self._plugin = plugin
                pybullet.configureDebugVisualizer(
                    pybullet.COV_ENABLE_SHADOWS, 0, physicsClientId=cid
                )
            self._flag = pybullet.ER_BULLET_HARDWARE_OPENGL if egl else pybullet.ER_TINY_RENDERER
            self._build_arena(cid)
            self._robots, self._com = self._load_robots(cid, n)
            self.view, self.projection = camera_matrices(domain, size)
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

    def _build_arena(self, cid: int) -> None:
        """Four low walls, then the arena's surface: one upward-facing quad (a box's top face
        would be shaded by its corners' slanted normals in the EGL renderer) on the ground
        plane's collision shape."""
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
        with tempfile.TemporaryDirectory(prefix="robotarium-floor-") as folder:
            obj = Path(folder) / "floor.obj"
            obj.write_text(
                f"v {d.xmin!r} {d.ymin!r} 0\nv {d.xmax!r} {d.ymin!r} 0\n"
                f"v {d.xmax!r} {d.ymax!r} 0\nv {d.xmin!r} {d.ymax!r} 0\n"
                "vt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nvn 0 0 1\n"
                "f 1/1/1 2/2/1 3/3/1\nf 1/1/1 3/3/1 4/4/1\n"
            )
            floor = pybullet.createVisualShape(
                pybullet.GEOM_MESH,
                fileName=str(obj),
                rgbaColor=[0.93, 0.93, 0.9, 1.0],
                physicsClientId=cid,
            )
        plane = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=cid)
        pybullet.createMultiBody(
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

    def place(self, positions: FloatArray, headings: FloatArray) -> None:
        """Move the robots to ``positions`` ``(N, 2)`` with ``headings`` ``(N,)``."""
        cid = self._require()
        for body, (x, y), theta in zip(
            self._robots, positions.tolist(), headings.tolist(), strict=True
        ):
            position, orientation = base_placement((x, y, theta), self._com)
            pybullet.resetBasePositionAndOrientation(
                body, position, orientation, physicsClientId=cid
            )

    def render(self, positions: FloatArray, headings: FloatArray) -> NDArray[np.uint8]:
        """RGBA image ``(height, width, 4)`` (opaque) of the robots at ``positions`` ``(N, 2)``
        with ``headings`` ``(N,)``."""
        self.place(positions, headings)
        width, height = self.size
        # The EGL plugin prints GL details on its first renders.
        with _quiet(1) if self._plugin is not None else contextlib.nullcontext():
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
        """Unload the plugin and disconnect the client. Safe to call more than once."""
        cid, self._client = self._client, None
        if cid is None:
            return
        with _quiet(1, 2):
            if self._plugin is not None:
                pybullet.unloadPlugin(self._plugin, physicsClientId=cid)
            if pybullet.isConnected(physicsClientId=cid):
                pybullet.disconnect(physicsClientId=cid)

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
    font = label_font(max(10, height // 24))
    above = np.column_stack([positions, np.full(positions.shape[0], 0.14)])
    pixels = project(above, view, projection, (width, height))
    picture = Image.fromarray(rgb)
    draw = ImageDraw.Draw(picture)
    for i, (u, v) in enumerate(pixels.tolist()):
        draw.text(
            (u, v), str(i + 1), fill="black", font=font, anchor="mb", stroke_width=2,
            stroke_fill="white",
        )  # fmt: skip
    draw.text((8, 6), caption, fill="white", font=font, stroke_width=2, stroke_fill="black")
    return np.asarray(picture)


def open_camera_scene(
    domain: Domain, n: int, size: tuple[int, int], renderer: Renderer
) -> CameraScene:
    """A `CameraScene` with the renderer asked for: "tiny"; "egl" or "auto" use EGL when it
    works here, else TinyRenderer with a `RuntimeWarning` that says why."""
    if renderer not in ("auto", "tiny", "egl"):
        raise ValueError(f"renderer must be 'auto', 'tiny' or 'egl', got {renderer!r}")
    if renderer != "tiny":
        ok, reason = egl_status()
        if ok:
            try:
                return CameraScene(domain, n, size, egl=True)
            except RuntimeError as exc:
                reason = str(exc)
        warnings.warn(
            f"renderer={renderer!r}: EGL is not available ({reason}); using PyBullet's "
            "TinyRenderer",
            RuntimeWarning,
            stacklevel=3,
        )
    return CameraScene(domain, n, size, egl=False)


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
) -> tuple[int, str]:
    """3-D MP4 of a run rendered by PyBullet without a display.

    Returns ``(frames, renderer)``: ``len(range(0, T+1, every))`` and the renderer used,
    "tiny" or "egl".

    Parameters
    ----------
    path : where the MP4 goes (its directory must exist).
    positions : (T+1, N, 2) robot positions, m.
    headings : (T+1, N) headings, rad, or None: the direction of motion (`headings_from_motion`;
        an ideal single-integrator run has no headings).
    domain : the arena (None: the Robotarium's).
    fps, every : as in `write_topdown_video`.
    size : (width, height) of the frames, even pixels.
    renderer : "tiny" (TinyRenderer, CPU), "egl" (the EGL plugin) or "auto" (EGL when it
        works here). "egl" and "auto" fall back to TinyRenderer with a `RuntimeWarning` naming
        the reason when EGL does not work.
    dt : seconds per step, for the clock drawn on the frames.
    numbers : draw each robot's number (from 1) above it, and the clock.
    """
    p, h = _check_trajectory(positions, headings)
    if h is None:
        h = headings_from_motion(p)
    steps, n = p.shape[:2]
    fps = _check_positive(fps, "fps")
    every = _check_int(every, "every", 1)
    dt = _check_positive(dt, "dt")
    width, height = _check_size(size)
    if renderer not in ("auto", "tiny", "egl"):
        raise ValueError(f"renderer must be 'auto', 'tiny' or 'egl', got {renderer!r}")
    indices = range(0, steps, every)
    with open_camera_scene(Domain.from_any(domain), n, (width, height), renderer) as scene:
        with mp4_writer(path, fps) as writer:
            for k in indices:
                rgb = scene.render(p[k], h[k])
                if numbers:
                    caption = f"t = {k * dt:.2f} s"
                    rgb = annotate_frame(rgb, p[k], scene.view, scene.projection, caption)
                writer.append_data(rgb)
        used = scene.renderer
    return len(indices), used
