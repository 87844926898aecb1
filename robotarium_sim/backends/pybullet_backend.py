"""GRITSbots as rigid multibodies in PyBullet, each backend with its own physics server.

Tuning, measured against :class:`~robotarium_sim.backends.kinematic.KinematicBackend` (the
exact unicycle) and on this project's 2-core machine:

- 2 substeps of 16.5 ms and 20 solver iterations track the unicycle to well under 1 % in
  distance and turn rate; the cost of a step is almost all per substep (solver iterations are
  cheap here because each robot has few contact rows).
- The solver always runs all its iterations (``solverResidualThreshold`` 0). Bullet's default
  stops once the residual is below 1e-7, which a wheel creeping at 1e-4 rad/s against a zero
  command already satisfies: robots at rest then turned by 1e-4 rad in 10 s (headings off the
  world axes, where the friction pyramid is not aligned with the wheels).
- The wheels roll on a sphere of radius 1e7 m instead of a plane (the plane stays for bodies
  and casters). Bullet keeps up to four old contact points per wheel on a plane; on a rolling
  sphere they sit off its bottom and, when a wheel reverses, hit the ground and throw the
  robot up by some 70 micrometres, after which a collision pass found no contact at all (the
  1 mm threshold below is not what Bullet applied to these wheels): the robot fell 2.6 mm
  through the ground for one substep and the recovery shifted its pose by tens of
  micrometres. Sphere-sphere contacts are made afresh
  every substep (one point, no stale ones); the sphere's surface is 0.2 um below a plane at
  the arena's corners.
- The body hangs between its wheels like a pendulum (see the URDF); unchecked, its rocking
  after a stop rolls the robot to and fro by a millimetre for many seconds. A damping torque
  against the body's pitch and roll rates (``tilt_damping``) stands for the casters and
  settles it within about a second; it leaves yaw and the wheels alone.
- A 1 mm contact-breaking threshold (Bullet's default is 20 mm, more than the wheel radius)
  drops stale points of the bodies' and casters' manifolds on the plane.
- Pyramid friction instead of the friction cone: cheaper, no measurable loss here.
- Wheels touch only their ground sphere; bodies and casters touch the plane and each other.

Measured at rest for 10 s (303 steps, headings 0, pi, -2, 1): poses move by 3e-9 m and 2e-8
rad; 1 s after a stop from 0.2 m/s, by 5e-7 m over the next 10 s.

The world (server, engine settings, grounds, URDF loading, obstacle boxes, collision groups) is
built by :mod:`~robotarium_sim.backends.pybullet_world`; the distance rays' batches and
corrections are :mod:`~robotarium_sim.backends.pybullet_rays`; the class here steps the physics
and answers the backend protocol's queries (poses, contacts, wheel angles, body motion, rays).
"""

from __future__ import annotations

import math

import numpy as np

from robotarium_sim.backends import pybullet_rays, pybullet_world
from robotarium_sim.backends.base import BodyMotion, RayHits, closed_error
from robotarium_sim.backends.kinematic import (
    check_initial_poses,
    check_wheel_speeds,
    discs_overlapping,
    wrap_angle,
)
from robotarium_sim.backends.pybullet_import import pybullet
from robotarium_sim.backends.pybullet_world import (
    BODY_GROUP,
    GROUND_GROUP,
    OBSTACLE_GROUP,
    WHEEL_GROUND_GROUP,
    WHEEL_GROUP,
)
from robotarium_sim.constants import TIME_STEP
from robotarium_sim.robots import RobotSpec, robot_spec
from robotarium_sim.sensors.geometry import segment_point_distances

#: Physics substeps per control step (0.033 s / 2 = 16.5 ms each).
DEFAULT_SUBSTEPS = 2
#: Constraint-solver iterations per substep (all of them are run; see the module notes).
DEFAULT_SOLVER_ITERATIONS = 20
#: Damping of the body's pitch and roll rates, N m s/rad: about critical for the rocking of the
#: hanging body on its wheels (some 10 rad/s), far inside the explicit-step stability bound.
DEFAULT_TILT_DAMPING = 0.005
#: Bound on each wheel motor's torque, N m: about 6 N at the ground, more than friction allows,
#: so wheel speed changes take a few milliseconds.
DEFAULT_MOTOR_TORQUE = 0.1
# Settings of the world (pybullet_world), importable from here as before.
OBSTACLE_HEIGHT = pybullet_world.OBSTACLE_HEIGHT
OBSTACLE_THICKNESS = pybullet_world.OBSTACLE_THICKNESS
REST_PENETRATION = pybullet_world.REST_PENETRATION
WHEEL_GROUND_RADIUS = pybullet_world.WHEEL_GROUND_RADIUS
# Pose points closer than this plus twice the collider offset are asked about contact; a body
# tilted onto a caster reaches a little beyond its radius.
_CANDIDATE_MARGIN = 0.02


class PyBulletBackend:
    """Robots simulated by PyBullet with velocity-controlled wheels.

    Each instance owns a private physics server (``DIRECT`` unless ``gui`` is asked for and a
    display exists) and passes its id to every PyBullet call, so several backends coexist in
    one process. The physics is deterministic: fixed substeps, deterministic overlapping pairs,
    no sleeping; the same inputs give bit-identical poses, in one process or across processes.
    Poses are read from PyBullet once per step, when first asked for.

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
    tilt_damping : float
        Damping of each body's pitch and roll rates, N m s/rad (0 turns it off: the body then
        rocks on its wheels after every stop).
    gui : bool
        Open PyBullet's viewer. Falls back to ``DIRECT`` with a warning when no display exists.
    robot : str or RobotSpec
        ``"gritsbot"`` (classic) or ``"gternal"`` (V2.0.0): which URDF is loaded.

    Attributes
    ----------
    number_of_robots, time_step, substeps, solver_iterations, motor_torque, tilt_damping
        As given.
    gui : bool
        Whether the viewer really opened.
    robot : RobotSpec
    """

    def __init__(
        self,
        initial_poses: np.ndarray,
        *,
        time_step: float = TIME_STEP,
        substeps: int = DEFAULT_SUBSTEPS,
        solver_iterations: int = DEFAULT_SOLVER_ITERATIONS,
        motor_torque: float = DEFAULT_MOTOR_TORQUE,
        tilt_damping: float = DEFAULT_TILT_DAMPING,
        gui: bool = False,
        robot: str | RobotSpec = "gritsbot",
    ) -> None:
        self._client: int | None = None
        self.robot: RobotSpec = robot_spec(robot)
        self._obstacle_bodies: list[int] = []
        self._obstacle_index: list[int] = []  # the segment each obstacle body stands for
        self._solid: list[bool] = []  # whether robots collide with each obstacle body
        self._segments = np.zeros((0, 2, 2))
        self._poses: np.ndarray | None = None  # read from PyBullet once per step, on demand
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
        if not (math.isfinite(tilt_damping) and tilt_damping >= 0):
            raise ValueError(f"tilt_damping must be zero or positive, got {tilt_damping}")

        self.number_of_robots: int = poses.shape[1]
        self.time_step: float = float(time_step)
        self.substeps: int = int(substeps)
        self.solver_iterations: int = int(solver_iterations)
        self.motor_torque: float = float(motor_torque)
        self.tilt_damping: float = float(tilt_damping)
        self.gui: bool = False

        self._client, self.gui = pybullet_world.connect(gui)
        try:
            self._build(poses)
        except BaseException:
            self.close()
            raise

    # -- construction -----------------------------------------------------------------------

    def _build(self, poses: np.ndarray) -> None:
        cid = self._client
        pybullet_world.configure_engine(cid, self.time_step, self.substeps, self.solver_iterations)
        if self.gui:
            pybullet.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 0, physicsClientId=cid)
        self._ground = pybullet_world.make_ground(cid)
        self._wheel_ground = pybullet_world.make_wheel_ground(cid)
        self._robots = pybullet_world.load_robots(cid, poses, self.robot)
        first = self._robots[0]
        self._joints = pybullet_world.wheel_joint_indices(cid, first)
        for body in self._robots:
            for joint in self._joints:
                pybullet.setCollisionFilterGroupMask(
                    body, joint, WHEEL_GROUP, WHEEL_GROUND_GROUP, physicsClientId=cid
                )
        # PyBullet reports a base at its centre of mass; this is where that sits in the base
        # link's frame, whose origin is the pose point (all robots share the model).
        self._com_offset = np.array(
            pybullet.getDynamicsInfo(first, -1, physicsClientId=cid)[3], dtype=np.float64
        )
        self._forces = [self.motor_torque, self.motor_torque]
        self._apply(np.zeros((2, self.number_of_robots)))
        if self.gui:
            pybullet.configureDebugVisualizer(pybullet.COV_ENABLE_RENDERING, 1, physicsClientId=cid)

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
        self._require_open("step")
        speeds = check_wheel_speeds(wheel_speeds, self.number_of_robots)
        self._apply(speeds)
        cid = self._client
        for _ in range(self.substeps):
            if self.tilt_damping:
                self._damp_tilt()
            pybullet.stepSimulation(physicsClientId=cid)
        self._poses = None

    def _damp_tilt(self) -> None:
        """Torque against each body's pitch and roll rates for the next substep (PyBullet
        clears external torques after every substep)."""
        cid, c = self._client, self.tilt_damping
        velocity, torque = pybullet.getBaseVelocity, pybullet.applyExternalTorque
        frame = pybullet.WORLD_FRAME
        for body in self._robots:
            # The horizontal part of the angular velocity is the tilt rate for a body that is
            # nearly level; its vertical part (the turn) is the wheels' business.
            wx, wy, _ = velocity(body, physicsClientId=cid)[1]
            torque(body, -1, (-c * wx, -c * wy, 0.0), frame, physicsClientId=cid)

    def poses(self) -> np.ndarray:
        """Poses ``(3, N)`` ``[x; y; theta]`` read from the bodies, theta in ``(-pi, pi]``."""
        self._require_open("poses")
        if self._poses is None:
            self._poses = self._read_poses()
        return self._poses.copy()

    def _read_poses(self) -> np.ndarray:
        cid = self._client
        get = pybullet.getBasePositionAndOrientation
        rows = []
        for body in self._robots:
            position, orientation = get(body, physicsClientId=cid)
            rows.append((*position, *orientation))
        x, y, _, qx, qy, qz, qw = np.array(rows).T
        # Rows 0 and 1 of the rotation matrix, straight from the quaternion; the yaw is the
        # heading of its first column (no Euler conversion).
        r00 = 1.0 - 2.0 * (qy * qy + qz * qz)
        r10 = 2.0 * (qx * qy + qw * qz)
        r01 = 2.0 * (qx * qy - qw * qz)
        r11 = 1.0 - 2.0 * (qx * qx + qz * qz)
        r02 = 2.0 * (qx * qz + qw * qy)
        r12 = 2.0 * (qy * qz - qw * qx)
        ox, oy, oz = self._com_offset
        out = np.empty((3, self.number_of_robots))
        out[0] = x - (r00 * ox + r01 * oy + r02 * oz)
        out[1] = y - (r10 * ox + r11 * oy + r12 * oz)
        out[2] = wrap_angle(np.arctan2(r10, r00))
        return out

    def touching_pairs(self) -> np.ndarray:
        """Pairs ``(K, 2)``, ``i < j``, of robots whose bodies are in PyBullet's contact list
        with a contact distance ``<= 0``."""
        self._require_open("touching_pairs")
        cid = self._client
        # Only robots whose centres are near can touch; asking PyBullet for all N^2 pairs is slow.
        if self._poses is None:
            self._poses = self._read_poses()
        reach = self.robot.diameter + 2.0 * self.robot.collider_offset + _CANDIDATE_MARGIN
        candidates = discs_overlapping(self._poses[:2], reach)
        found = []
        for i, j in candidates.tolist():
            points = pybullet.getContactPoints(
                self._robots[i], self._robots[j], physicsClientId=cid
            )
            if any(point[8] <= 0.0 for point in points):
                found.append((i, j))
        return np.array(found, dtype=np.int64).reshape(-1, 2)

    # -- sensor support -----------------------------------------------------------------------

    def wheel_angles(self) -> np.ndarray:
        """The wheel joints' angles, rad, ``(2, N)`` ``[left; right]``; they start at 0."""
        self._require_open("wheel_angles")
        cid, joints, get = self._client, self._joints, pybullet.getJointStates
        angles = [
            [state[0] for state in get(body, joints, physicsClientId=cid)] for body in self._robots
        ]
        return np.array(angles, dtype=np.float64).T

    def body_motion(self) -> BodyMotion:
        """The bases' poses and velocities, read from PyBullet (which reports them at the
        centre of mass) and moved to the body frame's origin, the axle midpoint."""
        self._require_open("body_motion")
        cid = self._client
        rows = []
        for body in self._robots:
            position, orientation = pybullet.getBasePositionAndOrientation(
                body, physicsClientId=cid
            )
            linear, angular = pybullet.getBaseVelocity(body, physicsClientId=cid)
            rows.append((*position, *orientation, *linear, *angular))
        data = np.array(rows, dtype=np.float64).T
        rotation = _rotation_matrices(data[3:7])
        lever = np.einsum("nij,j->in", rotation, self._com_offset)  # origin -> centre of mass
        omega = data[10:13]
        # v_origin = v_com + w x (origin - com)
        velocity = data[7:10] - np.cross(omega, lever, axis=0)
        return BodyMotion(data[0:3] - lever, rotation, velocity, omega)

    def cast_rays(
        self, origins: np.ndarray, directions: np.ndarray, length: float, owners: np.ndarray
    ) -> RayHits:
        """Cast the rays with ``rayTestBatch``, all robots' rays in each batch.

        Rays see robot bodies and obstacles, never wheels or the ground. A ray that meets its
        own robot goes on from inside it (Bullet ignores the body a ray starts in). A ray that
        hits an obstacle's face is measured on to where it crosses the obstacle's segment, so
        obstacles read as the zero-thickness segments scripts give; where that crossing lies
        beyond the ray's length it sees nothing.

        Bullet tests a ray against every body along its whole length, so each ray is first
        cast only a little past the nearest robot disc or segment it meets in the plane (an
        estimate from the poses); rays that hit nothing there are cast on to their full
        length. Every answer is PyBullet's: the pieces cover each ray end to end.
        """
        self._require_open("cast_rays")
        base = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        unit = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        owner = np.asarray(owners, dtype=np.int64).reshape(-1)
        count = len(owner)
        distance = np.full(count, np.inf)
        uid = np.full(count, -1, dtype=np.int64)
        near = np.zeros(count)
        if self._poses is None:
            self._poses = self._read_poses()
        nearest = pybullet_rays.first_meeting_in_plane(
            self._poses, self.robot, self._segments, base, unit, length, owner
        )
        far = np.minimum(nearest + 0.02, length)
        pending = np.arange(count)
        robot_of, obstacle_of = pybullet_rays.body_tables(
            self._robots, self._obstacle_bodies, self._obstacle_index
        )
        for _ in range(6):  # at most: to the estimate, past the own body, on to the end
            if not pending.size:
                break
            lo, hi = near[pending], far[pending]
            hit_uid, fraction = pybullet_rays.ray_batch(
                self._client,
                base[pending] + lo[:, None] * unit[pending],
                base[pending] + hi[:, None] * unit[pending],
            )
            reached = lo + fraction * (hi - lo)
            hit = hit_uid >= 0
            own = hit & (robot_of[np.maximum(hit_uid, 0)] == owner[pending])
            found = hit & ~own
            distance[pending[found]] = reached[found]
            uid[pending[found]] = hit_uid[found]
            # Past its own robot a ray starts again inside it; a short cast that met nothing
            # goes on to the ray's end.
            near[pending[own]] = reached[own] + 1e-4
            onward = ~hit & (hi < length)
            near[pending[onward]] = hi[onward]
            far[pending[onward]] = length
            pending = pending[own | onward]
        robot = np.where(uid >= 0, robot_of[np.maximum(uid, 0)], -1)
        obstacle = np.where(uid >= 0, obstacle_of[np.maximum(uid, 0)], -1)
        distance, obstacle = pybullet_rays.onto_segments(
            self._segments, base, unit, length, distance, obstacle
        )
        return RayHits(distance=distance, robot=robot, obstacle=obstacle)

    def add_obstacles(self, segments: np.ndarray, solid: bool = True) -> None:
        """Add each segment ``(M, 2, 2)`` as a static box :data:`OBSTACLE_THICKNESS` thick and
        :data:`OBSTACLE_HEIGHT` tall centred on it (a segment of zero length only for rays,
        which never see it). Rays see every box; robot bodies collide with it if ``solid``
        and pass through it otherwise."""
        self._require_open("add_obstacles")
        cid = self._client
        segments = np.asarray(segments, dtype=np.float64).reshape(-1, 2, 2)
        first = len(self._segments)
        self._segments = np.concatenate((self._segments, segments))
        for m, (a, b) in enumerate(segments):
            body = pybullet_world.obstacle_box(cid, a, b, solid)
            if body is None:
                continue
            self._obstacle_bodies.append(body)
            self._obstacle_index.append(first + m)
            self._solid.append(bool(solid))
        if solid:
            for body in self._robots:
                pybullet.setCollisionFilterGroupMask(
                    body,
                    -1,
                    BODY_GROUP,
                    GROUND_GROUP | BODY_GROUP | OBSTACLE_GROUP,
                    physicsClientId=cid,
                )

    def obstacle_contacts(self) -> np.ndarray:
        """Pairs ``(robot, obstacle)`` ``(K, 2)``, sorted: for solid obstacles those in
        PyBullet's contact list with a contact distance ``<= 0``; for the others those whose
        collider disc (from the poses) overlaps the segment."""
        self._require_open("obstacle_contacts")
        cid = self._client
        robot_of = {body: i for i, body in enumerate(self._robots)}
        found = set()
        passable = []
        for index, body, solid in zip(
            self._obstacle_index, self._obstacle_bodies, self._solid, strict=True
        ):
            if not solid:
                passable.append(index)
                continue
            for point in pybullet.getContactPoints(bodyA=body, physicsClientId=cid):
                robot = robot_of.get(point[2])
                if robot is not None and point[8] <= 0.0:
                    found.add((robot, index))
        if passable:
            if self._poses is None:
                self._poses = self._read_poses()
            centres = pybullet_rays.collider_centres(self._poses, self.robot)
            gaps = segment_point_distances(centres, self._segments[passable])
            for robot, k in zip(*np.nonzero(gaps < 0.5 * self.robot.diameter), strict=True):
                found.add((int(robot), passable[k]))
        return np.array(sorted(found), dtype=np.int64).reshape(-1, 2)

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

    def _require_open(self, call: str) -> None:
        if self._client is None:
            raise closed_error(self, call)


def _rotation_matrices(quaternions: np.ndarray) -> np.ndarray:
    """Rotation matrices ``(N, 3, 3)`` of unit quaternions ``(4, N)`` ``[x; y; z; w]``."""
    x, y, z, w = quaternions
    return np.stack(
        (
            np.stack((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)), -1),
            np.stack((2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)), -1),
            np.stack((2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)), -1),
        ),
        axis=1,
    )
