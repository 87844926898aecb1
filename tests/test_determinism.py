"""A whole control loop (PyBullet physics, barrier QP, mapping) repeats bit for bit."""

from __future__ import annotations

import subprocess
import sys

import numpy as np

PIPELINE = """
import numpy as np
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.utilities.barrier_certificates import (
    create_single_integrator_barrier_certificate_with_boundary,
)
from robotarium_sim.utilities.transformations import create_si_to_uni_mapping


def run_pipeline(steps=120):
    r = Robotarium(8, show_figure=False, sim_in_real_time=False, seed=11)
    certificate = create_single_integrator_barrier_certificate_with_boundary()
    si_to_uni, uni_to_si_states = create_si_to_uni_mapping()
    goals = -r.initial_conditions[:2]
    for _ in range(steps):
        x = r.get_poses()
        x_si = uni_to_si_states(x)
        dxi = certificate(0.8 * (goals - x_si), x_si)
        r.set_velocities(np.arange(8), si_to_uni(dxi, x))
        r.step()
    poses = r.get_poses()
    r.close()
    return poses
"""

namespace: dict[str, object] = {}
exec(PIPELINE, namespace)
run_pipeline = namespace["run_pipeline"]


def test_twice_in_one_process_bit_identical() -> None:
    first, second = run_pipeline(), run_pipeline()
    assert first.tobytes() == second.tobytes()
    assert np.linalg.norm(first[:2] - run_pipeline(1)[:2]) > 0.1  # the robots did move


def test_in_another_process_bit_identical() -> None:
    script = PIPELINE + "\nprint(run_pipeline().tobytes().hex())\n"
    result = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True
    )
    assert result.stdout.strip().splitlines()[-1] == run_pipeline().tobytes().hex()
