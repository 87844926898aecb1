"""Property-based tests: whatever a scenario file holds, the loader gives a valid plan or a
clear error (`ScenarioError`, one message per problem, each naming a field), never another
exception, a hang or unbounded memory; whatever ids and velocities a script hands
``set_velocities``, the robots get exactly the commanded columns or the call raises a
TypeError or ValueError naming ``ids`` or ``velocities``, with nothing half-done."""

from __future__ import annotations

import functools
import re

import numpy as np
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from robotarium_experiments.plan import build_plan
from robotarium_experiments.scenario import ScenarioError, parse_yaml, validate_data
from robotarium_sim.constants import MAX_ANGULAR_VELOCITY, MAX_LINEAR_VELOCITY
from robotarium_sim.robotarium import Robotarium
from robotarium_sim.v2.robotarium import Robotarium as V2Robotarium

#: A problem is one line, ``where: what is wrong``: the field's path (any key text a file may
#: hold, so not checked further here) and a message.
MESSAGE = re.compile(r"^[^\n]+?: [^\n]+$")

scalars = (
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**12), max_value=10**12)
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.text(max_size=12)
)
values = st.recursive(
    scalars,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=12,
)
FIELDS = {
    "robots": ["count", "speed_ratios", "speeds", "top_speed", "speed_scale", "gains", "initial"],
    "density": ["kind", "sigma_reading", "weights", "means", "covariances"],
    "partition": ["method", "resolution"],
    "policies": ["names", "saturate", "power_weights", "power_weight_max"],
    "backend": ["kind", "policy_point", "substeps"],
    "barrier": ["kind", "gain", "safety_radius", "boundary"],
    "stop": ["tolerance", "max_steps"],
    "targets": ["counts", "sets_of_100", "seed", "density"],
    "outputs": ["figures", "video", "video_every", "camera_renderer"],
    "response": ["modes", "events", "rate"],
}
sections = st.sampled_from(sorted(FIELDS)).flatmap(
    lambda name: st.tuples(
        st.just(name),
        st.dictionaries(st.sampled_from(FIELDS[name]), values, max_size=3),
    )
)
scenarios = st.lists(sections, max_size=3).map(dict) | st.dictionaries(
    st.text(max_size=8), values, max_size=3
)


def plan_or_clear_error(data: object) -> None:
    try:
        build_plan(validate_data(data))
    except ScenarioError as error:
        assert error.problems, "a ScenarioError names at least one problem"
        for problem in error.problems:
            assert MESSAGE.match(problem), problem
            assert "constrained" not in problem and "Traceback" not in problem


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scenarios)
def test_any_scenario_data_gives_a_plan_or_a_clear_error(data: dict) -> None:
    plan_or_clear_error(data)


@settings(max_examples=100, deadline=None)
@given(values)
def test_any_yaml_document_gives_a_plan_or_a_clear_error(value: object) -> None:
    try:
        text = yaml.safe_dump(value)
    except yaml.YAMLError:
        return
    try:
        data = parse_yaml(text)
    except ScenarioError as error:
        assert error.problems
        return
    if isinstance(data, dict) or data is None:
        plan_or_clear_error(data or {})
    else:
        try:
            validate_data(data)
        except ScenarioError as error:
            assert error.problems


# -- set_velocities ---------------------------------------------------------------------------

N = 4
SENTINEL = 7.0  # no command the tests give; columns still holding it were not commanded

small_ints = st.integers(min_value=-2, max_value=N + 1)
id_items = (
    small_ints
    | st.booleans()
    | st.floats(allow_nan=True, allow_infinity=True)
    | st.complex_numbers(max_magnitude=10)
    | st.text(max_size=2)
    | st.none()
    | small_ints.map(np.int64)
)
id_shapes = hnp.array_shapes(min_dims=0, max_dims=2, min_side=0, max_side=5)
ids_strategy = (
    st.lists(id_items, max_size=6)
    | st.lists(small_ints, max_size=6, unique=True)
    | st.lists(st.integers(0, N - 1), max_size=N, unique=True).map(np.array)
    | hnp.arrays(hnp.integer_dtypes(), id_shapes, elements=small_ints)
    | hnp.arrays(hnp.unsigned_integer_dtypes(), id_shapes, elements=st.integers(0, N + 1))
    | hnp.arrays(
        hnp.boolean_dtypes() | hnp.floating_dtypes() | hnp.complex_number_dtypes(), id_shapes
    )
    | id_items
)
velocity_shapes = st.sampled_from([(2,), (2, 1), (2, 2), (2, 3), (2, 4), (2, 5), (3, 2), (2, 0)])
velocities_strategy = hnp.arrays(
    hnp.floating_dtypes(sizes=(32, 64))
    | hnp.integer_dtypes()
    | hnp.boolean_dtypes()
    | hnp.complex_number_dtypes(),
    velocity_shapes | id_shapes,
)
velocities_strategy = velocities_strategy | velocities_strategy.map(lambda a: a.tolist())


def expected_ids(ids: object) -> list[int] | None:
    """The robots ``ids`` name under the rule (integers, unique, in range), or None."""

    def integral(x: object) -> bool:
        return isinstance(x, (int, np.integer)) and not isinstance(x, (bool, np.bool_))

    if isinstance(ids, np.ndarray):
        if ids.size == 0:
            return []
        if ids.dtype.kind not in "iu":
            return None
        flat = [int(x) for x in ids.reshape(-1)]
    elif isinstance(ids, list):
        if not all(integral(x) for x in ids):
            return None
        flat = [int(x) for x in ids]
    else:
        if not integral(ids):
            return None
        flat = [int(ids)]
    if len(set(flat)) != len(flat) or not all(0 <= x < N for x in flat):
        return None
    return flat


def expected_commands(velocities: object, k: int, release: str) -> np.ndarray | None:
    """The ``(2, k)`` columns a valid call assigns, or None if ``velocities`` is refused."""
    array = np.asarray(velocities)
    if array.dtype.kind not in "iuf" or not np.all(np.isfinite(array.astype(float))):
        return None
    array = array.astype(float)
    if release == "v2":
        if array.ndim != 2 or array.shape[0] != 2 or array.shape[1] not in {1, k}:
            return None
        return np.broadcast_to(array, (2, k))
    if array.ndim == 1 and array.size == 2 and k == 1:
        array = array.reshape(2, 1)
    if array.shape != (2, k):
        return None
    limits = np.array([[MAX_LINEAR_VELOCITY], [MAX_ANGULAR_VELOCITY]])
    return np.clip(array, -limits, limits)


@functools.cache
def robotarium(release: str) -> Robotarium:
    poses = np.array([[-0.6, -0.2, 0.2, 0.6], [0.0] * N, [0.0] * N])
    options = {"backend": "kinematic", "sim_in_real_time": False, "initial_conditions": poses}
    if release == "v2":
        return V2Robotarium(number_of_robots=N, skip_initialization=True, **options)
    return Robotarium(N, show_figure=False, **options)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(release=st.sampled_from(["classic", "v2"]), ids=ids_strategy, velocities=velocities_strategy)
def test_set_velocities_commands_exactly_the_named_robots_or_names_what_is_wrong(
    release: str, ids: object, velocities: object
) -> None:
    r = robotarium(release)
    r.velocities[:] = SENTINEL
    robots = expected_ids(ids)
    commands = None if robots is None else expected_commands(velocities, len(robots), release)
    try:
        r.set_velocities(ids, velocities)
    except (TypeError, ValueError) as error:
        message = str(error)
        assert commands is None, f"refused a valid call: {message}"
        assert len(message) < 300 and "\n" not in message
        assert message.startswith("ids " if robots is None else "velocities "), message
        assert np.all(r.velocities == SENTINEL), "a refused call changed the commands"
        return
    assert robots is not None and commands is not None, "accepted an invalid call"
    np.testing.assert_array_equal(r.velocities[:, robots], commands)
    untouched = np.setdiff1d(np.arange(N), robots)
    assert np.all(r.velocities[:, untouched] == SENTINEL)
