"""Loading a scenario: read the file, apply ``--set`` overrides, validate.

`load_scenario` raises `ScenarioError` listing every problem as ``dotted.path[index]: what is
wrong``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from robotarium_experiments.errors import ScenarioError
from robotarium_experiments.scenario.messages import describe, format_validation_error
from robotarium_experiments.scenario.overrides import apply_overrides
from robotarium_experiments.scenario.schema import Scenario
from robotarium_experiments.scenario.strict_yaml import read_scenario_data


def validate_data(data: Any, *, default_name: str | None = None) -> Scenario:
    """Validate parsed YAML; `ScenarioError` with one line per problem."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError([f"scenario: must be a mapping of sections, got {describe(data)}"])
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as error:
        raise ScenarioError(format_validation_error(error)) from None
    if scenario.name is None and default_name is not None:
        name = re.sub(r"[^A-Za-z0-9._-]", "_", default_name) or "scenario"
        scenario = scenario.model_copy(update={"name": name})
    return scenario


def load_scenario(path: str | Path, overrides: Sequence[str] = ()) -> Scenario:
    """Read, override and validate a scenario file.

    Parameters
    ----------
    path : the YAML file; its stem is the name when the file gives none.
    overrides : ``key=value`` strings applied before validation (`apply_overrides`).

    Raises
    ------
    ScenarioError
        Every problem found, one message each.
    """
    data = read_scenario_data(path)
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ScenarioError([f"scenario: must be a mapping of sections, got {describe(data)}"])
    data = apply_overrides(data, overrides)
    return validate_data(data, default_name=Path(path).stem)
