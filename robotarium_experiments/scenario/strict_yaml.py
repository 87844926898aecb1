"""The strict YAML of scenario and sweep files: reading and writing.

The loader is YAML 1.1 (PyYAML's SafeLoader) with three changes: duplicate keys in a mapping
are errors (PyYAML would keep the last one silently), numbers such as ``1e5`` without a dot
are floats, and only ``true``/``false`` are booleans (``yes``, ``no``, ``on``, ``off`` stay
strings), as in YAML 1.2. Files larger than `MAX_FILE_BYTES` are refused before parsing.
"""

from __future__ import annotations

import re
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from robotarium_experiments.errors import ScenarioError
from robotarium_experiments.scenario.messages import format_path
from robotarium_experiments.scenario.schema import Scenario

# YAML 1.2 floats ("1e5", "2.5E-3") that YAML 1.1 leaves as strings; PyYAML's own float
# resolver still handles the dotted forms, .inf and .nan.
_FLOAT_12 = re.compile(r"^[-+]?(?:[0-9][0-9_]*)(?:\.[0-9_]*)?[eE][-+]?[0-9]+$")


class StrictLoader(yaml.SafeLoader):
    """SafeLoader that rejects duplicate mapping keys and reads ``1e5`` as a float."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        # `get_single_data` reports every duplicate with its path first; this is the backstop
        # for documents built another way (a duplicate must never pass silently).
        seen: dict[Any, int] = {}
        for key_node, _ in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else id(key_node)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise DuplicateKeyError(
                    f"{key}: duplicate key at line {line} (first at line {seen[key]})"
                )
            seen[key] = line
        return super().construct_mapping(node, deep=deep)

    def get_single_data(self) -> Any:
        node = self.get_single_node()
        if node is None:
            return None
        duplicates = list(_find_duplicates(node, ()))
        if duplicates:
            raise DuplicateKeyError("\n".join(duplicates))
        return self.construct_document(node)


# YAML 1.2 booleans: only true and false. PyYAML's YAML 1.1 resolver also reads yes, no, on,
# off, y and n as booleans (`figures: yes`); here they stay strings, which the schema refuses
# where a bool is wanted ("must be true or false, got 'yes'").
StrictLoader.yaml_implicit_resolvers = {
    first: [(tag, rx) for tag, rx in resolvers if tag != "tag:yaml.org,2002:bool"]
    for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()
}
StrictLoader.add_implicit_resolver(
    "tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), list("tTfF")
)
StrictLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789"))


class DuplicateKeyError(yaml.YAMLError):
    """A mapping in the file repeats a key (one line per repetition)."""


def _find_duplicates(
    node: yaml.Node, path: tuple[str | int, ...], seen: set[int] | None = None
) -> Iterable[str]:
    seen = set() if seen is None else seen
    if id(node) in seen:  # an alias of a node already walked (possibly recursive)
        return
    seen.add(id(node))
    if isinstance(node, yaml.MappingNode):
        first: dict[str, int] = {}
        for key_node, value_node in node.value:
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else str(key_node)
            line = key_node.start_mark.line + 1
            if key in first:
                where = format_path((*path, key))
                yield f"{where}: duplicate key at line {line} (first at line {first[key]})"
            else:
                first[key] = line
            yield from _find_duplicates(value_node, (*path, key), seen)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            yield from _find_duplicates(item, (*path, i), seen)


def parse_yaml(text: str) -> Any:
    """Parse YAML text with `StrictLoader`; `ScenarioError` on a syntax error or duplicate key."""
    try:
        return yaml.load(text, Loader=StrictLoader)  # a SafeLoader: plain data only
    except DuplicateKeyError as error:
        raise ScenarioError(str(error).splitlines()) from None
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark
        where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
        raise ScenarioError([f"YAML syntax error{where}: {error.problem}"]) from None
    except yaml.YAMLError as error:
        raise ScenarioError([f"YAML error: {error}"]) from None


#: Scenario and sweep files larger than this are refused before parsing, bytes. The bundled
#: ones are about 3 kB; nothing a scenario can say needs a megabyte.
MAX_FILE_BYTES = 1 << 20


def read_limited_text(path: Path, limit: int = MAX_FILE_BYTES) -> str:
    """The UTF-8 text of ``path`` if it holds at most ``limit`` bytes (reading no more than
    ``limit + 1``, so ``/dev/zero`` or a huge file costs nothing); `ScenarioError` otherwise."""
    try:
        with open(path, "rb") as handle:
            data = handle.read(limit + 1)
    except OSError as error:
        raise ScenarioError([f"cannot read: {error}"]) from None
    if len(data) > limit:
        raise ScenarioError(
            [f"is larger than {limit:,} bytes (the limit for a scenario or sweep file): refused "
             "before parsing"]
        )  # fmt: skip
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as error:
        raise ScenarioError([f"cannot read: {error}"]) from None


def read_scenario_data(path: str | Path) -> Any:
    """The parsed YAML of a scenario file; `ScenarioError` if missing or unreadable.

    Messages do not repeat the file name; the caller prefixes it."""
    p = Path(path)
    if not p.exists():
        raise ScenarioError(["scenario file not found"])
    if p.is_dir():
        raise ScenarioError(["is a directory, not a scenario file"])
    return parse_yaml(read_limited_text(p))


def dump_scenario(scenario: Scenario) -> str:
    """The scenario with every default filled in, as YAML that loads back to it."""
    data = scenario.model_dump(mode="json")
    return yaml.dump(data, Dumper=_Dumper, sort_keys=False, width=100, allow_unicode=True)


class _Dumper(yaml.SafeDumper):
    """Block-style sections, flow-style lists (``[2.0, 3.0]``, poses one per line)."""


def _represent_list(dumper: yaml.SafeDumper, data: list[Any]) -> yaml.Node:
    return dumper.represent_sequence("tag:yaml.org,2002:seq", data, flow_style=True)


_Dumper.add_representer(list, _represent_list)
