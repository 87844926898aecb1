"""Sweeps: one scenario over many variants (seeds, field values), run on dask.distributed,
with per-run results written atomically, resume, failure records and statistics."""

from __future__ import annotations

from robotarium_experiments.sweep.execute import SweepReport, run_sweep, run_variant
from robotarium_experiments.sweep.expand import Variant, expand
from robotarium_experiments.sweep.schema import SweepError, SweepSpec, load_sweep
from robotarium_experiments.sweep.stats import summarize, write_summary

__all__ = [
    "SweepError",
    "SweepReport",
    "SweepSpec",
    "Variant",
    "expand",
    "load_sweep",
    "run_sweep",
    "run_variant",
    "summarize",
    "write_summary",
]
