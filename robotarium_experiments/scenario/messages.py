"""Error formatting: pydantic's validation errors as ``path: what is wrong`` lines.

Paths are dotted, with list indices in brackets (``robots.speeds[3]``); an unknown field gets
the closest known one as a hint; values are quoted short.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable, Sequence
from typing import Any, get_args, get_origin

from pydantic import BaseModel, ValidationError

from robotarium_experiments.errors import FieldProblems, Location
from robotarium_experiments.scenario.schema import Scenario


def format_path(loc: Iterable[str | int]) -> str:
    """``("robots", "speeds", 3)`` -> ``"robots.speeds[3]"``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            # A key a file may hold but no field has (blank, a newline): quoted, so the message
            # stays one readable line.
            text = str(part)
            plain = text and text.isprintable() and not any(c.isspace() for c in text)
            name = text if plain else repr(part)
            out += f".{name}" if out else name
    return out or "scenario"


def model_at(root: type[BaseModel], loc: Sequence[str | int]) -> type[BaseModel] | None:
    """The model a location below ``root`` points into (None if it is not a section)."""
    model: type[BaseModel] = root
    for part in loc:
        if isinstance(part, int):
            continue
        field = model.model_fields.get(part)
        if field is None:
            return None
        sub = section_type(field.annotation)
        if sub is None:
            return None
        model = sub
    return model


def section_type(annotation: Any) -> type[BaseModel] | None:
    """The model a field's annotation holds (``X``, ``X | None``, ``list[X]`` ...), if any."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    if get_origin(annotation) is not None:
        for arg in get_args(annotation):
            found = section_type(arg)
            if found is not None:
                return found
    return None


_TYPE_WORDS = {
    "int_type": "an integer",
    "int_from_float": "an integer",
    "float_type": "a number",
    "bool_type": "true or false",
    "string_type": "a string",
    "list_type": "a list",
    "model_type": "a mapping",
    "dict_type": "a mapping",
}


def describe(value: Any) -> str:
    """A value as a message quotes it: its kind for a mapping or list, else a short repr."""
    if isinstance(value, dict):
        return "a mapping"
    if isinstance(value, list):
        return "a list"
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def _message(error: dict[str, Any], root: type[BaseModel]) -> tuple[Location, str]:
    loc = tuple(error["loc"])
    kind = error["type"]
    ctx = error.get("ctx") or {}
    value = error.get("input")
    if kind == "extra_forbidden":
        model = model_at(root, loc[:-1])
        hint = ""
        if model is not None:
            close = difflib.get_close_matches(str(loc[-1]), list(model.model_fields), n=1)
            if close:
                hint = f" (did you mean {close[0]!r}?)"
        return loc, f"unknown field{hint}"
    if kind == "missing":
        return loc, "required"
    if kind == "finite_number":
        return loc, f"must be a finite number, got {describe(value)}"
    if kind in ("greater_than", "greater_than_equal", "less_than", "less_than_equal"):
        op = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<"}.get(kind, "<=")
        bound = next(iter(ctx.values()))
        text = f"{bound:g}" if isinstance(bound, (int, float)) else str(bound)
        return loc, f"must be {op} {text}, got {describe(value)}"
    if kind in _TYPE_WORDS:
        return loc, f"must be {_TYPE_WORDS[kind]}, got {describe(value)}"
    if kind == "literal_error":
        return loc, f"must be {ctx.get('expected')}, got {describe(value)}"
    if kind in ("too_short", "too_long"):
        size = "at least" if kind == "too_short" else "at most"
        n = ctx.get("min_length" if kind == "too_short" else "max_length")
        return loc, f"must have {size} {n} items, got {ctx.get('actual_length')}"
    if kind == "string_pattern_mismatch":
        return loc, f"must match {ctx.get('pattern')}, got {describe(value)}"
    msg = str(error.get("msg", kind))
    msg = msg.removeprefix("Value error, ")
    return loc, msg[:1].lower() + msg[1:]


def format_validation_error(error: ValidationError, root: type[BaseModel] = Scenario) -> list[str]:
    """One ``path: message`` line per problem pydantic found, in file order.

    ``root`` is the model validated (its fields are the "did you mean" hints of an unknown
    top-level key); `FieldProblems` raised by its validators give one line per problem.
    """
    lines: list[str] = []
    for item in error.errors():
        cause = (item.get("ctx") or {}).get("error")
        if item["type"] == "value_error" and isinstance(cause, FieldProblems):
            base = tuple(item["loc"])
            for sub, message in cause.problems:
                lines.append(f"{format_path(base + tuple(sub))}: {message}")
            continue
        loc, message = _message(item, root)
        lines.append(f"{format_path(loc)}: {message}")
    return lines
