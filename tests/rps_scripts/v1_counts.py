"""v1.0.0 (8f00bdc) form of classic_counts.py: the same robots and steps, with what only
v1.0.0 of the classic API has: LEDs, distance sensors, an obstacle (v1's layout
``[[x1, x2], [y1, y2]]``, a wall far from every robot, so the counts are unchanged)."""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.misc import generate_initial_conditions

poses = np.array(
    np.asmatrix("1.55 1.55 0 0.12 0 -1; 0 0.5 0 0 0.1 0.5; 0 0 0 3.141592653589793 0 0")
)
spare = generate_initial_conditions(2)
wall = np.array([[[-1.5, -1.5], [-0.9, 0.9]]])
r = robotarium.Robotarium(
    number_of_robots=6,
    show_figure=False,
    sim_in_real_time=True,
    initial_conditions=poses,
    use_distance_sensors=True,
    obstacles=wall,
)
r.set_leds(np.arange(2), np.array([[255, 0], [0, 255], [0, 0]]))
for k in range(30):
    x = r.get_poses()
    dxu = np.zeros((2, 6))
    dxu[0, :2] = 0.1
    if k < 10:
        dxu[:, 5] = [0.2, 3.0]
    r.set_velocities(np.arange(6), dxu)
    r.step()
x = r.get_poses()
print(
    "leds:", r.leds[:, :2].T.tolist(), "spare:", spare.shape, "distances:", r.get_distances().shape
)
r.call_at_scripts_end()
