"""Which release a script is written for: the stated rule of robotarium_sim.script_release."""

from __future__ import annotations

from pathlib import Path

import pytest

from robotarium_sim.script_release import clone_release, describe, detect_release

V2_SCRIPT = """
import rps.robotarium as robotarium
from rps.utilities.misc import generate_random_poses
r = robotarium.Robotarium(number_of_robots=2, skip_initialization=True)
print(r.BOUNDARIES)
r.debug()
"""
CLASSIC_SCRIPT = """
import rps.robotarium as robotarium
from rps.utilities.misc import *
x = generate_initial_conditions(3)
r = robotarium.Robotarium(number_of_robots=3)
r.call_at_scripts_end()
"""


def write(folder: Path, name: str, text: str) -> Path:
    path = folder / name
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def release_of(folder: Path, text: str, name: str = "script.py") -> str:
    return detect_release(write(folder, name, text))[0]


def test_v2_names_only_mean_v2(tmp_path: Path) -> None:
    release, evidence = detect_release(write(tmp_path, "s.py", V2_SCRIPT))
    assert release == "v2"
    assert evidence.v2 == {"generate_random_poses", "skip_initialization", "BOUNDARIES"}
    assert evidence.classic == set()


def test_classic_names_via_a_star_import_mean_the_classic_api(tmp_path: Path) -> None:
    release, evidence = detect_release(write(tmp_path, "s.py", CLASSIC_SCRIPT))
    assert release == "v1"  # no v1-only name, no np.mat, no clone: the last classic release
    assert evidence.classic == {"generate_initial_conditions", "call_at_scripts_end"}


def test_np_mat_marks_the_classic_simulator(tmp_path: Path) -> None:
    text = CLASSIC_SCRIPT + "import numpy as np\np = np.array(np.mat('1 2; 3 4'))\n"
    assert release_of(tmp_path, text) == "classic"


def test_a_name_v1_added_wins_over_np_mat(tmp_path: Path) -> None:
    text = CLASSIC_SCRIPT + "import numpy as np\nnp.mat('1')\nr.get_encoders()\n"
    assert release_of(tmp_path, text) == "v1"


def test_both_generations_the_majority_decides(tmp_path: Path) -> None:
    # Two V2 names against one classic name.
    text = "r.BOUNDARIES\nr.TIME_STEP\nr.call_at_scripts_end()\n"
    assert release_of(tmp_path, text) == "v2"
    text = "generate_initial_conditions(2)\nat_pose(x, y)\nr.TIME_STEP\n"
    assert release_of(tmp_path, text) == "v1"


def test_a_tie_or_no_evidence_means_v2_outside_a_clone(tmp_path: Path) -> None:
    assert release_of(tmp_path, "r.TIME_STEP\nr.call_at_scripts_end()\n") == "v2"
    assert release_of(tmp_path, "import numpy as np\nprint(np.zeros(2))\n") == "v2"


def test_a_helper_the_script_defines_is_no_evidence(tmp_path: Path) -> None:
    text = (
        V2_SCRIPT + "def determine_marker_size(r, m):\n    return m\ndetermine_marker_size(r, 1)\n"
    )
    release, evidence = detect_release(write(tmp_path, "s.py", text))
    assert release == "v2"
    assert "determine_marker_size" not in evidence.classic


def test_modules_imported_from_the_scripts_folder_are_scanned(tmp_path: Path) -> None:
    write(tmp_path, "helpers.py", "from rps.utilities.barrier_certificates import *\n"
          "cert = create_unicycle_barrier_certificate()\nimport more\n")  # fmt: skip
    write(tmp_path, "more.py", "r.call_at_scripts_end()\nimport helpers\n")  # a cycle
    release, evidence = detect_release(write(tmp_path, "s.py", "import helpers\n"))
    assert release == "v1"
    assert evidence.classic == {"create_unicycle_barrier_certificate", "call_at_scripts_end"}
    assert [p.name for p in evidence.files] == ["s.py", "helpers.py", "more.py"]


def make_clone(root: Path, release: str) -> Path:
    """A minimal rps tree of ``release``: only what the rule reads."""
    arguments = "self, number_of_robots=-1"
    if release != "classic":
        arguments += ", use_distance_sensors=False"
    write(root, "rps/robotarium.py", f"class Robotarium:\n    def __init__({arguments}):\n"
          "        pass\n")  # fmt: skip
    if release == "v2":
        write(root, "rps/robotarium_abc.py", "class ARobotarium:\n    pass\n")
    return root / "rps" / "examples"


@pytest.mark.parametrize("release", ["classic", "v1", "v2"])
def test_the_clone_the_script_lies_in_breaks_ties(tmp_path: Path, release: str) -> None:
    examples = make_clone(tmp_path, release)
    assert clone_release(examples / "a" / "s.py") == release
    # Only shared names: the clone decides, between classic and v1 too.
    assert release_of(examples / "a", "r.get_poses()\nr.step()\n") == release
    # Classic names without v1 or np.mat evidence: the clone decides classic or v1.
    expected = "v1" if release == "v2" else release
    assert release_of(examples / "a", CLASSIC_SCRIPT) == expected
    # Names beat the clone.
    assert release_of(examples / "a", V2_SCRIPT) == "v2"


def test_no_clone_outside_an_rps_tree(tmp_path: Path) -> None:
    assert clone_release(write(tmp_path, "examples/s.py", "")) is None


def test_describe_says_the_release_and_its_names_in_one_line(tmp_path: Path) -> None:
    release, evidence = detect_release(write(tmp_path, "s.py", CLASSIC_SCRIPT + "np.mat('1')"))
    line = describe(release, evidence)
    assert (
        line == "release classic (names: call_at_scripts_end, generate_initial_conditions, np.mat)"
    )


def test_missing_script_is_reported(tmp_path: Path) -> None:
    with pytest.raises(FileNotFoundError, match="script not found"):
        detect_release(tmp_path / "none.py")
