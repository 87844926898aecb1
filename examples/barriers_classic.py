"""Every barrier certificate of classic rps (1.x, v1.0.0), one phase each, in one run.

Six robots on a circle swap places, back and forth; in each phase one certificate keeps them
apart. After each phase the script prints the certificate's name, the smallest distance
between the points it certifies and the radius it keeps between them. Written against the
classic rps API only; run it on the emulated testbed with

    robotarium-sim script examples/barriers_classic.py --fast
"""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import *  # noqa: F403 - the rps idiom
from rps.utilities.barrier_certificates2 import create_robust_barriers
from rps.utilities.transformations import *  # noqa: F403

N = 6
STEPS = 60
angles = np.linspace(0, 2 * np.pi, N, endpoint=False)
circle = np.vstack((0.35 * np.cos(angles), 0.35 * np.sin(angles)))
initial_conditions = np.vstack((circle, angles + np.pi))

r = robotarium.Robotarium(
    number_of_robots=N, show_figure=True, initial_conditions=initial_conditions
)
si_to_uni_dyn, uni_to_si_states = create_si_to_uni_mapping()  # noqa: F405

# (name, certificate, kind, radius between the certified points)
phases = [
    (
        "create_single_integrator_barrier_certificate",
        create_single_integrator_barrier_certificate(),  # noqa: F405
        "si",
        0.17,
    ),
    (
        "create_single_integrator_barrier_certificate_with_boundary",
        create_single_integrator_barrier_certificate_with_boundary(),  # noqa: F405
        "si",
        0.17,
    ),
    (
        "create_single_integrator_barrier_certificate2",
        create_single_integrator_barrier_certificate2(),  # noqa: F405
        "si",
        0.17,
    ),
    (
        "create_unicycle_barrier_certificate",
        create_unicycle_barrier_certificate(),  # noqa: F405
        "uni",
        0.12 + 0.05,
    ),
    (
        "create_unicycle_barrier_certificate_with_boundary",
        create_unicycle_barrier_certificate_with_boundary(),  # noqa: F405
        "uni",
        0.12 + 0.05,
    ),
    (
        "create_unicycle_barrier_certificate2",
        create_unicycle_barrier_certificate2(),  # noqa: F405
        "uni",
        0.12 + 0.05,
    ),
    (
        "create_unicycle_differential_drive_barrier_certificate",
        create_unicycle_differential_drive_barrier_certificate(),  # noqa: F405
        "dd",
        0.17,
    ),
    (
        "create_unicycle_differential_drive_barrier_certificate_with_boundary",
        create_unicycle_differential_drive_barrier_certificate_with_boundary(),  # noqa: F405
        "dd",
        0.17,
    ),
    ("create_robust_barriers", create_robust_barriers(), "robust", 0.12),
]

x = r.get_poses()
r.step()
for k, (name, certificate, kind, radius) in enumerate(phases):
    goals = circle if k % 2 else -circle
    closest = np.inf
    for _ in range(STEPS):
        x = r.get_poses()
        points = uni_to_si_states(x)  # 0.05 m ahead: every certificate here uses that point
        gaps = np.linalg.norm(points[:, :, None] - points[:, None, :], axis=0)
        closest = min(closest, np.min(gaps[np.triu_indices(N, 1)]))
        dxi = goals - points
        norms = np.linalg.norm(dxi, axis=0)
        dxi = dxi * np.minimum(1.0, 0.18 / np.maximum(norms, 1e-9))
        if kind == "si":
            dxu = si_to_uni_dyn(certificate(dxi, points), x)
        elif kind == "uni":
            dxu = certificate(si_to_uni_dyn(dxi, x), x)
        elif kind == "dd":
            dxu = certificate(si_to_uni_dyn(dxi, x), x)
        else:
            dxu = certificate(si_to_uni_dyn(dxi, x), x, np.empty(0))
        r.set_velocities(np.arange(N), dxu)
        r.step()
    print(f"phase {name} closest {closest:.4f} radius {radius:.4f}")

r.call_at_scripts_end()
