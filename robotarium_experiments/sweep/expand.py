"""A sweep expanded into its scenario variants, each with a stable id."""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from robotarium_experiments.resources import MAX_VARIANTS, check_resources
from robotarium_experiments.scenario import (
    Scenario,
    ScenarioError,
    apply_values,
    validate_data,
)
from robotarium_experiments.sweep.schema import SweepError, SweepSpec

#: Readable prefixes are cut to this length; the hash keeps ids distinct.
PREFIX_LENGTH = 48
HASH_LENGTH = 10


@dataclass(frozen=True)
class Variant:
    """One run of a sweep.

    Attributes
    ----------
    id : ``<readable prefix>-<hash>``; the hash is of the complete scenario data, so the same
        inputs always give the same id and any change gives a new one.
    overrides : the dotted keys this variant sets on top of the base (seed and varied fields).
    data : the scenario data to validate and run (base, fixed, overrides; name = id).
    error : why the variant is not a valid scenario (None if it is).
    """

    id: str
    overrides: dict[str, Any]
    data: dict[str, Any]
    error: str | None = None


def _compact(value: Any) -> str:
    if isinstance(value, list):
        return "x".join(_compact(v) for v in value)
    if isinstance(value, float) and value.is_integer():
        value = int(value)
    return re.sub(r"[^A-Za-z0-9.]", "", str(value))


def _prefix(overrides: dict[str, Any], seed_field: str) -> str:
    parts = []
    for key, value in overrides.items():
        label = "s" if key == seed_field else re.sub(r"\[\d+\]", "", key).split(".")[-1]
        parts.append(f"{label}{_compact(value)}")
    text = "_".join(parts) or "base"
    return text[:PREFIX_LENGTH].rstrip("._-") or "v"


def variant_id(data: dict[str, Any], overrides: dict[str, Any], seed_field: str) -> str:
    """The stable id of a variant: readable prefix and a hash of its scenario data."""
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    digest = hashlib.sha256(canonical.encode("utf-8")).hexdigest()[:HASH_LENGTH]
    return f"{_prefix(overrides, seed_field)}-{digest}"


def _check_size(
    scenario: Scenario, overrides: dict[str, Any], spec: SweepSpec, force: bool
) -> None:
    """SweepError if the variant would not fit in memory, naming the sweep's field that set
    the large value (a ``vary`` key, else ``fixed`` or the base)."""
    try:
        check_resources(scenario, force=force)
    except ScenarioError as exc:
        (problem,) = exc.problems
        field = problem.split(":", 1)[0]
        if field in spec.vary:
            where = f"vary.{field} = {overrides[field]!r}"
        elif field in spec.fixed:
            where = f"fixed.{field}"
        else:
            where = f"base: {field}"
        raise SweepError([f"{where}: {problem.split(': ', 1)[1]}"]) from None


def combinations(spec: SweepSpec) -> list[dict[str, Any]]:
    """The combinations of ``vary``: the whole grid, or ``samples`` of them drawn without
    replacement with ``sample_seed`` (in grid order)."""
    keys = list(spec.vary)
    grid = [
        dict(zip(keys, values, strict=True)) for values in itertools.product(*spec.vary.values())
    ]
    if spec.mode == "grid":
        return grid
    assert spec.samples is not None
    if spec.samples > len(grid):
        raise SweepError(
            [
                f"samples: {spec.samples} is more than the {len(grid)} combinations of vary; "
                "use mode 'grid'"
            ]
        )
    rng = np.random.default_rng(spec.sample_seed)
    picked = np.sort(rng.choice(len(grid), size=spec.samples, replace=False))
    return [grid[int(i)] for i in picked]


def expand(spec: SweepSpec, base: dict[str, Any], *, force: bool = False) -> list[Variant]:
    """Every variant of the sweep: each combination of ``vary`` crossed with each seed.

    Parameters
    ----------
    spec : the sweep.
    base : the base scenario data with ``fixed`` applied (from `load_sweep`).
    force : skip the resource checks (more than `MAX_VARIANTS` variants, a variant too
        large for this machine's memory).

    Raises
    ------
    SweepError
        Two variants come out as the same scenario, too many samples are asked for, there
        are more than `MAX_VARIANTS` variants, or a variant would not fit in memory (naming
        the sweep's field that makes it so).
    """
    count = spec.variant_count
    if count > MAX_VARIANTS and not force:
        field = "seeds" if spec.seed_count > MAX_VARIANTS or not spec.vary else "vary"
        raise SweepError(
            [
                f"{field}: the sweep has {count:,} variants, more than the limit of "
                f"{MAX_VARIANTS:,} (each a run to do and a scenario held in memory); --force "
                "runs it anyway"
            ]
        )
    seeds = spec.seed_list
    variants: list[Variant] = []
    seen: dict[str, int] = {}
    for combo in combinations(spec):
        for seed in seeds if seeds is not None else [None]:
            overrides = dict(combo)
            if seed is not None:
                overrides = {spec.seed_field: seed, **overrides}
            data = apply_values(base, overrides)
            vid = variant_id(data, overrides, spec.seed_field)
            if vid in seen:
                raise SweepError(
                    [f"vary: variants {seen[vid]} and {len(variants)} are the same scenario"]
                )
            seen[vid] = len(variants)
            data = {**data, "name": vid}
            error = None
            try:
                scenario = validate_data(data)
            except ScenarioError as exc:
                error = "ScenarioError: " + "; ".join(exc.problems)
            else:
                _check_size(scenario, overrides, spec, force)
            variants.append(Variant(id=vid, overrides=overrides, data=data, error=error))
    return variants
