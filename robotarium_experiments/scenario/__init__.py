"""Scenario files: the schema, the strict YAML loader, ``--set`` overrides, error messages.

A scenario holds everything a run depends on; every field has a default, so an empty file is
the paper's experiment with the speeds as printed. `load_scenario` reads and validates a file
and raises `ScenarioError` listing every problem as ``dotted.path[index]: what is wrong``.

The modules:

- ``schema``: the pydantic models (`Scenario` and its sections), strict and closed.
- ``strict_yaml``: reading (duplicate keys refused, YAML 1.2 floats and booleans, a size
  limit) and writing (`dump_scenario`).
- ``overrides``: ``--set KEY=VALUE`` strings and sweep values set by dotted key.
- ``messages``: pydantic's errors as ``path: what is wrong`` lines.
- ``loader``: `load_scenario` and `validate_data`, which put those together.
"""

from __future__ import annotations

from robotarium_experiments.errors import ScenarioError
from robotarium_experiments.scenario.loader import load_scenario, validate_data
from robotarium_experiments.scenario.messages import format_path, format_validation_error
from robotarium_experiments.scenario.overrides import (
    apply_overrides,
    apply_values,
    parse_override,
)
from robotarium_experiments.scenario.schema import (
    DEFAULT_BARRIER_GAINS,
    NAME_PATTERN,
    TESTBED_BACKENDS,
    BackendSpec,
    BarrierSpec,
    DensitySpec,
    DomainSpec,
    InitialSpec,
    OutputsSpec,
    PartitionSpec,
    PoliciesSpec,
    PolicyName,
    ResponseMode,
    ResponseSpec,
    RobotsSpec,
    Scenario,
    StopSpec,
    StrictModel,
    TargetsSpec,
)
from robotarium_experiments.scenario.strict_yaml import (
    MAX_FILE_BYTES,
    DuplicateKeyError,
    StrictLoader,
    dump_scenario,
    parse_yaml,
    read_limited_text,
    read_scenario_data,
)

__all__ = [
    "DEFAULT_BARRIER_GAINS",
    "MAX_FILE_BYTES",
    "NAME_PATTERN",
    "TESTBED_BACKENDS",
    "BackendSpec",
    "BarrierSpec",
    "DensitySpec",
    "DomainSpec",
    "DuplicateKeyError",
    "InitialSpec",
    "OutputsSpec",
    "PartitionSpec",
    "PoliciesSpec",
    "PolicyName",
    "ResponseMode",
    "ResponseSpec",
    "RobotsSpec",
    "Scenario",
    "ScenarioError",
    "StopSpec",
    "StrictLoader",
    "StrictModel",
    "TargetsSpec",
    "apply_overrides",
    "apply_values",
    "dump_scenario",
    "format_path",
    "format_validation_error",
    "load_scenario",
    "parse_override",
    "parse_yaml",
    "read_limited_text",
    "read_scenario_data",
    "validate_data",
]
