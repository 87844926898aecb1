"""The GRITSbot URDF: where it is found, what it describes, and that it ships in the wheel."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import textwrap
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import pybullet
import pytest

from robotarium_sim.constants import BASE_LENGTH, ROBOT_DIAMETER, WHEEL_RADIUS
from robotarium_sim.model import GRITSBOT_URDF, gritsbot_urdf, urdf_path

REPO = Path(__file__).resolve().parents[1]
WHEEL_MEMBER = "robotarium_sim/assets/urdf/gritsbot.urdf"


@pytest.fixture(scope="module")
def urdf() -> ET.Element:
    return ET.parse(gritsbot_urdf()).getroot()


def floats(text: str) -> list[float]:
    return [float(value) for value in text.split()]


def test_gritsbot_urdf_is_a_file() -> None:
    path = gritsbot_urdf()
    assert isinstance(path, str)
    assert Path(path).is_file()
    assert Path(path).name == GRITSBOT_URDF


def test_unknown_model_name_raises() -> None:
    with pytest.raises(FileNotFoundError, match=r"'nope\.urdf'"):
        urdf_path("nope.urdf")


def test_wheels_match_the_drive_constants(urdf: ET.Element) -> None:
    joints = {joint.get("name"): joint for joint in urdf.iter("joint")}
    assert set(joints) == {"left_wheel_joint", "right_wheel_joint"}
    offsets = {}
    for name, joint in joints.items():
        assert joint.get("type") == "continuous"
        assert floats(joint.find("axis").get("xyz")) == [0.0, 1.0, 0.0]
        x, y, z = floats(joint.find("origin").get("xyz"))
        assert (x, z) == (0.0, 0.0)  # on the axle through the base origin
        offsets[name] = y
        wheel = urdf.find(f"link[@name='{joint.find('child').get('link')}']")
        sphere = wheel.find("collision/geometry/sphere")
        assert float(sphere.get("radius")) == pytest.approx(WHEEL_RADIUS)
        friction = float(wheel.find("contact/lateral_friction").get("value"))
        assert friction >= 1.0
    # Left is +y (x forward, z up); the contact points are BASE_LENGTH apart.
    assert offsets["left_wheel_joint"] == pytest.approx(BASE_LENGTH / 2)
    assert offsets["right_wheel_joint"] == pytest.approx(-BASE_LENGTH / 2)


def test_body_and_casters(urdf: ET.Element) -> None:
    base = urdf.find("link[@name='base_link']")
    collisions = base.findall("collision")
    cylinders = [c for c in collisions if c.find("geometry/cylinder") is not None]
    casters = [c for c in collisions if c.find("geometry/sphere") is not None]
    assert len(cylinders) == 1 and len(casters) == 2
    body = cylinders[0]
    radius = float(body.find("geometry/cylinder").get("radius"))
    length = float(body.find("geometry/cylinder").get("length"))
    assert 2 * radius == pytest.approx(ROBOT_DIAMETER)
    centre_height = WHEEL_RADIUS + floats(body.find("origin").get("xyz"))[2]
    bottom, top = centre_height - length / 2, centre_height + length / 2
    assert 0.0 < bottom < 0.03  # raised off the ground
    assert 0.07 <= top <= 0.095
    xs = []
    for caster in casters:
        x, y, z = floats(caster.find("origin").get("xyz"))
        r = float(caster.find("geometry/sphere").get("radius"))
        clearance = WHEEL_RADIUS + z - r
        assert 0.0 < clearance <= 0.005  # catches the body before it tips far
        assert math.hypot(x, y) + r < radius  # under the body
        xs.append(x)
    assert min(xs) < 0 < max(xs)  # one in front, one behind
    assert float(base.find("contact/lateral_friction").get("value")) == 0.0


def test_pybullet_loads_the_model() -> None:
    client = pybullet.connect(pybullet.DIRECT)
    try:
        body = pybullet.loadURDF(
            gritsbot_urdf(), flags=pybullet.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client
        )
        links = range(-1, pybullet.getNumJoints(body, physicsClientId=client))
        masses = [pybullet.getDynamicsInfo(body, i, physicsClientId=client)[0] for i in links]
        assert 0.2 <= sum(masses) <= 0.3
        assert all(mass > 0 for mass in masses)
        names = [
            pybullet.getJointInfo(body, j, physicsClientId=client)[1].decode()
            for j in range(pybullet.getNumJoints(body, physicsClientId=client))
        ]
        assert names == ["left_wheel_joint", "right_wheel_joint"]
        # The centre of mass is on the vertical through the axle midpoint, the pose point.
        com = pybullet.getDynamicsInfo(body, -1, physicsClientId=client)[3]
        assert com[0] == 0.0 and com[1] == 0.0
    finally:
        pybullet.disconnect(physicsClientId=client)


def _copy_sources(destination: Path) -> Path:
    """Copy the project (not tests, caches or build output) so the build leaves the tree alone."""
    ignore = shutil.ignore_patterns(
        ".git", "build", "dist", "*.egg-info", "__pycache__", ".*_cache", "tests", "*.whl"
    )
    return Path(shutil.copytree(REPO, destination, ignore=ignore))


def _build_wheel(source: Path, outdir: Path) -> Path:
    base = [sys.executable, "-m", "build", "--wheel", "--outdir", str(outdir), str(source)]
    attempts = [base, [*base, "--no-isolation", "--skip-dependency-check"]]
    logs = []
    for command in attempts:
        result = subprocess.run(command, capture_output=True, text=True, timeout=600)
        if result.returncode == 0:
            return next(outdir.glob("*.whl"))
        logs.append(f"$ {' '.join(command)}\n{result.stdout[-2000:]}\n{result.stderr[-2000:]}")
    pytest.fail("could not build the wheel:\n" + "\n".join(logs))


FIND_URDF = textwrap.dedent(
    """
    import os, sys
    import robotarium_sim.model as model
    path = model.gritsbot_urdf()
    assert os.path.isfile(path), path
    assert "pybullet" not in sys.modules
    print(model.__file__)
    print(path)
    with open(path, encoding="utf-8") as handle:
        print(len(handle.read()))
    """
)


def _find_urdf_in(python_path: Path, cwd: Path) -> list[str]:
    # -S: no site-packages, so neither the editable install nor the dependencies are visible.
    result = subprocess.run(
        [sys.executable, "-S", "-c", FIND_URDF],
        capture_output=True,
        text=True,
        timeout=60,
        cwd=cwd,
        env={"PYTHONPATH": str(python_path), "PATH": os.environ.get("PATH", "")},
    )
    assert result.returncode == 0, result.stderr
    return result.stdout.split()


def test_wheel_ships_the_urdf(tmp_path: Path) -> None:
    pytest.importorskip("build")
    wheel = _build_wheel(_copy_sources(tmp_path / "src"), tmp_path / "dist")
    with zipfile.ZipFile(wheel) as archive:
        assert WHEEL_MEMBER in archive.namelist()
        assert "robotarium_sim/assets/urdf/gternal.urdf" in archive.namelist()
        # pyproject.toml lists packages by hand: every package of the tree must be shipped.
        for top in ("robotarium_sim", "coverage_policies", "robotarium_experiments"):
            for init in (REPO / top).rglob("__init__.py"):
                assert init.relative_to(REPO).as_posix() in archive.namelist(), init
        shipped = archive.read(WHEEL_MEMBER).decode()
        archive.extractall(tmp_path / "unpacked")
    original = Path(gritsbot_urdf()).read_text(encoding="utf-8")
    assert shipped == original

    work = tmp_path / "elsewhere"
    work.mkdir()
    # Unpacked wheel on the path: the file is used in place.
    module_file, path, size = _find_urdf_in(tmp_path / "unpacked", work)
    assert Path(module_file).is_relative_to(tmp_path / "unpacked")
    assert Path(path) == tmp_path / "unpacked" / WHEEL_MEMBER
    assert int(size) == len(original)
    # The wheel itself on the path (zip import): the file is extracted for PyBullet.
    module_file, path, size = _find_urdf_in(wheel, work)
    assert module_file.startswith(str(wheel))
    assert not Path(path).is_relative_to(REPO)
    assert int(size) == len(original)
