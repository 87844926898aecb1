"""The robots the testbed can field: the classic GRITSbot and V2.0.0's GTernal.

A :class:`RobotSpec` holds what the simulator, the backends and the sensors need to know of a
robot's geometry: the drive (wheel radius, base length, wheel-speed limit), the collider (a
disc of ``diameter`` whose centre sits ``collider_offset`` ahead of the axle midpoint) and the
PyBullet model file. Sources: DESIGN.md section 3; V2.0.0's ``ARobotarium`` constants and its
GTernal outline (``rps/patch_creation/gternal_patch.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

from robotarium_sim import constants


@dataclass(frozen=True)
class RobotSpec:
    """Geometry of one robot type.

    Attributes
    ----------
    name : str
        ``"gritsbot"`` or ``"gternal"``.
    wheel_radius : float
        Metres.
    base_length : float
        Distance between the two wheels' ground contacts, metres.
    diameter : float
        Diameter of the body's collider disc, metres.
    collider_offset : float
        How far ahead of the axle midpoint (the pose point) the collider disc is centred,
        metres; V2 calls it ``CENTER_OFFSET``.
    urdf : str
        File name of the model in :data:`robotarium_sim.model.URDF_PACKAGE`.
    max_wheel_speed : float
        Actuator limit of each wheel, rad/s.
    """

    name: str
    wheel_radius: float
    base_length: float
    diameter: float
    collider_offset: float
    urdf: str
    max_wheel_speed: float


#: The classic Robotarium robot (classic and v1.0.0 releases).
GRITSBOT = RobotSpec(
    name="gritsbot",
    wheel_radius=constants.WHEEL_RADIUS,
    base_length=constants.BASE_LENGTH,
    diameter=constants.ROBOT_DIAMETER,
    collider_offset=0.0,
    urdf="gritsbot.urdf",
    max_wheel_speed=constants.MAX_WHEEL_SPEED,
)

#: V2.0.0's robot: wheels 0.11 m apart, collider placed 0.01 m forward.
GTERNAL = RobotSpec(
    name="gternal",
    wheel_radius=0.016,
    base_length=0.11,
    diameter=0.11,
    collider_offset=0.01,
    urdf="gternal.urdf",
    max_wheel_speed=constants.MAX_LINEAR_VELOCITY / 0.016,
)

#: Robots by name, as the ``robot=`` keywords accept them.
ROBOTS: dict[str, RobotSpec] = {spec.name: spec for spec in (GRITSBOT, GTERNAL)}


def robot_spec(robot: str | RobotSpec) -> RobotSpec:
    """The :class:`RobotSpec` named ``robot`` (a spec is returned as it is).

    Raises
    ------
    TypeError
        If ``robot`` is neither a string nor a :class:`RobotSpec`.
    ValueError
        If no robot has that name.
    """
    if isinstance(robot, RobotSpec):
        return robot
    if not isinstance(robot, str):
        raise TypeError(f"robot must be a robot name or a RobotSpec, got {type(robot).__name__}")
    try:
        return ROBOTS[robot]
    except KeyError:
        raise ValueError(
            f"robot {robot!r} is not known; valid names: {', '.join(ROBOTS)}"
        ) from None
