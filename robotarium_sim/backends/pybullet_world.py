"""The PyBullet world of :class:`~robotarium_sim.backends.pybullet_backend.PyBulletBackend`:
the physics server, the engine settings, the ground plane and the wheels' ground sphere, the
robots loaded from their URDF, obstacle boxes, and the collision groups that keep them apart (the
module notes of :mod:`~robotarium_sim.backends.pybullet_backend` say why each setting is what it
is)."""

from __future__ import annotations

import math
import os
import sys
import warnings

import numpy as np

from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.model import urdf_path
from robotarium_sim.robots import RobotSpec

#: m/s^2.
GRAVITY = 9.81
#: Friction of the ground; PyBullet multiplies it with each link's (wheels 1.2, body 0).
GROUND_FRICTION = 1.0
#: Engine settings besides time step and iterations; see the backend's module notes.
ENGINE_PARAMETERS: dict[str, float] = {
    "contactBreakingThreshold": 0.001,
    "solverResidualThreshold": 0.0,
    "enableConeFriction": 0,
    "deterministicOverlappingPairs": 1,
}
URDF_FLAGS = (
    pybullet.URDF_ENABLE_CACHED_GRAPHICS_SHAPES
    | pybullet.URDF_USE_INERTIA_FROM_FILE
    | pybullet.URDF_USE_IMPLICIT_CYLINDER
)
#: Joint names of the wheels in the URDF, left first.
WHEEL_JOINTS = ("left_wheel_joint", "right_wheel_joint")
#: Radius of the sphere the wheels roll on, m (see the backend's module notes).
WHEEL_GROUND_RADIUS = 1.0e7
#: How deep a wheel sinks into its ground at rest, m; robots are placed there, so that their
#: first contact exists from the first substep (a sphere touching at exactly zero distance
#: makes none, and the robot would fall 2.6 mm before it lands).
REST_PENETRATION = 1.0e-5
#: Obstacles are boxes this thick (m) and tall, centred on their segment; robots' bodies hit
#: their faces, and rays that hit a face are measured on to the segment itself.
OBSTACLE_THICKNESS = 0.01
OBSTACLE_HEIGHT = 0.15

#: Collision groups: wheels touch only their ground sphere; bodies and casters touch the plane
#: and other bodies.
GROUND_GROUP, WHEEL_GROUP, BODY_GROUP, WHEEL_GROUND_GROUP = 1, 2, 4, 8
#: Obstacles touch bodies only (a bit of their own, clear of the ground groups). A ray's own
#: group is Bullet's default (1), which an object's mask must contain for the ray to see it.
OBSTACLE_GROUP = 16
RAY_GROUP = 1


def display_available() -> bool:
    """Whether a GUI could open here (on Linux: ``DISPLAY`` or ``WAYLAND_DISPLAY`` is set)."""
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


def connect(gui: bool) -> tuple[int, bool]:
    """A new physics server: ``(client id, whether the viewer opened)``. ``gui`` falls back to
    ``DIRECT`` with a `RuntimeWarning` (attributed to the backend's caller) when no viewer
    opens."""
    if gui:
        if display_available():
            try:
                cid = pybullet.connect(pybullet.GUI)
            except pybullet.error as exc:
                warnings.warn(
                    f"gui=True but PyBullet's viewer did not open ({exc}); using DIRECT",
                    RuntimeWarning,
                    stacklevel=3,
                )
            else:
                if cid >= 0:
                    return cid, True
        else:
            warnings.warn(
                "gui=True but no display is available; using PyBullet DIRECT",
                RuntimeWarning,
                stacklevel=3,
            )
    cid = pybullet.connect(pybullet.DIRECT)
    if cid < 0:
        raise RuntimeError("could not start a PyBullet physics server")
    return cid, False


def configure_engine(cid: int, time_step: float, substeps: int, solver_iterations: int) -> None:
    """An empty world with gravity, stepped ``substeps`` times per control step of
    ``time_step`` by :data:`ENGINE_PARAMETERS`."""
    pybullet.resetSimulation(physicsClientId=cid)
    # Substeps are stepped one by one (numSubSteps=0), so each control step advances the
    # physics by exactly substeps * fixedTimeStep.
    pybullet.setPhysicsEngineParameter(
        fixedTimeStep=time_step / substeps,
        numSubSteps=0,
        numSolverIterations=solver_iterations,
        physicsClientId=cid,
        **ENGINE_PARAMETERS,
    )
    pybullet.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=cid)


def _static_ground(cid: int, body: int, group: int, mask: int) -> int:
    """``body`` with the ground's friction, no rolling, spinning or bounce, in ``group``."""
    pybullet.changeDynamics(
        body,
        -1,
        lateralFriction=GROUND_FRICTION,
        rollingFriction=0.0,
        spinningFriction=0.0,
        restitution=0.0,
        physicsClientId=cid,
    )
    pybullet.setCollisionFilterGroupMask(body, -1, group, mask, physicsClientId=cid)
    return body


def make_ground(cid: int) -> int:
    """The plane bodies and casters stand on, drawn as a thin light-grey box."""
    shape = pybullet.createCollisionShape(pybullet.GEOM_PLANE, physicsClientId=cid)
    visual = pybullet.createVisualShape(
        pybullet.GEOM_BOX,
        halfExtents=[2.0, 1.4, 0.0005],
        rgbaColor=[0.92, 0.92, 0.92, 1.0],
        visualFramePosition=[0.0, 0.0, -0.0005],
        physicsClientId=cid,
    )
    ground = pybullet.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=shape,
        baseVisualShapeIndex=visual,
        physicsClientId=cid,
    )
    return _static_ground(cid, ground, GROUND_GROUP, BODY_GROUP)


def make_wheel_ground(cid: int) -> int:
    """The sphere the wheels roll on, its top at z = 0 (see the backend's module notes)."""
    shape = pybullet.createCollisionShape(
        pybullet.GEOM_SPHERE, radius=WHEEL_GROUND_RADIUS, physicsClientId=cid
    )
    ground = pybullet.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=shape,
        basePosition=[0.0, 0.0, -WHEEL_GROUND_RADIUS],
        physicsClientId=cid,
    )
    return _static_ground(cid, ground, WHEEL_GROUND_GROUP, WHEEL_GROUP)


def load_robots(cid: int, poses: np.ndarray, robot: RobotSpec) -> list[int]:
    """One body per pose ``(3, N)`` from ``robot``'s URDF, the wheels sunk to their resting
    depth, never sleeping, their bodies in the body group."""
    urdf = str(urdf_path(robot.urdf))
    robots = []
    for x, y, theta in poses.T.tolist():
        body = pybullet.loadURDF(
            urdf,
            basePosition=[x, y, robot.wheel_radius - REST_PENETRATION],
            baseOrientation=pybullet.getQuaternionFromEuler([0.0, 0.0, theta]),
            flags=URDF_FLAGS,
            physicsClientId=cid,
        )
        # A sleeping body would ignore new wheel targets.
        pybullet.changeDynamics(
            body,
            -1,
            activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
            physicsClientId=cid,
        )
        pybullet.setCollisionFilterGroupMask(
            body, -1, BODY_GROUP, GROUND_GROUP | BODY_GROUP, physicsClientId=cid
        )
        robots.append(body)
    return robots


def wheel_joint_indices(cid: int, body: int) -> list[int]:
    """The joint indices of :data:`WHEEL_JOINTS` in ``body``, left first."""
    names = [
        pybullet.getJointInfo(body, j, physicsClientId=cid)[1].decode()
        for j in range(pybullet.getNumJoints(body, physicsClientId=cid))
    ]
    return [names.index(name) for name in WHEEL_JOINTS]


def obstacle_box(cid: int, a: np.ndarray, b: np.ndarray, solid: bool) -> int | None:
    """A static box :data:`OBSTACLE_THICKNESS` thick and :data:`OBSTACLE_HEIGHT` tall centred on
    the segment ``a``-``b`` (``None`` for a segment of zero length); rays see it, robot bodies
    collide with it if ``solid``."""
    span = float(np.hypot(*(b - a)))
    if not span > 1e-9:
        return None
    half = [0.5 * span, 0.5 * OBSTACLE_THICKNESS, 0.5 * OBSTACLE_HEIGHT]
    middle = 0.5 * (a + b)
    yaw = math.atan2(b[1] - a[1], b[0] - a[0])
    body = pybullet.createMultiBody(
        baseMass=0.0,
        baseCollisionShapeIndex=pybullet.createCollisionShape(
            pybullet.GEOM_BOX, halfExtents=half, physicsClientId=cid
        ),
        baseVisualShapeIndex=pybullet.createVisualShape(
            pybullet.GEOM_BOX,
            halfExtents=half,
            rgbaColor=[0.5, 0.5, 0.5, 1.0],
            physicsClientId=cid,
        ),
        basePosition=[middle[0], middle[1], 0.5 * OBSTACLE_HEIGHT],
        baseOrientation=pybullet.getQuaternionFromEuler([0.0, 0.0, yaw]),
        physicsClientId=cid,
    )
    pybullet.changeDynamics(body, -1, restitution=0.0, physicsClientId=cid)
    mask = (BODY_GROUP | RAY_GROUP) if solid else RAY_GROUP
    pybullet.setCollisionFilterGroupMask(body, -1, OBSTACLE_GROUP, mask, physicsClientId=cid)
    return body
