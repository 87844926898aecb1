"""Classic (5f4b290) form: six robots whose 30 steps give known counts for every check.

Robots 0 and 1 drive out through the east wall (outside from the 17th check on: 14 steps
each); robots 2, 3, 4 stand in a cluster of three colliding pairs by the offset check, one
pair (2, 4) closer than a robot diameter centre to centre; robot 5 asks a wheel for more than
12.5 rad/s for 10 steps. ``np.mat``, which NumPy 2 removed, marks the classic release.
"""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.misc import at_pose

rows = "1.55 1.55 0 0.12 0 -1; 0 0.5 0 0 0.1 0.5; 0 0 0 3.141592653589793 0 0"
poses = np.array(np.mat(rows))  # noqa: NPY201 - the classic examples' idiom
r = robotarium.Robotarium(
    number_of_robots=6, show_figure=False, sim_in_real_time=True, initial_conditions=poses
)
for k in range(30):
    x = r.get_poses()
    dxu = np.zeros((2, 6))
    dxu[0, :2] = 0.1
    if k < 10:
        dxu[:, 5] = [0.2, 3.0]
    r.set_velocities(np.arange(6), dxu)
    r.step()
print("parked:", np.size(at_pose(r.get_poses()[:, 2:5], poses[:, 2:5])))
r.call_at_scripts_end()
