"""Sweep files: which base scenario, and what varies over the runs.

A sweep file is strict YAML (the scenario loader's rules). Example::

    name: paper_seeds
    base: paper.yaml              # relative to this file
    fixed:                        # dotted scenario keys set in every run
      backend.kind: ideal
    seeds: 50                     # robots.initial.seed = 0..49 (or a list of seeds)
    vary:                         # dotted key -> list of values
      robots.count: [6, 10]
    mode: grid                    # or random, with samples and sample_seed

`load_sweep` returns the validated `SweepSpec` and the parsed base scenario data; problems are
raised as `SweepError`, one message per problem, ``path: what is wrong``.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import Field, ValidationError, model_validator

from robotarium_experiments.errors import Location, ProblemsError, ScenarioError, raise_problems
from robotarium_experiments.scenario import (
    NAME_PATTERN,
    PolicyName,
    StrictModel,
    TargetsSpec,
    apply_values,
    format_validation_error,
    parse_yaml,
    read_limited_text,
    read_scenario_data,
)

#: The scenario field the seeds go into by default: the seed of the initial poses alone, so
#: the targets stay the same across seeds.
DEFAULT_SEED_FIELD = "robots.initial.seed"
#: Outputs every task runs with (figures and video are per-run work nobody reads in a sweep).
TASK_OUTPUTS = {"outputs.figures": False, "outputs.video": False}


class SweepError(ProblemsError):
    """A sweep file that cannot be run; ``problems`` holds one message per problem."""


class SweepSpec(StrictModel):
    """A sweep file."""

    name: Annotated[str, Field(pattern=NAME_PATTERN, max_length=100)] | None = None
    description: str = ""
    base: str
    fixed: dict[str, Any] = Field(default_factory=dict)
    seeds: (
        Annotated[int, Field(ge=1)]
        | Annotated[list[Annotated[int, Field(ge=0)]], Field(min_length=1)]
        | None
    ) = None
    seed_field: str = DEFAULT_SEED_FIELD
    vary: dict[str, Annotated[list[Any], Field(min_length=1)]] = Field(default_factory=dict)
    mode: Literal["grid", "random"] = "grid"
    samples: Annotated[int, Field(ge=1)] | None = None
    sample_seed: Annotated[int, Field(ge=0)] = 0
    trajectories: bool = False
    target_count: Annotated[int, Field(ge=1)] | None = None
    reference: PolicyName = "temporal"

    @model_validator(mode="after")
    def _check(self) -> SweepSpec:
        problems: list[tuple[Location, str]] = []
        if self.mode == "random" and self.samples is None:
            problems.append((("samples",), "required when mode is 'random'"))
        if self.mode == "grid" and self.samples is not None:
            problems.append((("samples",), "only when mode is 'random'"))
        if self.mode == "random" and not self.vary:
            problems.append((("vary",), "mode 'random' samples from vary, which is empty"))
        if isinstance(self.seeds, list) and len(set(self.seeds)) != len(self.seeds):
            problems.append((("seeds",), f"a seed is listed twice in {self.seeds}"))
        if self.seeds is not None and self.seed_field in self.vary:
            problems.append((("vary", self.seed_field), "also set by seeds"))
        for key, values in self.vary.items():
            for i, value in enumerate(values):
                if value in values[:i]:
                    problems.append((("vary", key, i), f"{value!r} is listed twice"))
                if not _finite(value):
                    problems.append((("vary", key, i), "NaN and infinity are not allowed"))
            if key in self.fixed:
                problems.append((("vary", key), "also in fixed"))
        for key, value in self.fixed.items():
            if not _finite(value):
                problems.append((("fixed", key), "NaN and infinity are not allowed"))
        raise_problems(problems)
        return self

    @property
    def seed_list(self) -> list[int] | None:
        """The seeds, or None when the sweep does not vary them."""
        if self.seeds is None:
            return None
        return list(range(self.seeds)) if isinstance(self.seeds, int) else list(self.seeds)

    @property
    def seed_count(self) -> int:
        """How many seeds (1 when the sweep does not vary them), without listing them."""
        if self.seeds is None:
            return 1
        return self.seeds if isinstance(self.seeds, int) else len(self.seeds)

    @property
    def variant_count(self) -> int:
        """How many variants the sweep expands into."""
        drawn = self.samples if self.mode == "random" and self.samples else self.combinations
        return drawn * self.seed_count

    @property
    def combinations(self) -> int:
        """How many combinations the grid of ``vary`` has (1 if nothing varies)."""
        return math.prod(len(v) for v in self.vary.values())


def _finite(value: Any) -> bool:
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, list):
        return all(_finite(v) for v in value)
    if isinstance(value, dict):
        return all(_finite(v) for v in value.values())
    return True


#: Scenario fields that hold an integer seed: what ``seed_field`` may name.
SEED_FIELDS = ("seed", "robots.initial.seed", "targets.seed", "response.seed")


def _one_seeds_message(problems: list[str], seeds: Any) -> list[str]:
    """``seeds`` is a count or a list: pydantic reports one problem per member of that union
    (``seeds.constrained-int: ...``, ``seeds.list[constrained-int][1]: ...``). Keep the
    ones of the form given, without pydantic's member names."""
    out = [p for p in problems if not p.startswith("seeds.")]
    if len(out) == len(problems):
        return problems
    members = [p.split(": ", 1) for p in problems if p.startswith("seeds.")]
    if isinstance(seeds, list) and not isinstance(seeds, bool):
        listed = [
            (head.split("]", 1)[1], rest) for head, rest in members if head.startswith("seeds.list")
        ]
        out += [f"seeds{where}: {rest}" for where, rest in listed if where]
        if not any(where for where, _ in listed):
            out.append("seeds: must be a list of integers >= 0 with at least one seed")
    elif isinstance(seeds, int) and not isinstance(seeds, bool):
        out.append(f"seeds: must be a count >= 1 (or a list of seeds >= 0), got {seeds}")
    else:
        out.append(f"seeds: must be a count >= 1 or a list of seeds >= 0, got {seeds!r}")
    return out


def validate_sweep_data(data: Any, *, default_name: str) -> SweepSpec:
    """Validate a parsed sweep file; `SweepError` listing every problem."""
    if not isinstance(data, dict):
        raise SweepError([f"sweep: must be a mapping, got {type(data).__name__}"])
    try:
        spec = SweepSpec.model_validate(data)
    except ValidationError as error:
        problems = [
            # The root of the file is "scenario" in the scenario's messages.
            "sweep" + line.removeprefix("scenario") if line.startswith("scenario: ") else line
            for line in format_validation_error(error, SweepSpec)
        ]
        raise SweepError(_one_seeds_message(problems, data.get("seeds"))) from None
    if spec.name is None:
        spec = spec.model_copy(update={"name": default_name})
    return spec


def load_sweep(path: str | Path) -> tuple[SweepSpec, dict[str, Any], Path]:
    """Read and validate a sweep file and its base scenario.

    Returns
    -------
    spec : the sweep.
    base : the base scenario's parsed YAML with ``fixed`` and the task outputs applied.
    base_path : the base scenario file (resolved against the sweep file's directory).

    Raises
    ------
    SweepError
        The file is missing or invalid, the base scenario cannot be read, or a key of
        ``fixed``, ``vary`` or ``seed_field`` names no scenario field. A value that makes one
        variant invalid is not an error here: that variant fails alone when the sweep runs.
    """
    p = Path(path)
    if not p.is_file():
        raise SweepError(["sweep file not found" if not p.exists() else "is not a file"])
    try:
        data = parse_yaml(read_limited_text(p))
    except ScenarioError as error:  # too large, unreadable, YAML syntax or duplicate keys
        raise SweepError(error.problems) from None
    spec = validate_sweep_data(data, default_name=p.stem)
    if spec.seeds is not None and spec.seed_field not in SEED_FIELDS:
        raise SweepError(
            [
                f"seed_field: {spec.seed_field!r} is not a seed; the seeds go into one of "
                f"{', '.join(SEED_FIELDS)}"
            ]
        )
    base_path = (p.parent / spec.base).resolve()
    if base_path == p.resolve():
        raise SweepError([f"base: {spec.base!r} is this sweep file itself, not a scenario"])
    try:
        base = read_scenario_data(base_path)
    except ScenarioError as error:
        raise SweepError([f"base: {base_path}: {m}" for m in error.problems]) from None
    if base is None:
        base = {}
    if not isinstance(base, dict):
        raise SweepError([f"base: {base_path}: must be a mapping of sections"])
    if "base" in base:
        raise SweepError(
            [f"base: {base_path} is a sweep file (it has a base of its own), not a scenario"]
        )
    fixed = {**spec.fixed, **TASK_OUTPUTS}
    fixed.setdefault("outputs.trajectories", spec.trajectories)
    try:
        base = apply_values(base, fixed)
    except ScenarioError as error:
        raise SweepError([f"fixed: {m}" for m in error.problems]) from None
    # Every varied key must name a field; checked with each key's first value.
    probe = {key: values[0] for key, values in spec.vary.items()}
    if spec.seeds is not None:  # the first seed, without listing them all
        probe[spec.seed_field] = 0 if isinstance(spec.seeds, int) else spec.seeds[0]
    problems: list[str] = []
    for key, value in probe.items():
        try:
            apply_values(base, {key: value})
        except ScenarioError as error:
            where = "seed_field" if key == spec.seed_field and key not in spec.vary else "vary"
            problems += [f"{where}: {m}" for m in error.problems]
    problems += _target_count_problems(spec, base)
    if problems:
        raise SweepError(problems)
    return spec, base, base_path


def _target_count_problems(spec: SweepSpec, base: dict[str, Any]) -> list[str]:
    """``target_count`` must be scored in every variant: among the base's ``targets.counts``
    (after ``fixed``) and each varied list of counts."""
    if spec.target_count is None:
        return []
    targets = base.get("targets") if isinstance(base.get("targets"), dict) else {}
    lists = {"the base's targets.counts": targets.get("counts", TargetsSpec().counts)}
    for i, value in enumerate(spec.vary.get("targets.counts", [])):
        lists[f"vary.targets.counts[{i}]"] = value
    return [
        f"target_count: {spec.target_count} is not among {where} {counts}, so no run would score it"
        for where, counts in lists.items()
        if not (isinstance(counts, list) and spec.target_count in counts)
    ]
