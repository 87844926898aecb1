"""Scripts written for each release run through ``robotarium-sim script`` and print what that
release's simulator prints (tests/rps_scripts; the expected text is each reference's words,
checked against the reference simulators themselves when the scripts were written)."""

from __future__ import annotations

import re
import runpy
import sys
from pathlib import Path

import matplotlib.image
import numpy as np
import pytest

from robotarium_experiments.cli import main
from robotarium_sim.rps_shim import accepts_robot_choice

SCRIPTS = Path(__file__).resolve().parent / "rps_scripts"
KINEMATIC = ["--fast", "--backend", "kinematic"]

CLASSIC_TEXT = """\
parked: 3
##### DEBUG OUTPUT #####
Your simulation will take approximately 1 real seconds when deployed on the Robotarium. \n
\t Simulation had 28 iteration(s) robots were outside the boundaries.

\t Simulation had 30 iteration(s) where robots collided.

\t Simulation had 10 iteration(s) where the actuator limits were exceeded.
\t Simulation had 1 starting violation(s): robots placed overlapping, at the same point \
or outside the arena.
\t Simulation had 30 robot-pair contact(s) between bodies in the physics engine.
"""
# The scripts start robots 2, 3 and 4 in collision on purpose (three pairs by the offset
# rule, one by the classic simulator's): our starting-violation line says so.
V1_REPORT = """\
##### DEBUG OUTPUT #####
Your simulation will take approximately 1 real seconds when deployed on the Robotarium. \n
\t Simulation had 14 iteration(s) robots were outside the boundaries.

\t Simulation had 60 iteration(s) where robots collided.

\t Simulation had 10 iteration(s) where the actuator limits of at least one robot were \
exceeded and thresholded to their maximum rotational velocity.
\t Simulation had 3 starting violation(s): robots placed overlapping, at the same point \
or outside the arena.
\t Simulation had 30 robot-pair contact(s) between bodies in the physics engine.
"""
V2_TEXT = """\
start error: 0.0
Your simulation took approximately 0.99 real seconds to execute.

Errors detected, your script will NOT run on the Robotarium!

Errors:
\t Simulation had 90 time steps where robots were too close (potential collision).
\t Simulation had 14 time steps where robots were outside boundaries.

Please fix the noted errors in your simulation; otherwise, your experiment will be rejected.
\t Simulation had 3 starting violation(s): robots placed overlapping, at the same point \
or outside the arena.
\t Simulation had 60 robot-pair contact(s) between bodies in the physics engine.
"""
# The GTernal's body sits 0.01 m ahead of its axle, so the facing pair (2, 3), 0.12 m apart
# centre to centre, touches too: two touching pairs a step, where GRITSbots have one.


def run(
    capsys: pytest.CaptureFixture[str], script: str | Path, *flags: str
) -> tuple[int, str, str]:
    code = main(["script", str(SCRIPTS / script), *flags])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_classic_script_prints_the_classic_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "classic_counts.py", *KINEMATIC, "-v")
    assert code == 0
    assert out == CLASSIC_TEXT
    assert err == "robotarium-sim: release classic (names: at_pose, call_at_scripts_end, np.mat)\n"


def test_release_flag_overrides_the_rule(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "classic_counts.py", *KINEMATIC, "--release", "v1")
    assert code == 0
    assert out == "parked: 3\n" + V1_REPORT
    assert err == ""  # the chosen release is said only with --verbose


def test_v1_script_prints_the_v1_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "v1_counts.py", *KINEMATIC)
    assert code == 0
    leds = "leds: [[255.0, 0.0, 0.0], [0.0, 255.0, 0.0]] spare: (3, 2) distances: (7, 6)\n"
    assert out == leds + V1_REPORT


def test_v2_script_prints_v2s_report(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "v2_counts.py", *KINEMATIC, "--verbose")
    assert code == 0
    assert out == V2_TEXT
    assert err == "robotarium-sim: release v2 (names: MAX_LINEAR_VELOCITY, skip_initialization)\n"


def test_v2_script_reads_every_constant_and_the_figure(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    picture = tmp_path / "arena.png"
    code, out, _ = run(capsys, "v2_constants.py", *KINEMATIC, "--", str(picture))
    assert code == 0
    values = dict(line.split(" ", 1) for line in out.splitlines())
    expected = {
        "TIME_STEP": "0.033", "MAX_LINEAR_VELOCITY": "0.2", "ROBOT_DIAMETER": "0.11",
        "WHEEL_RADIUS": "0.016", "BASE_LENGTH": "0.11", "COLLISION_DIAMETER": "0.135",
        "COLLISION_OFFSET": "0.025", "CENTER_OFFSET": "0.01", "DISTANCE_SENSOR_ERROR": "0.03",
        "DISTANCE_SENSOR_DROPOUT_PROB": "0.035", "DISTANCE_SENSOR_OUTLIER_PROB": "0.014",
        "DISTANCE_SENSOR_RANGE": "1.2", "ENCODER_COUNTS_PER_REVOLUTION": "28.0",
        "MOTOR_GEAR_RATIO": "100.37", "ENCODER_NOISE_STD": "0.25",
        "MAGNETOMETER_Z_AVG": "-39.8594", "MAGNETOMETER_XY_AVG": "6.0712",
        "ORIENTATION_NOISE_STD": "0.31083", "MAX_WHEEL_VELOCITY": "12.5",
        "BOUNDARIES": "[-1.6, 1.6, -1.0, 1.0]",
        "IMU_ORIENTATION": "[0.05621, -0.0130372, 0.0]",
        "ACCELEROMETER_NOISE_STDS": "[0.012929, 0.012127, 0.052979]",
        "GYRO_NOISE_STDS": "[0.001663, 0.001216, 0.002372]",
        "MAGNETOMETER_NOISE_STDS": "[3.275843, 2.365798, 5.232685]",
        "abc:": "True colormap: tab20",
        "front": "reading: True (2, 7, 2)",
        "figure": "inches: [8.25, 5.25]",
    }  # fmt: skip
    for name, value in expected.items():
        assert values[name] == value, name
    assert float(values["MAX_ANGULAR_VELOCITY"]) == pytest.approx(2 * 0.016 / 0.11 * 12.5)
    mounting = np.array(eval(values["DISTANCE_SENSORS_ORIENTATION"])).reshape(3, 7)
    np.testing.assert_allclose(mounting[1], [0.04, 0.06, 0.05, 0, -0.05, -0.06, -0.04])
    np.testing.assert_allclose(mounting[2, :3], [np.pi, np.pi / 2, np.pi / 4], atol=1e-7)
    assert matplotlib.image.imread(picture).shape[:2] == (525, 825)  # 100 dpi


def test_v2_initialization_reaches_its_poses(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "v2_initialization.py", *KINEMATIC, "--seed", "1")
    assert code == 0
    lines = out.splitlines()
    assert lines[:3] == [
        "Initializing 2 robots to initial conditions...",
        "At initial conditions... Starting Experiment",
        "at pose: True",
    ]
    assert float(lines[3].split(": ")[1]) <= 0.05
    assert float(lines[4].split(": ")[1]) <= 0.2
    steps = int(lines[5].split(": ")[1])
    assert steps > 100
    # Duration and warning count the phase's steps and the script's five.
    assert f"approximately {(steps + 5) * 0.033:.2f} real seconds" in out
    assert f"WARNING: 1 out of {steps + 5} (~0%) timesteps" in out


def test_v2_initialization_on_pybullet(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "v2_initialization.py", "--fast", "--seed", "2")
    assert code == 0
    assert "at pose: True" in out
    steps = int(re.search(r"initialization steps: (\d+)", out).group(1))  # type: ignore[union-attr]
    assert f"WARNING: 1 out of {steps + 5} " in out


def test_np_mat_resolves_inside_a_run_only(capsys: pytest.CaptureFixture[str]) -> None:
    assert "mat" not in vars(np)
    code, out, _ = run(capsys, "numpy_legacy.py", "--fast")
    assert code == 0
    assert out == "np.mat: [[1.0, 0.5], [-0.5, 0.0]]\n"
    assert "mat" not in vars(np)
    with pytest.raises(AttributeError, match=r"np\.mat"):
        runpy.run_path(str(SCRIPTS / "numpy_legacy.py"))


def test_rps_examples_resolve_to_the_scripts_own_tree(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    examples = tmp_path / "clone" / "rps" / "examples"
    filters = examples / "estimation" / "filters"
    filters.mkdir(parents=True)
    (examples / "__init__.py").write_text("TREE = 'mine'\n")
    (examples / "estimation" / "__init__.py").write_text("")
    (filters / "helper.py").write_text(
        "from rps.utilities.misc import create_at_pose\n"
        "def double(x):\n    return 2 * x\n"
        "CHECK = create_at_pose()\n"
    )
    (filters / "run.py").write_text(
        "import rps.examples\n"
        "from rps.examples.estimation.filters.helper import CHECK, double\n"
        "import numpy as np\n"
        "print(rps.examples.TREE, double(21), CHECK(np.zeros((3, 1)), np.zeros((3, 1)))[0])\n"
    )
    assert main(["script", str(filters / "run.py"), "--fast"]) == 0
    assert capsys.readouterr().out == "mine 42 True\n"
    assert not any(name == "rps" or name.startswith("rps.") for name in sys.modules)


def test_robot_flag(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "v2_counts.py", *KINEMATIC, "--robot", "gternal")
    if accepts_robot_choice():
        assert code == 0 and out == V2_TEXT
    else:
        assert code == 2
        assert err == "robotarium-sim: --robot: this testbed has one robot model\n"
