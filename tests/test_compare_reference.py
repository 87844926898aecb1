"""benchmarks/compare_reference.py against a tiny fake reference, and (slow) the real one."""

from __future__ import annotations

import importlib
import json
import os
import sys
from pathlib import Path

import numpy as np
import pytest

REPO = Path(__file__).resolve().parents[1]
# The benchmark imports its sibling modules as a script run from benchmarks/ does (last on
# the path: its file names must shadow nothing the other tests import).
sys.path.append(str(REPO / "benchmarks"))
compare_reference = importlib.import_module("compare_reference")

# A reference with the classic API in a few lines: Euler unicycles, errors counted as the
# v1.0.0 reference does before each step (check points 0.025 m ahead, 0.135 m apart), and a
# placement drawn from np.random.
FAKE_ROBOTARIUM = """
import numpy as np
import rps.utilities.misc as misc

class Robotarium:
    def __init__(self, number_of_robots=-1, show_figure=True, sim_in_real_time=True,
                 initial_conditions=np.array([])):
        self.number_of_robots = number_of_robots
        self.sim_in_real_time = sim_in_real_time
        self.time_step = 0.033
        self.robot_diameter = 0.11
        self.collision_offset = 0.025
        self.collision_diameter = 0.135
        if initial_conditions.size:
            self.poses = np.array(initial_conditions, dtype=float)
        else:
            self.poses = misc.generate_initial_conditions(number_of_robots)
        self.velocities = np.zeros((2, number_of_robots))
        self._errors = {}

    def get_poses(self):
        return self.poses.copy()

    def set_velocities(self, ids, velocities):
        self.velocities[:, ids] = velocities

    def step(self):
        if self.sim_in_real_time:
            raise RuntimeError("sim_in_real_time was not forced off")
        p = self.poses
        points = p[:2] + self.collision_offset * np.vstack((np.cos(p[2]), np.sin(p[2])))
        n = self.number_of_robots
        for i in range(n - 1):
            for j in range(i + 1, n):
                if np.linalg.norm(points[:, i] - points[:, j]) <= self.collision_diameter:
                    self._errors["collision"] = self._errors.get("collision", 0) + 1
        p[0] += self.time_step * np.cos(p[2]) * self.velocities[0]
        p[1] += self.time_step * np.sin(p[2]) * self.velocities[0]
        p[2] += self.time_step * self.velocities[1]
"""

FAKE_MISC = """
import numpy as np

def generate_initial_conditions(N, spacing=0.3, width=3, height=1.8):
    poses = np.zeros((3, N))
    poses[0] = (np.arange(N) - (N - 1) / 2) * spacing
    poses[1] = (np.random.rand(N) - 0.5) * height
    return poses
"""

# Head-on at 0.1 m/s each: the gap closes 0.0066 m a step from 0.6 m; the check points are
# 0.05 m nearer than the centres, so steps k = 63..79 start in collision (0.55 - 0.0066 k <=
# 0.135): 17 (pair, step) events in 80 steps. It also writes a file, in its scratch copy.
HEAD_ON = """
import numpy as np
import rps.robotarium as robotarium

start = np.array([[-0.3, 0.3], [0.0, 0.0], [0.0, np.pi]])
r = robotarium.Robotarium(number_of_robots=2, show_figure=False, sim_in_real_time=True,
                          initial_conditions=start)
for _ in range(80):
    x = r.get_poses()
    r.set_velocities(np.arange(2), np.array([[0.1, 0.1], [0.0, 0.0]]))
    r.step()
open("written.txt", "w").write("data")
"""

# No start given (the reference's own placement is injected into ours), a random speed per
# robot (replayed into ours), straight lines, no end (stopped by the step cap).
RANDOM_RUN = """
import numpy as np
import rps.robotarium as robotarium
from rps.utilities.misc import generate_initial_conditions

r = robotarium.Robotarium(number_of_robots=3, show_figure=False, sim_in_real_time=True)
speeds = 0.1 * np.abs(generate_initial_conditions(3)[1])
while True:
    x = r.get_poses()
    r.set_velocities(np.arange(3), np.vstack((speeds, np.zeros(3))))
    r.step()
"""

FAILING = """
import numpy as np
import rps.robotarium as robotarium
r = robotarium.Robotarium(number_of_robots=2, show_figure=False,
                          initial_conditions=np.array([[0.0, 0.5], [0.0, 0.0], [0.0, 0.0]]))
for _ in range(3):
    r.get_poses()
    r.step()
raise ValueError("the script's own error\\nlast line")
"""


@pytest.fixture
def fake_reference(tmp_path: Path) -> Path:
    tree = tmp_path / "fake_ref"
    (tree / "rps" / "utilities").mkdir(parents=True)
    (tree / "rps" / "__init__.py").write_text("")
    (tree / "rps" / "utilities" / "__init__.py").write_text("")
    (tree / "rps" / "robotarium.py").write_text(FAKE_ROBOTARIUM)
    (tree / "rps" / "utilities" / "misc.py").write_text(FAKE_MISC)
    examples = tree / "rps" / "examples" / "demo"
    examples.mkdir(parents=True)
    (tree / "rps" / "examples" / "__init__.py").write_text("")
    (examples / "head_on.py").write_text(HEAD_ON)
    (examples / "random_run.py").write_text(RANDOM_RUN)
    (examples / "helper.py").write_text("VALUE = 1\n")  # no Robotarium: not an example
    return tree


def test_fake_reference_and_ours_agree(
    fake_reference: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "rows.json"
    code = compare_reference.main(
        [
            "--all",
            str(fake_reference),
            "--reference-python",
            sys.executable,
            "--backend",
            "kinematic",
            "--max-steps",
            "100",
            "--jobs",
            "2",
            "--json",
            str(out),
        ]
    )
    assert code == 0
    rows = {row["script"]: row for row in json.loads(out.read_text())}
    assert sorted(rows) == ["demo/head_on.py", "demo/random_run.py"]

    head_on = rows["demo/head_on.py"]
    assert head_on["steps"] == [80, 80]
    assert head_on["ended"] == ["yes", "yes"]
    assert head_on["collisions"] == [17, 17]
    assert head_on["own_reference"]["collisions"] == 17
    # Ours checks the poses each step starts from, as the reference does: the same count.
    assert head_on["own_ours"]["collisions"] == 17
    assert head_on["closest"][0] == pytest.approx(0.6 - 80 * 0.0066, abs=1e-9)
    assert head_on["final_position_error"] == pytest.approx(0.0, abs=1e-9)
    assert head_on["verdict"] == "same"
    assert not (fake_reference / "rps" / "examples" / "demo" / "written.txt").exists()

    random_run = rows["demo/random_run.py"]
    assert random_run["steps"] == [100, 100]  # stopped by --max-steps
    assert random_run["ended"] == ["no", "no"]
    assert random_run["start_error"] == pytest.approx(0.0, abs=1e-12)  # start injected
    assert random_run["final_position_error"] == pytest.approx(0.0, abs=1e-9)  # speeds replayed
    assert random_run["collisions"] == [0, 0]
    assert random_run["verdict"] == "same (step cap)"

    table = capsys.readouterr().out
    assert "| demo/head_on.py | classic | kinematic | 80/80 | yes/yes | 17/17 |" in table


def test_a_failing_script_gives_its_last_line(tmp_path: Path) -> None:
    """The ours side, in process: the error line, and the steps recorded until then."""
    script = tmp_path / "failing.py"
    script.write_text(FAILING)
    spec = tmp_path / "spec.json"
    result = tmp_path / "result.npz"
    spec.write_text(
        json.dumps(
            {
                "script": str(script),
                "argv": [],
                "seed": 0,
                "max_steps": 10,
                "backend": "kinematic",
                "reference_result": None,
                "out": str(result),
            }
        )
    )
    assert compare_reference.main(["--run-ours", str(spec)]) == 0
    ours = compare_reference.load_side(result)
    assert ours.error == "ValueError: the script's own error"
    assert (ours.steps, ours.ended, ours.started) == (3, False, True)
    row = compare_reference.compare("failing.py", "classic", "kinematic", ours, ours)
    assert row.ended == ("error", "error")
    assert row.verdict == (
        "ref: ValueError: the script's own error; ours: ValueError: the script's own error"
    )


def test_collision_rule_counts_pairs_on_the_poses_each_step_starts_from() -> None:
    # Two robots facing each other 0.19 m apart, then 0.18 m: check points 0.14 m, 0.13 m.
    trajectory = np.array(
        [
            [[0.0, 0.19], [0.0, 0.0], [0.0, np.pi]],
            [[0.0, 0.18], [0.0, 0.0], [0.0, np.pi]],
            [[0.0, 0.0], [0.0, 0.0], [0.0, np.pi]],  # the last pose starts no step
        ]
    )
    assert compare_reference.collision_count(trajectory, 0.025, 0.135) == 1
    assert compare_reference.collision_count(trajectory, 0.0, 0.11) == 0
    assert compare_reference.closest_distance(trajectory) == 0.0


def test_pose_error_wraps_headings() -> None:
    a = np.array([[0.0, 1.0], [0.0, 0.0], [np.pi - 0.1, 0.0]])
    b = np.array([[0.3, 1.0], [0.4, 0.0], [-np.pi + 0.1, 0.0]])
    position, heading = compare_reference.pose_error(a, b)
    assert position == pytest.approx(0.5)
    assert heading == pytest.approx(0.2)


def test_reference_counts_of_the_three_releases() -> None:
    classic = {"collision": 4, "collision_string": "...", "actuator": 2}
    v1 = {"collision": {"0": 3, "1": 5}, "boundary": {"2": 7}}
    v2 = {"robots_too_close": 9, "exceeded_actuator_limits": 1}
    assert compare_reference.reference_counts(classic) == {
        "collisions": 4,
        "boundary": 0,
        "actuator": 2,
    }
    assert compare_reference.reference_counts(v1)["collisions"] == 5
    assert compare_reference.reference_counts(v1)["boundary"] == 7
    assert compare_reference.reference_counts(v2) == {"collisions": 9, "boundary": 0, "actuator": 1}


def test_misuse_exits_with_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert compare_reference.main(["--reference", str(tmp_path), "x.py"]) == 2
    assert "no rps package" in capsys.readouterr().err
    assert compare_reference.main(["x.py"]) == 2


REFERENCE = Path("/tmp/ref/8f00bdc")  # v1.0.0, where the project's setup unpacks it
REFERENCE_PYTHON = os.environ.get("ROBOTARIUM_REFERENCE_PYTHON", "/work/venvs/ref/bin/python")


@pytest.mark.slow
@pytest.mark.skipif(
    not (REFERENCE / "rps" / "robotarium.py").is_file() or not Path(REFERENCE_PYTHON).is_file(),
    reason="the reference simulator or its interpreter is not installed",
)
def test_a_real_example_against_the_reference(tmp_path: Path) -> None:
    """consensus.py of v1.0.0 (1000 steps, no collision there): the same on ours from one start.

    Measured: final poses 0.011 m apart on the kinematic backend, closest 0.159 / 0.161 m.
    """
    out = tmp_path / "rows.json"
    script = REFERENCE / "rps" / "examples" / "consensus" / "consensus.py"
    argv = ["--reference", str(REFERENCE), "--reference-python", REFERENCE_PYTHON]
    argv += ["--backend", "kinematic", "--json", str(out), str(script)]
    assert compare_reference.main(argv) == 0
    (row,) = json.loads(out.read_text())
    assert row["steps"] == [1000, 1000]
    assert row["ended"] == ["yes", "yes"]
    assert row["collisions"] == [0, 0]
    assert row["own_reference"]["collisions"] == 0
    assert row["start_error"] == pytest.approx(0.0, abs=1e-9)
    assert row["final_position_error"] < 0.05
    assert row["verdict"] == "same"
