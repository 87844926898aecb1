"""Overrides: scenario fields set by dotted key before validation.

From the command line, ``--set KEY=VALUE`` strings (`apply_overrides`, the value is YAML);
from a sweep file, keys with values already parsed (`apply_values`, set as they are). Keys are
dotted paths through the schema's sections (``stop.max_steps``) with optional list indices
(``robots.speeds[3]``); a key that names no field of the schema, or indexes past the end of a
list, is an error naming it.
"""

from __future__ import annotations

import copy
import difflib
import re
from collections.abc import Callable, Mapping, Sequence
from functools import partial
from typing import Any

from pydantic import BaseModel

from robotarium_experiments.errors import ScenarioError
from robotarium_experiments.scenario.messages import format_path, section_type
from robotarium_experiments.scenario.schema import Scenario
from robotarium_experiments.scenario.strict_yaml import parse_yaml

_SEGMENT = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*)((?:\[[0-9]+\])*)$")


def parse_key(key: str) -> list[str | int]:
    """``"robots.speeds[3]"`` -> ``["robots", "speeds", 3]``; `ScenarioError` if malformed."""
    path: list[str | int] = []
    for segment in key.split("."):
        match = _SEGMENT.match(segment)
        if match is None:
            raise ScenarioError([f"--set {key}: bad key segment {segment!r}"])
        path.append(match.group(1))
        path.extend(int(i) for i in re.findall(r"\[([0-9]+)\]", match.group(2)))
    return path


def parse_override(text: str) -> tuple[list[str | int], Any]:
    """``"robots.speeds[3]=0.2"`` -> ``(["robots", "speeds", 3], 0.2)``; the value is YAML."""
    key, sep, raw = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise ScenarioError([f"--set {text!r}: expected key=value, e.g. robots.count=5"])
    path = parse_key(key)
    try:
        value = parse_yaml(raw)
    except ScenarioError as error:
        raise ScenarioError([f"--set {key}: bad value {raw!r}: {error}"]) from None
    return path, value


def apply_overrides(data: dict[str, Any], overrides: Sequence[str]) -> dict[str, Any]:
    """``data`` with each ``key=value`` string of ``overrides`` set in turn (a new dict).

    Raises
    ------
    ScenarioError
        Every override that is malformed or names no field, one message each.
    """
    return _apply(data, [partial(parse_override, text) for text in overrides])


def apply_values(data: dict[str, Any], values: Mapping[str, Any]) -> dict[str, Any]:
    """``data`` with each dotted key of ``values`` set to its value (a new dict; the values are
    copied, so later changes to either side do not reach the other).

    Raises
    ------
    ScenarioError
        Every key that is malformed or names no field, one message each.
    """
    return _apply(data, [partial(_key_value, key, value) for key, value in values.items()])


def _key_value(key: str, value: Any) -> tuple[list[str | int], Any]:
    return parse_key(key.strip()), copy.deepcopy(value)


def _apply(
    data: dict[str, Any], entries: Sequence[Callable[[], tuple[list[str | int], Any]]]
) -> dict[str, Any]:
    """A copy of ``data`` with each entry's ``(path, value)`` set; every problem collected."""
    out = copy.deepcopy(data)
    problems: list[str] = []
    for entry in entries:
        try:
            path, value = entry()
            _set_path(out, path, value)
        except ScenarioError as error:
            problems.extend(error.problems)
    if problems:
        raise ScenarioError(problems)
    return out


def _set_path(data: dict[str, Any], path: list[str | int], value: Any) -> None:
    key = format_path(path)
    model: type[BaseModel] | None = Scenario
    node: Any = data
    for depth, part in enumerate(path):
        last = depth == len(path) - 1
        where = format_path(path[:depth]) if depth else "the scenario"
        if isinstance(part, int):
            if not isinstance(node, list) or part >= len(node):
                size = len(node) if isinstance(node, list) else 0
                raise ScenarioError(
                    [f"--set {key}: index {part} is past the end of {where} ({size} items)"]
                )
            if last:
                node[part] = value
            else:
                node = node[part]
            continue
        if model is None or part not in model.model_fields:
            valid = sorted(model.model_fields) if model is not None else []
            close = difflib.get_close_matches(part, valid, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            if model is None:
                raise ScenarioError([f"--set {key}: {where} is a value, not a section"])
            raise ScenarioError([f"--set {key}: {where} has no field {part!r}{hint}"])
        if not isinstance(node, dict):
            raise ScenarioError([f"--set {key}: {where} is not a mapping in the file"])
        if last:
            node[part] = value
            return
        field_model = section_type(model.model_fields[part].annotation)
        if field_model is not None and (part not in node or node[part] is None):
            node[part] = {}
        model = field_model
        node = node.get(part)
