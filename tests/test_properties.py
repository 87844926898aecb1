"""Property-based tests: whatever a scenario file holds, the loader gives a valid plan or a
clear error (`ScenarioError`, one message per problem, each naming a field), never another
exception, a hang or unbounded memory."""

from __future__ import annotations

import re

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from robotarium_experiments.plan import build_plan
from robotarium_experiments.scenario import ScenarioError, parse_yaml, validate_data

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
