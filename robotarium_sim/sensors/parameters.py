"""The Robotarium's sensor constants, as both v1.0.0 and V2.0.0 state them.

Sources: the reference's ``ARobotarium`` (V2.0.0, b23069e) and ``RobotariumABC`` (v1.0.0,
8f00bdc); DESIGN.md section 3. Mounting heights are ours: the reference is planar.
"""

from __future__ import annotations

import math

import numpy as np

#: The 7 distance sensors in the robot frame, shape (3, 7): rows x (m, forward), y (m, left)
#: and heading (rad), measured from the centre of the robot's collider (the axle midpoint
#: plus ``collider_offset`` ahead, as V2 places them).
DISTANCE_SENSORS_ORIENTATION = np.array(
    [
        [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
        [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
        [math.pi, math.pi / 2, math.pi / 4, 0.0, -math.pi / 4, -math.pi / 2, -math.pi],
    ]
)
DISTANCE_SENSORS_ORIENTATION.setflags(write=False)
#: Number of distance sensors per robot.
NUMBER_OF_DISTANCE_SENSORS = DISTANCE_SENSORS_ORIENTATION.shape[1]
#: Metres; nothing farther is seen.
DISTANCE_SENSOR_RANGE = 1.2
#: Standard deviation of a nominal reading as a fraction of the true distance.
DISTANCE_SENSOR_ERROR = 0.03
#: Probability that a reading of something in range is lost (reported as no reading).
DISTANCE_SENSOR_DROPOUT_PROB = 0.035
#: Probability that a reading is replaced by a uniform draw over the range.
DISTANCE_SENSOR_OUTLIER_PROB = 0.014
#: Height of the distance sensors' rays above the ground, metres (ours: within both bodies'
#: colliders, which span 0.014 m to 0.079 m).
DISTANCE_SENSOR_HEIGHT = 0.035

#: Encoder counts per motor revolution and the motor's gear ratio (about 2810 counts per
#: wheel revolution).
ENCODER_COUNTS_PER_REVOLUTION = 28
MOTOR_GEAR_RATIO = 100.37
#: Counts per radian of wheel rotation.
COUNTS_PER_RADIAN = ENCODER_COUNTS_PER_REVOLUTION * MOTOR_GEAR_RATIO / (2.0 * math.pi)
#: Standard deviation of one step's count, times the square root of the counts (at least 1).
ENCODER_NOISE_STD = 0.25

#: The IMU in the robot frame: x, y (m) from the axle midpoint, heading (rad).
IMU_ORIENTATION = np.array([0.0594 - 0.00319, 0.0344628 - 0.0475, 0.0])
IMU_ORIENTATION.setflags(write=False)
#: m/s^2, the reference's sign: the accelerometer reads acceleration plus this vector.
GRAVITY = np.array([0.0, 0.0, -9.81])
GRAVITY.setflags(write=False)
ACCELEROMETER_NOISE_STDS = np.array([0.012929, 0.012127, 0.052979])  # m/s^2, [x, y, z]
GYRO_NOISE_STDS = np.array([0.001663, 0.001216, 0.002372])  # rad/s, [x, y, z]
MAGNETOMETER_NOISE_STDS = np.array([3.275843, 2.365798, 5.232685])  # uT, [x, y, z]
#: The testbed's field in the world frame (its x axis is magnetic north), uT.
MAGNETOMETER_Z_AVG = -39.8594
MAGNETOMETER_XY_AVG = 6.0712
#: Degrees.
ORIENTATION_NOISE_STD = 0.310830
for _array in (ACCELEROMETER_NOISE_STDS, GYRO_NOISE_STDS, MAGNETOMETER_NOISE_STDS):
    _array.setflags(write=False)
