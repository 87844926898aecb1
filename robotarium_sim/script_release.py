"""Which Robotarium release an ``rps`` script is written for, by a static scan of its source.

The rule (``robotarium-sim script`` applies it unless ``--release`` names the release):

1. The script and the modules it imports from its own folder (transitively) are parsed, never
   run. Evidence is a name one API generation has and the other lacks (the sets below): a
   name imported from an ``rps`` module, a bare name the file uses without defining it (star
   imports), an attribute name (``r.BOUNDARIES``, ``r.call_at_scripts_end``), a keyword
   argument (``skip_initialization=``), an ``rps`` module path (``rps.utilities.sensors``).
2. Generation: only V2 names -> ``"v2"``; only classic names -> the classic API; both -> the
   one with more distinct names; a tie, or no evidence at all -> the release of the ``rps``
   clone the script sits in (a folder ``rps`` above it holding ``robotarium.py``), and
   without one ``"v2"``, the current release.
3. Within the classic API: a name v1.0.0 added (sensors, encoders, LEDs, ``uni_ekf``,
   ``use_distance_sensors=``) -> ``"v1"``; else ``np.mat``, which NumPy 2 removed and v1.0.0
   replaced by ``np.asmatrix`` -> ``"classic"``; else the clone's release if it is classic
   or v1; else ``"v1"``, the last classic-API release.

A clone's release is read from its own ``rps/robotarium_abc.py`` (defines ``ARobotarium``:
V2) and ``rps/robotarium.py`` (takes ``use_distance_sensors``: v1; neither: classic).
"""

from __future__ import annotations

import ast
from dataclasses import dataclass, field
from pathlib import Path

#: Release names, oldest first: classic 5f4b290, v1.0.0 8f00bdc, V2.0.0 b23069e.
RELEASES = ("classic", "v1", "v2")

#: Names only V2.0.0 has: its utilities, its class constants and private figure handles,
#: its constructor keywords, its base class.
V2_NAMES = frozenset(
    {
        # utilities
        "create_si_barrier_certificate",
        "create_si_barrier_certificate_with_boundary",
        "create_uni_barrier_certificate",
        "create_uni_barrier_certificate_with_boundary",
        "create_uni_position_controller",
        "create_pose_controller_clf",
        "create_pose_controller_hybrid",
        "create_pose_parking_controller_clf",
        "create_pose_parking_controller_hybrid",
        "cycleGL",
        "generate_initial_poses",
        "generate_random_poses",
        "generate_random_positions",
        "create_at_pose",
        "create_at_position",
        "unique_filename",
        "simulate_distance_sensors",
        "simulate_distance_sensors_without_robots",
        "create_uni_to_si_mapping",
        "ARobotarium",
        # class constants and handles scripts read
        "TIME_STEP",
        "MAX_LINEAR_VELOCITY",
        "MAX_ANGULAR_VELOCITY",
        "MAX_WHEEL_VELOCITY",
        "ROBOT_DIAMETER",
        "WHEEL_RADIUS",
        "BASE_LENGTH",
        "COLLISION_DIAMETER",
        "COLLISION_OFFSET",
        "CENTER_OFFSET",
        "BOUNDARIES",
        "DISTANCE_SENSOR_ERROR",
        "DISTANCE_SENSOR_DROPOUT_PROB",
        "DISTANCE_SENSOR_OUTLIER_PROB",
        "DISTANCE_SENSOR_RANGE",
        "DISTANCE_SENSORS_ORIENTATION",
        "ENCODER_COUNTS_PER_REVOLUTION",
        "MOTOR_GEAR_RATIO",
        "IMU_ORIENTATION",
        "ENCODER_NOISE_STD",
        "ACCELEROMETER_NOISE_STDS",
        "GYRO_NOISE_STDS",
        "MAGNETOMETER_NOISE_STDS",
        "MAGNETOMETER_Z_AVG",
        "MAGNETOMETER_XY_AVG",
        "ORIENTATION_NOISE_STD",
        "_axes_handle",
        "_fig",
        "robot_colormap",
        "get_distance_endpoints",
        # constructor keywords
        "skip_initialization",
        "show_arena_boundaries",
        "show_robot_patches",
        "show_distance_endpoints",
        "show_distance_rays",
        "show_obstacles",
        # modules
        "rps.utilities.sensors",
        "rps.patch_creation",
        "rps.patch_creation.gternal_patch",
    }
)

#: Names only the classic API (5f4b290 and v1.0.0) has.
CLASSIC_NAMES = frozenset(
    {
        "create_single_integrator_barrier_certificate",
        "create_single_integrator_barrier_certificate_with_boundary",
        "create_single_integrator_barrier_certificate2",
        "create_unicycle_barrier_certificate",
        "create_unicycle_barrier_certificate_with_boundary",
        "create_unicycle_barrier_certificate2",
        "create_unicycle_differential_drive_barrier_certificate",
        "create_unicycle_differential_drive_barrier_certificate_with_boundary",
        "create_robust_barriers",
        "create_clf_unicycle_position_controller",
        "create_clf_unicycle_pose_controller",
        "create_hybrid_unicycle_pose_controller",
        "cycle_GL",
        "generate_initial_conditions",
        "at_pose",
        "at_position",
        "determine_marker_size",
        "create_uni_to_si_dynamics",
        "RobotariumABC",
        "call_at_scripts_end",
        "boundaries",
        "robot_diameter",
        "robot_radius",
        "time_step",
        "max_linear_velocity",
        "max_angular_velocity",
        "max_wheel_velocity",
        "collision_offset",
        "collision_diameter",
        "rps.utilities.barrier_certificates2",
    }
)

#: Names v1.0.0 added to the classic API (V2 has most of them too, so they decide only
#: between classic and v1).
V1_NAMES = frozenset(
    {
        "use_distance_sensors",
        "obstacles",
        "get_distances",
        "get_encoders",
        "get_accelerations",
        "get_orientations",
        "get_magnetic_fields",
        "get_gyros",
        "set_leds",
        "transform_distance_readings",
        "encoder_counts_per_revolution",
        "motor_gear_ratio",
        "encoder_noise_std",
        "rotation_matrix",
        "calculate_global_distance_points",
        "UnicycleEKF",
        "rps.utilities.uni_ekf",
    }
)


@dataclass
class Evidence:
    """What the scan found.

    Attributes
    ----------
    files : list of pathlib.Path
        The files parsed, the script first.
    v2, classic, v1 : set of str
        Names found from :data:`V2_NAMES`, :data:`CLASSIC_NAMES`, :data:`V1_NAMES`.
    numpy_mat : bool
        Whether ``np.mat`` (or ``numpy.mat``) is used.
    clone : str or None
        Release of the ``rps`` clone the script sits in, if any.
    """

    files: list[Path] = field(default_factory=list)
    v2: set[str] = field(default_factory=set)
    classic: set[str] = field(default_factory=set)
    v1: set[str] = field(default_factory=set)
    numpy_mat: bool = False
    clone: str | None = None


def detect_release(script: str | Path) -> tuple[str, Evidence]:
    """The release ``script`` is written for, by the rule in this module's docstring.

    Returns
    -------
    release : {"classic", "v1", "v2"}
    evidence : Evidence

    Raises
    ------
    FileNotFoundError
        If ``script`` is not a file.
    SyntaxError
        If the script does not parse.
    """
    evidence = scan(script)
    generation = _generation(evidence)
    if generation == "v2":
        return "v2", evidence
    if evidence.v1:
        return "v1", evidence
    if evidence.numpy_mat:
        return "classic", evidence
    if evidence.clone in ("classic", "v1"):
        return evidence.clone, evidence
    return "v1", evidence


def describe(release: str, evidence: Evidence) -> str:
    """One line saying which release was chosen and why (for ``--verbose``)."""
    found = sorted(evidence.v2 | evidence.classic | evidence.v1)
    if evidence.numpy_mat:
        found.append("np.mat")
    reasons = ", ".join(found[:8]) + (", ..." if len(found) > 8 else "") if found else "none"
    clone = f"; clone: {evidence.clone}" if evidence.clone else ""
    return f"release {release} (names: {reasons}{clone})"


def scan(script: str | Path) -> Evidence:
    """Parse ``script`` and the modules it imports from its folder; collect the evidence."""
    path = Path(script)
    if not path.is_file():
        raise FileNotFoundError(f"script not found: {path}")
    folder = path.resolve().parent
    evidence = Evidence(clone=clone_release(path))
    pending, seen = [path.resolve()], set()
    while pending:
        current = pending.pop()
        if current in seen:
            continue
        seen.add(current)
        evidence.files.append(current)
        tree = ast.parse(current.read_text(encoding="utf-8"), filename=str(current))
        names, local_imports, uses_mat = _names_in(tree)
        evidence.v2 |= names & V2_NAMES
        evidence.classic |= names & CLASSIC_NAMES
        evidence.v1 |= names & V1_NAMES
        evidence.numpy_mat |= uses_mat
        for module in local_imports:
            candidate = _local_module(folder, module)
            if candidate is not None:
                pending.append(candidate)
    return evidence


def clone_release(script: str | Path) -> str | None:
    """Release of the ``rps`` package tree ``script`` lies in (``…/rps/examples/…``), or None."""
    for parent in Path(script).resolve().parents:
        if parent.name == "rps" and (parent / "robotarium.py").is_file():
            abc = parent / "robotarium_abc.py"
            if abc.is_file() and "ARobotarium" in _defined_classes(abc):
                return "v2"
            arguments = _argument_names(parent / "robotarium.py")
            return "v1" if "use_distance_sensors" in arguments else "classic"
    return None


def _generation(evidence: Evidence) -> str:
    """``"v2"`` or ``"classic"`` by step 2 of the rule."""
    v2, classic = len(evidence.v2), len(evidence.classic)
    if v2 != classic:
        return "v2" if v2 > classic else "classic"
    if evidence.clone is not None:
        return "v2" if evidence.clone == "v2" else "classic"
    return "v2"


def _names_in(tree: ast.AST) -> tuple[set[str], set[str], bool]:
    """Evidence names, modules imported without a package (candidates for local files), and
    whether ``np.mat`` is used."""
    named: set[str] = set()  # attributes, keywords, what is imported from rps
    loaded: set[str] = set()  # bare names read
    defined: set[str] = set()  # bare names the file binds itself
    local_imports: set[str] = set()
    uses_mat = False
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            if _is_rps(node.module):
                named.add(node.module)
                named.update(alias.name for alias in node.names)
            else:
                local_imports.add(node.module)
                defined.update(alias.asname or alias.name for alias in node.names)
        elif isinstance(node, ast.Import):
            for alias in node.names:
                if _is_rps(alias.name):
                    named.add(alias.name)
                else:
                    local_imports.add(alias.name)
                    defined.add(alias.asname or alias.name.split(".")[0])
        elif isinstance(node, ast.Attribute):
            named.add(node.attr)
            if (
                node.attr == "mat"
                and isinstance(node.value, ast.Name)
                and node.value.id in ("np", "numpy")
            ):
                uses_mat = True
        elif isinstance(node, ast.Name):
            (loaded if isinstance(node.ctx, ast.Load) else defined).add(node.id)
        elif isinstance(node, ast.keyword) and node.arg:
            named.add(node.arg)
        elif isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
            defined.add(node.name)
        elif isinstance(node, ast.arg):
            defined.add(node.arg)
    # A helper the script defines itself (V2's plotting examples define their own
    # determine_marker_size) is no evidence; star imports leave bare names undefined.
    return named | (loaded - defined), local_imports, uses_mat


def _is_rps(module: str) -> bool:
    return module == "rps" or module.startswith("rps.")


def _local_module(folder: Path, module: str) -> Path | None:
    """``folder/module.py`` or ``folder/module/__init__.py`` for a dotted ``module``, if any."""
    base = folder.joinpath(*module.split("."))
    for candidate in (base.with_suffix(".py"), base / "__init__.py"):
        if candidate.is_file():
            return candidate.resolve()
    return None


def _defined_classes(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return {node.name for node in ast.walk(tree) if isinstance(node, ast.ClassDef)}


def _argument_names(path: Path) -> set[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    return {node.arg for node in ast.walk(tree) if isinstance(node, ast.arg)}
