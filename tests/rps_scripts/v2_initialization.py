"""V2.0.0 form: the initialization phase drives two robots from their chargers to the initial
conditions; the script prints how close they got and how long it took, then asks one wheel
for too much once (V2 keeps the clipped command, so one actuator warning)."""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.misc import create_at_pose

goals = np.array([[0.3, -0.3], [0.2, -0.2], [0.0, np.pi / 2]])
r = robotarium.Robotarium(number_of_robots=2, show_figure=True, initial_conditions=goals)
x = r.get_poses()
at_pose = create_at_pose(position_error=0.05, rotation_error=0.2)
heading = np.abs(np.arctan2(np.sin(x[2] - goals[2]), np.cos(x[2] - goals[2])))
print("at pose:", at_pose(x, goals)[0])
print("position error:", float(np.linalg.norm(x[:2] - goals[:2], axis=0).max()))
print("heading error:", float(heading.max()))
print("initialization steps:", r.initialization_steps)
r.set_velocities(np.arange(2), np.array([[r.MAX_LINEAR_VELOCITY, 0.0], [1.0, 0.0]]))
r.step()
for _ in range(4):
    x = r.get_poses()
    r.step()
r.debug()
