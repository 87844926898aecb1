"""GRITSbots as rigid multibodies in PyBullet, each backend with its own physics server."""

from __future__ import annotations

import math
import os
import sys
import warnings

import numpy as np
import pybullet

from robotarium_sim.backends.kinematic import (
    check_initial_poses,
    check_wheel_speeds,
    discs_overlapping,
)
from robotarium_sim.constants import ROBOT_DIAMETER, TIME_STEP, WHEEL_RADIUS
from robotarium_sim.model import gritsbot_urdf

#: Substeps per control step: 0.033 s / 4 = 8.25 ms of physics per substep.
DEFAULT_SUBSTEPS = 4
#: Constraint-solver iterations per substep.
DEFAULT_SOLVER_ITERATIONS = 10
#: Bound on each wheel motor's torque, N m (about 2 N at the ground, 4x the robot's weight share).
DEFAULT_MOTOR_TORQUE = 0.03
GRAVITY = 9.81
#: Friction of the wheel-ground contact (the ground's coefficient is 1, PyBullet multiplies).
WHEEL_FRICTION = 1.2

# Joint indices in the URDF.
_LEFT, _RIGHT = 0, 1
# Collision groups: wheels touch only the ground; bodies and casters touch the ground and bodies.
_GROUND, _WHEEL, _BODY = 1, 2, 4
# Candidate pairs for touching_pairs: centres closer than this may be in contact.
_CANDIDATE_DISTANCE = ROBOT_DIAMETER + 0.01


def _display_available() -> bool:
    if sys.platform.startswith("linux"):
        return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    return True


class PyBulletBackend:
    """Robots simulated by PyBullet with velocity-controlled wheels.

    Each instance owns a private physics server (``DIRECT`` unless ``gui`` is asked for and a
    display exists), so several backends coexist in one process and never touch PyBullet's
    default client. The physics is deterministic: fixed substeps, deterministic overlapping
    pairs, no sleeping.

    Parameters
    ----------
    initial_poses : numpy.ndarray, shape (3, N)
        Rows ``[x; y; theta]``; the pose point is the midpoint of the wheel axle on the ground.
    time_step : float
        Seconds of simulated time per :meth:`step`.
    substeps : int
        Physics steps per :meth:`step`, each ``time_step / substeps`` long.
    solver_iterations : int
        Constraint-solver iterations per physics step.
    motor_torque : float
        Bound on each wheel motor's torque, N m.
    gui : bool
        Open PyBullet's viewer. Falls back to ``DIRECT`` with a warning when no display exists.
    """

    def __init__(
        self,
        initial_poses: np.ndarray,
        *,
        time_step: float = TIME_STEP,
        substeps: int = DEFAULT_SUBSTEPS,
        solver_iterations: int = DEFAULT_SOLVER_ITERATIONS,
        motor_torque: float = DEFAULT_MOTOR_TORQUE,
        gui: bool = False,
    ) -> None:
        self._client: int | None = None
        poses = check_initial_poses(initial_poses)
        if not (math.isfinite(time_step) and time_step > 0):
            raise ValueError(f"time_step must be a positive number of seconds, got {time_step}")
        if int(substeps) != substeps or substeps < 1:
            raise ValueError(f"substeps must be a positive integer, got {substeps}")
        if int(solver_iterations) != solver_iterations or solver_iterations < 1:
            raise ValueError(
                f"solver_iterations must be a positive integer, got {solver_iterations}"
            )
        if not (math.isfinite(motor_torque) and motor_torque > 0):
            raise ValueError(f"motor_torque must be positive, got {motor_torque}")

        self.number_of_robots: int = poses.shape[1]
        self.time_step: float = float(time_step)
        self.substeps: int = int(substeps)
        self.solver_iterations: int = int(solver_iterations)
        self.motor_torque: float = float(motor_torque)
        self.gui: bool = False

        self._client = self._connect(gui)
        cid = self._client
        pybullet.resetSimulation(physicsClientId=cid)
        pybullet.setPhysicsEngineParameter(
            fixedTimeStep=self.time_step / self.substeps,
            numSubSteps=0,
            numSolverIterations=self.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=cid,
        )
        pybullet.setGravity(0.0, 0.0, -GRAVITY, physicsClientId=cid)
        if self.gui:
            pybullet.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 0, physicsClientId=cid)

        self._ground = self._make_ground(cid)
        self._robots = self._load_robots(cid, poses)
        # Centre of mass in the base link's frame (all robots share the model).
        self._com_offset = tuple(
            pybullet.getDynamicsInfo(self._robots[0], -1, physicsClientId=cid)[3]
        )
        self._joints = [_LEFT, _RIGHT]
        self._forces = [self.motor_torque, self.motor_torque]
        if self.gui:
            pybullet.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 1, physicsClientId=cid)
        self._hold_still()

    # -- construction -----------------------------------------------------------------------

    def _connect(self, gui: bool) -> int:
        if gui:
            if _display_available():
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
                        self.gui = True
                        return cid
            else:
                warnings.warn(
                    "gui=True but no display is available; using PyBullet DIRECT",
                    RuntimeWarning,
                    stacklevel=3,
                )
        cid = pybullet.connect(pybullet.DIRECT)
        if cid < 0:
            raise RuntimeError("could not start a PyBullet physics server")
        return cid

    @staticmethod
    def _make_ground(cid: int) -> int:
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
        pybullet.changeDynamics(
            ground,
            -1,
            lateralFriction=1.0,
            rollingFriction=0.0,
            spinningFriction=0.0,
            restitution=0.0,
            physicsClientId=cid,
        )
        pybullet.setCollisionFilterGroupMask(
            ground, -1, _GROUND, _WHEEL | _BODY, physicsClientId=cid
        )
        return ground

    def _load_robots(self, cid: int, poses: np.ndarray) -> list[int]:
        urdf = gritsbot_urdf()
        flags = pybullet.URDF_ENABLE_CACHED_GRAPHICS_SHAPES | pybullet.URDF_USE_INERTIA_FROM_FILE
        robots = []
        for x, y, theta in poses.T:
            body = pybullet.loadURDF(
                urdf,
                basePosition=[x, y, WHEEL_RADIUS],
                baseOrientation=pybullet.getQuaternionFromEuler([0.0, 0.0, theta]),
                flags=flags,
                physicsClientId=cid,
            )
            pybullet.changeDynamics(
                body,
                -1,
                activationState=pybullet.ACTIVATION_STATE_DISABLE_SLEEPING,
                physicsClientId=cid,
            )
            pybullet.setCollisionFilterGroupMask(
                body, -1, _BODY, _GROUND | _BODY, physicsClientId=cid
            )
            for joint in (_LEFT, _RIGHT):
                pybullet.changeDynamics(
                    body,
                    joint,
                    lateralFriction=WHEEL_FRICTION,
                    rollingFriction=0.0,
                    spinningFriction=0.0,
                    physicsClientId=cid,
                )
                pybullet.setCollisionFilterGroupMask(
                    body, joint, _WHEEL, _GROUND, physicsClientId=cid
                )
            robots.append(body)
        return robots

    def _hold_still(self) -> None:
        self._apply(np.zeros((2, self.number_of_robots)))

    # -- Backend protocol ---------------------------------------------------------------------

    def _apply(self, speeds: np.ndarray) -> None:
        cid = self._client
        control = pybullet.VELOCITY_CONTROL
        joints, forces = self._joints, self._forces
        for body, left, right in zip(
            self._robots, speeds[0].tolist(), speeds[1].tolist(), strict=True
        ):
            pybullet.setJointMotorControlArray(
                body,
                joints,
                control,
                targetVelocities=[left, right],
                forces=forces,
                physicsClientId=cid,
            )

    def step(self, wheel_speeds: np.ndarray) -> None:
        """Advance one control step.

        Parameters
        ----------
        wheel_speeds : numpy.ndarray, shape (2, N)
            Rows ``[left; right]`` in rad/s, held for the whole step.
        """
        self._require_open()
        speeds = check_wheel_speeds(wheel_speeds, self.number_of_robots)
        self._apply(speeds)
        cid = self._client
        for _ in range(self.substeps):
            pybullet.stepSimulation(physicsClientId=cid)

    def poses(self) -> np.ndarray:
        """Poses ``(3, N)`` ``[x; y; theta]`` read from the bodies, theta in ``(-pi, pi]``."""
        self._require_open()
        cid = self._client
        get = pybullet.getBasePositionAndOrientation
        raw = np.array([sum(get(body, physicsClientId=cid), ()) for body in self._robots]).T
        x, y, z, qx, qy, qz, qw = raw
        # First column of the rotation matrix; its angle in the plane is the yaw, computed
        # directly from the quaternion (no Euler conversion).
        c0 = 1.0 - 2.0 * (qy * qy + qz * qz)
        c1 = 2.0 * (qx * qy + qw * qz)
        out = np.empty((3, self.number_of_robots))
        out[2] = np.arctan2(c1, c0)
        ox, oy, oz = self._com_offset
        if ox == 0.0 and oy == 0.0 and oz == 0.0:
            out[0], out[1] = x, y
        else:
            # PyBullet reports the centre of mass; the pose point is the base link's origin.
            c2 = 2.0 * (qx * qz - qw * qy)
            r01 = 2.0 * (qx * qy - qw * qz)
            r02 = 2.0 * (qx * qz + qw * qy)
            r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
            r12 = 2.0 * (qy * qz - qw * qx)
            out[0] = x - (c0 * ox + r01 * oy + r02 * oz)
            out[1] = y - (c1 * ox + r11 * oy + r12 * oz)
            del c2
        return out

    def touching_pairs(self) -> np.ndarray:
        """Pairs ``(K, 2)``, ``i < j``, of robots whose bodies are in PyBullet's contact list
        with a contact distance ``<= 0``."""
        self._require_open()
        cid = self._client
        # Only robots whose centres are near can touch; asking PyBullet for all N^2 pairs is slow.
        candidates = discs_overlapping(self.poses()[:2], _CANDIDATE_DISTANCE)
        found = []
        for i, j in candidates.tolist():
            points = pybullet.getContactPoints(
                self._robots[i], self._robots[j], physicsClientId=cid
            )
            if any(point[8] <= 0.0 for point in points):
                found.append((i, j))
        return np.array(found, dtype=np.int64).reshape(-1, 2)

    def close(self) -> None:
        """Disconnect the physics server. Safe to call more than once."""
        cid, self._client = getattr(self, "_client", None), None
        if cid is None:
            return
        # At interpreter shutdown the module may already be torn down.
        if pybullet is not None and pybullet.isConnected(physicsClientId=cid):
            pybullet.disconnect(physicsClientId=cid)

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:  # never raise from a finaliser
            pass

    def __enter__(self) -> PyBulletBackend:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def _require_open(self) -> None:
        if self._client is None:
            raise RuntimeError("this PyBulletBackend is closed")
