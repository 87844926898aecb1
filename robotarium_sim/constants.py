"""Physical and testbed constants of the Robotarium (classic rps 1.x values).

Every module takes its numbers from here so that the testbed, the safety checks and the
utilities agree. DESIGN.md section 3 lists the sources.
"""

from __future__ import annotations

#: Control period of the testbed, seconds.
TIME_STEP = 0.033

#: GRITSbot geometry, metres.
WHEEL_RADIUS = 0.016
BASE_LENGTH = 0.105  # distance between the two wheel contact points
ROBOT_DIAMETER = 0.11
ROBOT_RADIUS = ROBOT_DIAMETER / 2
BODY_LENGTH = 0.10
BODY_HEIGHT = 0.095

#: Actuator limits.
MAX_LINEAR_VELOCITY = 0.2  # m/s
MAX_WHEEL_SPEED = MAX_LINEAR_VELOCITY / WHEEL_RADIUS  # 12.5 rad/s
# The reference simulator derives the turn-rate limit from the robot diameter, not the wheel
# base; we keep its number (about 3.64 rad/s) so scripts see the same attribute.
MAX_ANGULAR_VELOCITY = 2 * (WHEEL_RADIUS / ROBOT_DIAMETER) * MAX_WHEEL_SPEED

#: Arena, metres: (xmin, xmax, ymin, ymax).
ARENA = (-1.6, 1.6, -1.0, 1.0)
#: The reference simulator's form of the same arena: [x, y, width, height].
ARENA_BOUNDARIES_XYWH = (ARENA[0], ARENA[2], ARENA[1] - ARENA[0], ARENA[3] - ARENA[2])

#: Safety checks of the testbed: points this far ahead of each robot's centre ...
COLLISION_CHECK_OFFSET = 0.025
#: ... closer than this count as a collision.
COLLISION_DIAMETER = 0.135

#: Stated only so that the wall-time pacing and the report can quote it.
MAX_ROBOTS_CLASSIC = 50
