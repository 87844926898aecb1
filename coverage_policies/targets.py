"""Random targets (events) drawn from a density over the domain.

The paper draws targets from density (23) and discards and redraws those outside the arena;
that is exactly sampling the density restricted to the domain, which is what this module does.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from coverage_policies.densities import (
    Density,
    GaussianMixture,
    as_density,
    density_upper_bound,
)
from coverage_policies.domain import Domain
from robotarium_sim.validation import count

#: When a density states no bound, rejection sampling uses this factor times the largest
#: value found on a 257 x 257 grid over the domain (and raises if a draw exceeds it).
ESTIMATED_BOUND_FACTOR = 1.5

# Give up after this many proposals per requested target (acceptance below ~1e-4).
_MAX_PROPOSALS_PER_TARGET = 10_000


def sample_targets(
    density: Density | object,
    n: int,
    domain: Domain | Sequence[float] | None = None,
    rng: np.random.Generator | int | None = None,
    *,
    bound: float | None = None,
) -> NDArray[np.float64]:
    """``n`` targets from ``density`` restricted to ``domain``, shape ``(n, 2)``.

    Parameters
    ----------
    density : a `GaussianMixture` is sampled exactly, draws outside the closed domain being
        discarded and redrawn (the paper's rule). Any other density is sampled by rejection
        from uniform proposals on the domain under ``bound``.
    n : number of targets.
    domain : the arena by default.
    rng : a ``numpy.random.Generator`` or an integer seed (required: results are
        reproducible only through it).
    bound : an upper bound of the density on the domain for rejection sampling (unused for
        a mixture). Default:
        the density's own ``upper_bound`` if it states one (uniform, image, mixture), else
        `ESTIMATED_BOUND_FACTOR` times the grid maximum; a draw above it raises ValueError.
    """
    n = count("n", n)
    dom = Domain.from_any(domain)
    if rng is None:
        raise ValueError("rng must be a numpy.random.Generator or an integer seed, got None")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    phi = as_density(density)
    if n == 0:
        return np.empty((0, 2))
    if isinstance(phi, GaussianMixture):
        return _redraw_outside(phi, n, dom, gen)
    return _rejection(phi, n, dom, gen, bound)


def _redraw_outside(
    mix: GaussianMixture, n: int, dom: Domain, gen: np.random.Generator
) -> NDArray[np.float64]:
    out = np.empty((n, 2))
    have = 0
    drawn = 0
    accepted = 0
    while have < n:
        need = n - have
        # Size the batch from the acceptance seen so far (start optimistic).
        rate = max(accepted / drawn, 1e-4) if drawn else 1.0
        batch = min(math.ceil(1.1 * need / rate) + 16, 1 << 22)
        pts = mix.sample(batch, gen)
        pts = pts[dom.contains(pts)]
        drawn += batch
        accepted += pts.shape[0]
        take = min(need, pts.shape[0])
        out[have : have + take] = pts[:take]
        have += take
        if drawn > _MAX_PROPOSALS_PER_TARGET * n + (1 << 22) and have < n:
            raise ValueError(
                f"density has too little mass inside the domain {dom.as_tuple()} to sample "
                f"(acceptance {accepted / drawn:.2e})"
            )
    return out


def _rejection(
    phi: Density, n: int, dom: Domain, gen: np.random.Generator, bound: float | None
) -> NDArray[np.float64]:
    if bound is None:
        bound = density_upper_bound(phi, dom)
    if bound is None:
        x = np.linspace(dom.xmin, dom.xmax, 257)
        y = np.linspace(dom.ymin, dom.ymax, 257)
        grid_max = float(np.max(phi(x[None, :], y[:, None])))
        bound = ESTIMATED_BOUND_FACTOR * grid_max
    bound = float(bound)
    if not (math.isfinite(bound) and bound > 0):
        raise ValueError(
            f"bound must be finite and positive (the density seems to be 0 on the domain), "
            f"got {bound!r}"
        )
    out = np.empty((n, 2))
    have = 0
    drawn = 0
    while have < n:
        need = n - have
        rate = max(have / drawn, 1e-4) if drawn else 0.5
        batch = min(math.ceil(1.1 * need / rate) + 16, 1 << 22)
        x = gen.uniform(dom.xmin, dom.xmax, batch)
        y = gen.uniform(dom.ymin, dom.ymax, batch)
        u = gen.uniform(0.0, bound, batch)
        values = np.asarray(phi(x, y), dtype=float)
        if values.max() > bound:
            i = int(np.argmax(values))
            raise ValueError(
                f"bound {bound:g} is below the density value {values[i]:g} at "
                f"({x[i]:g}, {y[i]:g}); pass a larger bound"
            )
        ok = u < values
        drawn += batch
        take = min(need, int(ok.sum()))
        out[have : have + take] = np.column_stack([x[ok], y[ok]])[:take]
        have += take
        if drawn > _MAX_PROPOSALS_PER_TARGET * n + (1 << 22) and have < n:
            raise ValueError(
                f"rejection sampling accepts too rarely (acceptance {have / drawn:.2e}); "
                "pass a tighter bound"
            )
    return out
