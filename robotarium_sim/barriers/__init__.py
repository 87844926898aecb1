"""Barrier-certificate machinery: build the QP (sparse, vectorised), solve it (OSQP) apart.

The rps-named certificates that use this live in
:mod:`robotarium_sim.utilities.barrier_certificates`.
"""

from __future__ import annotations

from robotarium_sim.barriers.failures import BarrierFailureWarning
from robotarium_sim.barriers.qp import (
    all_pairs,
    build_si_barrier_qp,
    build_si_barrier_qp_with_keys,
    candidate_pairs,
    pair_cutoff_distance,
    scale_to_magnitude,
    si_pair_cutoff,
    start_violation,
)
from robotarium_sim.barriers.solver import (
    QPResult,
    WarmStart,
    constraint_residual,
    solve_barrier_qp,
)

__all__ = [
    "BarrierFailureWarning",
    "QPResult",
    "WarmStart",
    "all_pairs",
    "build_si_barrier_qp",
    "build_si_barrier_qp_with_keys",
    "candidate_pairs",
    "constraint_residual",
    "pair_cutoff_distance",
    "scale_to_magnitude",
    "si_pair_cutoff",
    "solve_barrier_qp",
    "start_violation",
]
