"""The records of the fast preset (:mod:`.fast_solve`): what one OSQP attempt is run with
(:class:`FastAttempt`, :class:`Limits`) and what it found (:class:`Candidate`,
:class:`AttemptOutcome`)."""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from robotarium_sim.barriers.solution import WarmStart

__all__ = ["AttemptOutcome", "Candidate", "FastAttempt", "Limits"]


@dataclass(frozen=True)
class FastAttempt:
    """One OSQP run of the fast preset.

    Attributes
    ----------
    max_iter : int
        Iteration cap of the run (a multiple of :data:`.fast_solve.CHUNK`).
    warm : bool
        Start from the warm start and its ``rho``; else cold at :data:`.fast_solve.RHO_START`.
    biased_rho : bool
        Adapt ``rho`` between chunks with :data:`.fast_solve.RHO_BIAS`; else OSQP's own adaptive rho
        (interval one chunk), a differently behaved fallback.
    working_set : bool
        Solve first with the rows that can plausibly be active
        (:data:`.fast_solve.WORKING_SET_SLACK`), adding rows the answer violates; else with
        every row.
    """

    max_iter: int
    warm: bool
    biased_rho: bool
    working_set: bool


@dataclass(frozen=True)
class Candidate:
    """An iterate that satisfies the constraints to the tolerance, with what judges it.

    Attributes
    ----------
    x : numpy.ndarray, shape (n,)
    y : numpy.ndarray, shape (m + n,)
        Its multipliers (rows, then bounds).
    residual, gap : float
        Its largest constraint violation and its duality gap.
    polished : bool
        The exact minimiser on an active set (:func:`~.problem.polish`).
    rho : float
        OSQP's ``rho`` when it was found.
    """

    x: np.ndarray
    y: np.ndarray
    residual: float
    gap: float
    polished: bool
    rho: float


@dataclass(frozen=True)
class AttemptOutcome:
    """What one attempt (or one round of a working set) found.

    Attributes
    ----------
    accepted : Candidate or None
        The answer that passed the residual and gap tests, if any.
    best : Candidate or None
        The lowest-gap iterate that passed the residual test (``accepted`` when there is one).
    status : str
        OSQP's status at the end.
    iterations : int
        OSQP iterations used.
    last : WarmStart or None
        The last finite iterate (clipped to the bounds) with its multipliers and ``rho``.
    """

    accepted: Candidate | None
    best: Candidate | None
    status: str
    iterations: int
    last: WarmStart | None = None


@dataclass(frozen=True)
class Limits:
    """What every attempt of one solve is judged by and run with.

    Attributes
    ----------
    tolerance : float
        Largest accepted residual.
    gap_tolerance : float
        Largest accepted duality gap.
    overrides : Mapping[str, float | int | bool]
        OSQP settings that replace :data:`.fast_solve.FAST_OSQP_SETTINGS`' in every chunk.
    """

    tolerance: float
    gap_tolerance: float
    overrides: Mapping[str, float | int | bool]
