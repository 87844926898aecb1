"""V2.0.0 (b23069e) form of classic_counts.py: keyword-only constructor, the initialization
phase skipped so the robots start exactly where placed, V2's constants and debug()."""

import numpy as np
import rps.robotarium as robotarium

poses = np.array([[1.55, 1.55, 0, 0.12, 0, -1], [0, 0.5, 0, 0, 0.1, 0.5], [0, 0, 0, np.pi, 0, 0]])
r = robotarium.Robotarium(
    number_of_robots=6,
    show_figure=False,
    initial_conditions=poses,
    sim_in_real_time=True,
    skip_initialization=True,
)
x = r.get_poses()
print("start error:", np.abs(x - poses).max())
for k in range(30):
    if k:
        x = r.get_poses()
    dxu = np.zeros((2, 6))
    dxu[0, :2] = 0.5 * r.MAX_LINEAR_VELOCITY
    if k < 10:
        dxu[:, 5] = [r.MAX_LINEAR_VELOCITY, 3.0]
    r.set_velocities(np.arange(6), dxu)
    r.step()
r.debug()
