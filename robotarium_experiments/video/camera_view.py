"""Where the camera of the 3-D video stands and what it sees: the scene's sizes (walls, the heading
arrows), the view and projection matrices that keep the arena in the frame, world points to
pixels, and where a GRITSbot's base goes for a pose (re-exported by
:mod:`robotarium_experiments.video.camera`)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from coverage_policies.array_types import FloatArray
from coverage_policies.domain import Domain
from robotarium_sim.backends.pybullet_backend import REST_PENETRATION
from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.constants import WHEEL_RADIUS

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
