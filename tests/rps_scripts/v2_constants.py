"""V2.0.0 form: print every class constant scripts read, the figure's handles and colours,
and what robot 0's front sensor reads of a wall 0.25 m ahead (V2's obstacle layout
``[[x1, y1], [x2, y2]]``; the median of ten readings, robust to dropouts and outliers)."""

import sys

import numpy as np
import rps.robotarium as robotarium
from rps.robotarium_abc import ARobotarium

r = robotarium.Robotarium(
    number_of_robots=2,
    show_figure=True,
    initial_conditions=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, np.pi / 2]]),
    sim_in_real_time=False,
    skip_initialization=True,
    show_arena_boundaries=True,
    show_robot_patches=True,
    show_distance_endpoints=True,
    show_distance_rays=True,
    show_obstacles=True,
    use_distance_sensors=True,
    obstacles=np.array([[[0.3, -0.5], [0.3, 0.5]]]),
)
names = [
    "TIME_STEP", "MAX_LINEAR_VELOCITY", "ROBOT_DIAMETER", "WHEEL_RADIUS", "BASE_LENGTH",
    "COLLISION_DIAMETER", "COLLISION_OFFSET", "CENTER_OFFSET", "DISTANCE_SENSOR_ERROR",
    "DISTANCE_SENSOR_DROPOUT_PROB", "DISTANCE_SENSOR_OUTLIER_PROB", "DISTANCE_SENSOR_RANGE",
    "ENCODER_COUNTS_PER_REVOLUTION", "MOTOR_GEAR_RATIO", "ENCODER_NOISE_STD",
    "MAGNETOMETER_Z_AVG", "MAGNETOMETER_XY_AVG", "ORIENTATION_NOISE_STD",
    "MAX_WHEEL_VELOCITY", "MAX_ANGULAR_VELOCITY",
]  # fmt: skip
for name in names:
    print(name, repr(float(getattr(r, name))))
arrays = [
    "BOUNDARIES", "DISTANCE_SENSORS_ORIENTATION", "IMU_ORIENTATION",
    "ACCELEROMETER_NOISE_STDS", "GYRO_NOISE_STDS", "MAGNETOMETER_NOISE_STDS",
]  # fmt: skip
for name in arrays:
    print(name, np.round(getattr(r, name), 7).ravel().tolist())
print("abc:", isinstance(r, ARobotarium), "colormap:", r.robot_colormap().name)
r._axes_handle.text(0, 0, "hello", fontsize=12)
front = []
for _ in range(10):
    x = r.get_poses()
    r.step()
    front.append(r.get_distances()[3, 0])
print("front reading:", abs(np.nanmedian(front) - 0.25) < 0.02, r.get_distance_endpoints().shape)
r._fig.savefig(sys.argv[1])
print("figure inches:", [round(float(v), 3) for v in r._fig.get_size_inches()])
