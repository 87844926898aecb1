"""Our rps utilities against the reference simulator's own modules, per release (slow).

The reference (robotarium/robotarium_python_simulator) is not a dependency: these tests run
only where its releases are unpacked under /tmp/ref/<commit> (or $RPS_REFERENCE_ROOT). The
same probe program runs twice in fresh interpreters, once importing ``rps.utilities.*`` from
the reference and once importing our modules for that release, and every number it records
must agree. The probe seeds numpy's global state, so equal random poses and graphs also show
that our defaults draw what the reference draws.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.slow

REFERENCE_ROOT = Path(os.environ.get("RPS_REFERENCE_ROOT", "/tmp/ref"))
REPO = Path(__file__).resolve().parents[1]

#: release -> (reference commit, our package that plays rps.utilities for it)
RELEASES = {
    "classic": ("5f4b290", "robotarium_sim.utilities"),
    "v1.0.0": ("8f00bdc", "robotarium_sim.utilities"),
    "V2.0.0": ("b23069e", "robotarium_sim.v2.utilities"),
}

PROBE = textwrap.dedent(
    r"""
    import importlib, json, sys
    import numpy as np

    release, package, out = sys.argv[1:4]
    def mod(name):
        return importlib.import_module(f"{package}.{name}")
    misc, ctl, tr, graph = (mod(n) for n in ("misc", "controllers", "transformations", "graph"))
    rec = {}
    def put(key, value):
        rec[key] = np.asarray(value, dtype=float).tolist()

    rng = np.random.default_rng(5)
    n = 30
    x = np.vstack((rng.uniform(-1, 1, (2, n)), rng.uniform(-np.pi, np.pi, n)))
    g = np.vstack((rng.uniform(-1, 1, (2, n)), rng.uniform(-np.pi, np.pi, n)))
    g[:, :10] = x[:, :10] + rng.normal(0, 0.03, (3, 10))
    dxi = rng.uniform(-0.2, 0.2, (2, n))

    # transformations
    put("si_to_uni", tr.create_si_to_uni_dynamics()(dxi, x))
    put("si_to_uni_gain", tr.create_si_to_uni_dynamics(0.7, 2.0)(dxi, x))
    put("backwards", tr.create_si_to_uni_dynamics_with_backwards_motion(0.7, 2.0)(dxi, x))
    si_to_uni, uni_to_si_states = tr.create_si_to_uni_mapping(0.04)
    put("projection", si_to_uni(dxi * 3, x))
    put("projected_points", uni_to_si_states(x))
    if release == "V2.0.0":
        dyn, states = tr.create_uni_to_si_mapping(0.04)
        put("uni_to_si", dyn(dxi, x))
        put("si_to_uni_states", states(x, g[:2]))
    else:
        put("projection_limited", tr.create_si_to_uni_mapping(0.05, 1.0)[0](dxi * 3, x))
        put("uni_to_si", tr.create_uni_to_si_dynamics(0.04)(dxi, x))

    # controllers
    if release == "V2.0.0":
        put("si_position", ctl.create_si_position_controller()(x[:2], g[:2]))
        put("uni_position", ctl.create_uni_position_controller()(x, g[:2]))
        put("pose_clf", ctl.create_pose_controller_clf()(x, g))
        put("parking_clf", ctl.create_pose_parking_controller_clf()(x, g))
        hybrid = ctl.create_pose_controller_hybrid(
            angular_velocity_limit=np.pi / 3, position_epsilon=0.03, position_error=0.05,
            rotation_error=0.1)
        parking = ctl.create_pose_parking_controller_hybrid()
        y = x.copy()
        for k in range(250):  # closed loop: the remembered phases matter
            u = hybrid(y, g)
            put(f"hybrid_{k}", u)
            put(f"parking_hybrid_{k}", parking(y, g))
            if k % 50 == 7:  # one robot alone resets the phases, as in V2's initialize()
                put(f"hybrid_single_{k}", hybrid(y[:, :1], g[:, :1]))
            y = y + 0.033 * np.vstack((u[0] * np.cos(y[2]), u[0] * np.sin(y[2]), u[1]))
        flags = np.ones(n)
        u, flags = hybrid(y, g, flags)
        put("hybrid_flags_u", u)
        put("hybrid_flags", flags)
    else:
        put("si_position", ctl.create_si_position_controller()(x[:2], g[:2]))
        put("clf_position", ctl.create_clf_unicycle_position_controller()(x, g[:2]))
        put("clf_pose", ctl.create_clf_unicycle_pose_controller()(x, g))
        # The classic and v1.0.0 defaults of position_epsilon differ (0.02, 0.03): pass it.
        hybrid = ctl.create_hybrid_unicycle_pose_controller(position_epsilon=0.03)
        put("hybrid", hybrid(x, g))

    # misc
    if release == "V2.0.0":
        np.random.seed(3)
        put("random_poses", misc.generate_random_poses(10))
        put("random_positions", misc.generate_random_positions(8, spacing=0.4))
        put("random_poses_after", np.random.rand(3))
        import random
        random.seed(4)
        put("initial_poses", misc.generate_initial_poses(9, width=3.0, height=1.0))
        done, idxs = misc.create_at_pose()(x, g)
        put("at_pose", [float(done)] + list(idxs))
        done, idxs = misc.create_at_position(0.03)(x, g[:2])
        put("at_position", [float(done)] + list(idxs))
        put("rotation", misc.rotation_matrix(x[2]))
    else:
        put("at_pose", misc.at_pose(x, g)[0])
        put("at_pose_tight", misc.at_pose(x, g, 0.02, 0.05)[0])
        if release == "v1.0.0":  # the classic at_position raises NameError
            put("at_position", misc.at_position(x, g[:2], 0.03)[0])
            put("rotation", misc.rotation_matrix(x[2]))
            class Instance:
                distance_sensors_orientation = np.array([
                    [-0.04, 0.0, 0.04, 0.05, 0.04, 0.0, -0.04],
                    [0.04, 0.06, 0.05, 0.0, -0.05, -0.06, -0.04],
                    [np.pi, np.pi / 2, np.pi / 4, 0.0, -np.pi / 4, -np.pi / 2, -np.pi]])
            readings = rng.uniform(-0.2, 1.2, (7, n))
            put("distance_points",
                misc.calculate_global_distance_points(Instance(), x, readings))

    # graph
    cycle = graph.cycleGL if release == "V2.0.0" else graph.cycle_GL
    for size in (3, 4, 7):
        put(f"cycle_{size}", cycle(size))
        put(f"line_{size}", graph.lineGL(size))
        put(f"complete_{size}", graph.completeGL(size))
    np.random.seed(11)
    for v in (1, 2, 3, 5, 8, 12):
        for e in (0, 1, 3, 40):
            put(f"connected_{v}_{e}", graph.random_connectedGL(v, e))
            put(f"random_{v}_{e}", graph.randomGL(v, e))
    put("graph_after", np.random.rand(3))
    lap = graph.completeGL(6)
    lap[0, 3] = lap[3, 0] = 0
    put("topological", graph.topological_neighbors(lap.copy(), 0))
    put("delta_disk", graph.delta_disk_neighbors(x, 2, 0.6))

    if release == "v1.0.0":
        uni_ekf = mod("uni_ekf")
        ekf = uni_ekf.UnicycleEKF(np.array([0.1, -0.2, 3.0]), np.diag([0.01, 0.02, 0.03]),
                                  0.105, 0.016, np.eye(2) * 0.4, np.eye(3) * 1e-4,
                                  R_gps=np.eye(2) * 0.05 ** 2)
        for k in range(150):
            ekf.predict(0.1 + 0.05 * rng.standard_normal(), 1.5 * rng.standard_normal(), 0.033)
            if k % 17 == 3:
                ekf.update_gps(ekf.state[:2] + rng.normal(0, 0.05, 2))
            put(f"ekf_{k}", list(ekf.state) + list(ekf.P.ravel()))

    with open(out, "w") as handle:
        json.dump(rec, handle)
    """
)


def _run_probe(tmp_path: Path, release: str, package: str, pythonpath: str | None) -> dict:
    script = tmp_path / "probe.py"
    script.write_text(PROBE)
    out = tmp_path / f"{package}.json"
    env = {**os.environ, "MPLBACKEND": "Agg"}
    if pythonpath is not None:
        env["PYTHONPATH"] = pythonpath
    result = subprocess.run(
        [sys.executable, str(script), release, package, str(out)],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        check=False,
        timeout=600,
    )
    assert result.returncode == 0, result.stderr[-3000:]
    return json.loads(out.read_text())


@pytest.mark.parametrize("release", sorted(RELEASES))
def test_utilities_match_the_reference(release: str, tmp_path: Path) -> None:
    commit, ours = RELEASES[release]
    root = REFERENCE_ROOT / commit
    if not (root / "rps" / "utilities").is_dir():
        pytest.skip(f"reference {release} not unpacked at {root}")
    reference = _run_probe(tmp_path, release, "rps.utilities", str(root))
    mine = _run_probe(tmp_path, release, ours, str(REPO))
    assert sorted(mine) == sorted(reference)
    mismatched = {}
    for key, expected in reference.items():
        got = np.asarray(mine[key], dtype=float)
        want = np.asarray(expected, dtype=float)
        if got.shape != want.shape:
            mismatched[key] = f"shape {got.shape} != {want.shape}"
        elif not np.allclose(got, want, rtol=0, atol=1e-12, equal_nan=True):
            mismatched[key] = float(np.nanmax(np.abs(got - want)))
    assert not mismatched, mismatched
    assert len(reference) > 40  # the probe really ran
