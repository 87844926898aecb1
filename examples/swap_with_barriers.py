"""A Robotarium-style script: robots on a circle swap places under a barrier certificate.

Written against the rps API only; run it on the emulated testbed with

    robotarium-sim script examples/swap_with_barriers.py --fast
"""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import *  # noqa: F403 - the rps idiom
from rps.utilities.misc import *  # noqa: F403
from rps.utilities.transformations import *  # noqa: F403

N = 6
angles = np.linspace(0, 2 * np.pi, N, endpoint=False)
initial_conditions = np.vstack((0.8 * np.cos(angles), 0.6 * np.sin(angles), angles + np.pi))
goals = -initial_conditions[:2]

r = robotarium.Robotarium(
    number_of_robots=N, show_figure=True, initial_conditions=initial_conditions
)
si_barrier_cert = create_single_integrator_barrier_certificate_with_boundary()  # noqa: F405
si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping()  # noqa: F405

x = r.get_poses()
r.step()
for _ in range(600):
    x = r.get_poses()
    x_si = uni_to_si_states(x)
    if np.size(at_position(x_si, goals, position_error=0.03)) == N:  # noqa: F405
        break
    dxi = goals - x_si
    norms = np.linalg.norm(dxi, axis=0)
    dxi = dxi * np.minimum(1.0, 0.15 / np.maximum(norms, 1e-9))
    dxi = si_barrier_cert(dxi, x_si)
    r.set_velocities(np.arange(N), si_to_uni_dyn(dxi, x))
    r.step()

r.call_at_scripts_end()
