"""Every barrier certificate of V2.0.0 rps, one phase each, in one run, plus ``_solve_qp``.

Six robots on a circle swap places, back and forth; in each phase one certificate keeps them
apart. After each phase the script prints the certificate's name, the smallest distance
between the points it certifies and the radius it keeps between them. The last phase keeps
robot 0 out of a disc with a constraint of its own, solved with the reference's
``_solve_qp``. Written against the V2 rps API only; run it with

    robotarium-sim script examples/barriers_v2.py --fast
"""

import numpy as np
import rps.robotarium as robotarium
from rps.utilities.barrier_certificates import (
    _solve_qp,
    create_si_barrier_certificate,
    create_si_barrier_certificate_with_boundary,
    create_uni_barrier_certificate,
    create_uni_barrier_certificate_with_boundary,
)

N = 6
STEPS = 60
angles = np.linspace(0, 2 * np.pi, N, endpoint=False)
circle = np.vstack((0.35 * np.cos(angles), 0.35 * np.sin(angles)))
initial_conditions = np.vstack((circle, angles + np.pi))

r = robotarium.Robotarium(
    number_of_robots=N, show_figure=False, initial_conditions=initial_conditions
)


def towards(goals, points, speed=0.15):
    error = goals - points
    norms = np.linalg.norm(error, axis=0)
    return error * np.minimum(1.0, speed / np.maximum(norms, 1e-9))


def si_to_uni(dxi, poses, distance):
    """V2's si-to-unicycle mapping at ``distance`` ahead (no clip)."""
    c, s = np.cos(poses[2]), np.sin(poses[2])
    return np.vstack((c * dxi[0] + s * dxi[1], (-s * dxi[0] + c * dxi[1]) / distance))


def ahead(poses, distance):
    return poses[:2] + distance * np.vstack((np.cos(poses[2]), np.sin(poses[2])))


# (name, certificate, kind, projection distance of the certified points, their radius)
phases = [
    ("create_si_barrier_certificate", create_si_barrier_certificate(), "si", 0.05, 0.15),
    (
        "create_si_barrier_certificate_with_boundary",
        create_si_barrier_certificate_with_boundary(),
        "si",
        0.05,
        0.15,
    ),
    ("create_uni_barrier_certificate", create_uni_barrier_certificate(), "uni", 0.05, 0.25),
    (
        "create_uni_barrier_certificate_with_boundary",
        create_uni_barrier_certificate_with_boundary(),
        "uni_obstacles",
        0.03,
        0.18,
    ),
]

x = r.get_poses()
r.step()
for k, (name, certificate, kind, distance, radius) in enumerate(phases):
    goals = circle if k % 2 else -circle
    closest = np.inf
    for _ in range(STEPS):
        x = r.get_poses()
        points = ahead(x, distance)
        gaps = np.linalg.norm(points[:, :, None] - points[:, None, :], axis=0)
        closest = min(closest, np.min(gaps[np.triu_indices(N, 1)]))
        if kind == "si":
            # The points ahead as single integrators, passed as (3, N) "poses" (V2's
            # single-integrator certificates use the first two rows).
            dxi = certificate(towards(goals, points), np.vstack((points, x[2])))
            dxu = si_to_uni(dxi, x, distance)
        elif kind == "uni":
            dxu = certificate(si_to_uni(towards(goals, points), x, distance), x)
        else:
            far_corner = np.array([[1.5], [0.9]])
            dxu = certificate(
                si_to_uni(towards(goals, points), x, distance), x, obstacles=far_corner
            )
        r.set_velocities(np.arange(N), dxu)
        r.step()
    print(f"phase {name} closest {closest:.4f} radius {radius:.4f}")

# _solve_qp: robot 0 heads for the far side while its point keeps out of a disc on the way.
centre, keep_out = np.array([0.0, 0.0]), 0.2
goal = np.array([-0.6, 0.05])
closest = np.inf
for _ in range(2 * STEPS):
    x = r.get_poses()
    point = ahead(x, 0.05)[:, 0]
    closest = min(closest, float(np.linalg.norm(point - centre)))
    nominal = towards(goal[:, None], point[:, None])[:, 0]
    diff = point - centre
    A = np.vstack((-2 * diff, np.eye(2), -np.eye(2)))
    b = np.array([0.5 * (diff @ diff - keep_out**2), 0.15, 0.15, 0.15, 0.15])
    safe = _solve_qp(1, nominal, A, b)
    dxi = np.zeros((2, N))
    if safe is not None:
        dxi[:, 0] = safe.flatten()
    r.set_velocities(np.arange(N), si_to_uni(dxi, x, 0.05))
    r.step()
print(f"phase _solve_qp closest {closest:.4f} radius {keep_out:.4f}")

r.debug()
