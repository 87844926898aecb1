"""The three coverage controllers as interchangeable policies.

A policy is a pure function of the robots' positions (or poses) and its `CoverageSettings`,
returning single-integrator velocities. All three share one control law on their own cells,

    u_i = -k_hat_i (p_i - c_i),   k_hat_i = min(v_i / (k_i ||p_i - c_i||), 1) k_i      (21), (22)

and differ only in the partition whose centroids c_i they chase and the cost that law descends:

============  ======================================  ===========================  =========
name          cells                                   cost descended                saturated
============  ======================================  ===========================  =========
``lloyd``     standard Voronoi (Cortés et al. 2004)   H (7)                         setting
``power``     power, ||q - p_i||^2 - w_i^2            H_p (Section IV)              setting
              (Pimenta et al. 2008)
``temporal``  MW, ||q - p_i|| / v_i (the paper)       H_v (8)                       always
============  ======================================  ===========================  =========

With ``saturate=False`` Lloyd and power use the plain law ``u_i = -k_i (p_i - c_i)``; the paper
is silent on whether its baselines were saturated, and saturating them (the default) is the
fair comparison: no robot of any controller is asked to exceed its own maximum speed v_i.

Array layouts: the testbed (``robotarium_sim``) uses columns, points ``(2, N)`` and poses
``(3, N)``; the coverage layer uses rows, ``(N, 2)``. A policy called as a function takes the
testbed layout and returns ``(2, N)``; `CoveragePolicy.step` works in rows. The conversion
happens only there.

The power weights (DESIGN.md 4(b)): the paper prints ``d_p = ||q - p_i||^2 - v_i^2``, i.e.
``w_i = v_i`` read as metres. With the paper's speeds (0.05 to 0.15) the w_i^2 are at most
0.0225 m^2 and move a cell boundary by about (w_i^2 - w_j^2) / (2 ||p_i - p_j||), about a
centimetre: the power diagram is then almost Lloyd's. ``power_weights`` makes the mapping an
explicit setting: ``"speed"`` (as printed), ``"scaled"`` (w_i = w_max v_i / max v, w_max
from ``power_weight_max``) or an explicit ``(N,)`` array of weights in metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from coverage_policies.array_types import FloatArray
from coverage_policies.densities import SIGMA_READINGS, Density, as_density, paper_density
from coverage_policies.domain import PAPER_RESOLUTION, Domain, check_resolution
from coverage_policies.kinds import CellKind
from coverage_policies.partitions import grid_partitioner

Method = Literal["grid", "exact"]
PowerWeights = Literal["speed", "scaled"]

#: Speed ratios r_i of the paper's experiment (Section IV).
PAPER_SPEED_RATIOS: tuple[int, ...] = (2, 3, 1, 1, 2, 2, 3, 2, 2, 3)

#: The paper's top speed in v_i = 0.15 r_i min(1 / r), m/s.
PAPER_TOP_SPEED = 0.15

#: A model study, not a setting a robot can run: the ``speed_scale`` at which the temporal
#: controller's ideal mean time to reach 100,000 targets under Sigma read as printed (a
#: covariance) comes out at the published 1.5333 s (DESIGN.md 4(a)); fitted from our ideal
#: runs, not printed in the paper. It drives the fastest robots at 0.228 m/s, over the
#: GRITSbot's 0.2 m/s, so no scenario accepts it; Sigma read as a standard deviation meets
#: the published time at the printed speeds instead.
PUBLISHED_SPEED_SCALE = 1.52

#: The shared density (23) objects, one per reading of its Sigma: one object each, so the
#: cached grid partitioner (keyed by density identity) is reused across settings.
PAPER_DENSITIES = {reading: paper_density(reading) for reading in SIGMA_READINGS}

#: Density (23) as printed (Sigma = 0.3 I a covariance): the default of `CoverageSettings`
#: and of `paper_setting`.
PAPER_DENSITY = PAPER_DENSITIES["covariance"]

#: Positions up to this far outside the domain (m) are clipped into it before the cells are
#: computed; farther is an error.
DEFAULT_CLIP_TOLERANCE = 0.1


def _vector(name: str, value: ArrayLike, n: int | None = None) -> FloatArray:
    arr = np.array(value, dtype=float)
    if arr.ndim != 1 or arr.size == 0 or (n is not None and arr.size != n):
        want = f"({n},)" if n is not None else "(N,) with N >= 1"
        raise ValueError(f"{name} must have shape {want}, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    arr.setflags(write=False)
    return arr


@dataclass(frozen=True, eq=False)
class CoverageSettings:
    """What a coverage policy needs besides the positions.

    Attributes
    ----------
    speeds : (N,) maximum speeds v_i > 0, m/s. The MW weights of the temporal policy, and every
        policy's saturation bound.
    gains : (N,) gains k_i > 0 before saturation, 1/s; ones if not given.
    density : phi(x, y) on the domain; density (23) by default.
    domain : the rectangle covered; the arena by default.
    method : ``"grid"`` (pixel-centre labels on ``resolution``, midpoint-rule moments) or
        ``"exact"`` (exact cell geometry, Green's-theorem moments; Gaussian mixtures and
        uniform densities only; about 5 times slower).
    resolution : (rows, cols) of the grid; the paper's (400, 640).
    saturate : cap Lloyd's and the power policy's speed at v_i by (22) (default True). The
        temporal policy always saturates: (22) is part of the paper's controller.
    power_weights : ``"speed"``: w_i = v_i (the paper as printed, numbers in m/s read as m;
        almost Lloyd); ``"scaled"``: w_i = w_max v_i / max(v); or an explicit (N,) array of
        weights in metres.
    power_weight_max : w_max for ``"scaled"``, metres; None (default) takes
        ``0.5 sqrt(area / N)``, half the side of an average cell (0.4 m for 10 robots on the
        arena).
    clip_tolerance : positions up to this far outside the domain (m) are clipped into it
        before the cells are computed (a testbed robot can be a hair outside); farther raises.
    """

    speeds: FloatArray
    gains: FloatArray | None = None
    density: Density | object = PAPER_DENSITY
    domain: Domain = field(default_factory=Domain)
    method: Method = "grid"
    resolution: tuple[int, int] = PAPER_RESOLUTION
    saturate: bool = True
    power_weights: PowerWeights | FloatArray = "speed"
    power_weight_max: float | None = None
    clip_tolerance: float = DEFAULT_CLIP_TOLERANCE

    def __post_init__(self) -> None:
        v = _vector("speeds", self.speeds)
        if np.any(v <= 0):
            raise ValueError(f"speeds must be positive, got {v.tolist()}")
        n = v.size
        k = _vector("gains", np.ones(n) if self.gains is None else self.gains, n)
        if np.any(k <= 0):
            raise ValueError(f"gains must be positive, got {k.tolist()}")
        object.__setattr__(self, "speeds", v)
        object.__setattr__(self, "gains", k)
        object.__setattr__(self, "density", as_density(self.density))
        object.__setattr__(self, "domain", Domain.from_any(self.domain))
        if self.method not in ("grid", "exact"):
            raise ValueError(f"method must be 'grid' or 'exact', got {self.method!r}")
        object.__setattr__(self, "resolution", check_resolution(self.resolution))
        if not isinstance(self.saturate, (bool, np.bool_)):
            raise TypeError(f"saturate must be a bool, got {self.saturate!r}")
        pw = self.power_weights
        if isinstance(pw, str):
            if pw not in ("speed", "scaled"):
                raise ValueError(
                    f"power_weights must be 'speed', 'scaled' or an array of shape ({n},), "
                    f"got {pw!r}"
                )
        else:
            object.__setattr__(self, "power_weights", _vector("power_weights", pw, n))
        wmax = self.power_weight_max
        if wmax is not None and not (
            isinstance(wmax, (int, float, np.integer, np.floating))
            and not isinstance(wmax, bool)
            and math.isfinite(wmax)
            and wmax > 0
        ):
            raise ValueError(f"power_weight_max must be None or finite and positive, got {wmax!r}")
        tol = self.clip_tolerance
        if not (isinstance(tol, (int, float)) and math.isfinite(tol) and tol >= 0):
            raise ValueError(f"clip_tolerance must be finite and nonnegative, got {tol!r}")

    @property
    def number_of_robots(self) -> int:
        return int(self.speeds.size)

    def power_weight_vector(self) -> FloatArray:
        """The power weights w_i, shape ``(N,)``, metres, as ``power_weights`` defines them."""
        pw = self.power_weights
        if isinstance(pw, np.ndarray):
            return pw
        if pw == "speed":
            return self.speeds
        wmax = self.power_weight_max
        if wmax is None:
            wmax = 0.5 * math.sqrt(self.domain.area / self.number_of_robots)
        return float(wmax) * self.speeds / self.speeds.max()

    def replace(self, **changes: object) -> CoverageSettings:
        """A copy with some fields changed (validated again)."""
        fields = {name: getattr(self, name) for name in self.__dataclass_fields__}
        fields.update(changes)
        return CoverageSettings(**fields)  # type: ignore[arg-type]


def paper_setting(
    *,
    speed_scale: float = 1.0,
    sigma_reading: str = "covariance",
    power_weights: PowerWeights | ArrayLike = "speed",
    power_weight_max: float | None = None,
    method: Method = "grid",
    resolution: Sequence[int] = PAPER_RESOLUTION,
    saturate: bool = True,
) -> CoverageSettings:
    """The paper's experiment (Section IV) as settings.

    r = `PAPER_SPEED_RATIOS`; v_i = speed_scale 0.15 r_i min(1/r), i.e. 0.05, 0.10, 0.15 m/s at
    ``speed_scale = 1`` (as printed); k_i = r_i min(1/r) (1/3, 2/3, 1); density (23); the
    arena [-1.6, 1.6] x [-1, 1]; a 400 x 640 grid.

    ``sigma_reading`` (DESIGN.md 4(d)): Sigma = 0.3 I of (23) as printed, a covariance, or
    read as a standard deviation of 0.3 m (`scenarios/paper.yaml`'s reading).

    ``speed_scale`` (DESIGN.md 4(a)) scales the speeds only, not the gains. Under the printed
    reading the temporal mean time is near 2.3 s at the printed speeds, not the published
    1.53 s; `PUBLISHED_SPEED_SCALE` (a model study: its fastest robots would exceed the
    GRITSbot's 0.2 m/s) brings it there.
    """
    if not (isinstance(speed_scale, (int, float)) and math.isfinite(speed_scale)):
        raise ValueError(f"speed_scale must be a finite number, got {speed_scale!r}")
    if speed_scale <= 0:
        raise ValueError(f"speed_scale must be positive, got {speed_scale!r}")
    # The shared objects keep the grid cache warm; an unknown reading raises in paper_density.
    density = PAPER_DENSITIES.get(sigma_reading) or paper_density(sigma_reading)
    r = np.array(PAPER_SPEED_RATIOS, dtype=float)
    unit = float(np.min(1.0 / r))
    pw = power_weights if isinstance(power_weights, str) else np.asarray(power_weights, float)
    return CoverageSettings(
        speeds=speed_scale * PAPER_TOP_SPEED * r * unit,
        gains=r * unit,
        density=density,
        domain=Domain(),
        method=method,
        resolution=tuple(resolution),  # type: ignore[arg-type]
        saturate=saturate,
        power_weights=pw,  # type: ignore[arg-type]
        power_weight_max=power_weight_max,
    )


@dataclass(frozen=True, eq=False)
class PolicyStep:
    """One evaluation of a policy, coverage layout (rows).

    Attributes
    ----------
    positions : (N, 2) positions the cells were computed from (clipped into the domain).
    velocities : (N, 2) commanded single-integrator velocities, m/s.
    centroids : (N, 2) centroids c_i of the policy's own cells (the robot's position for a
        cell without mass).
    masses : (N,) cell masses m_i.
    distances : (N,) ||p_i - c_i|| from the given (unclipped) positions, m.
    cost : the policy's own cost at ``positions``: H (7) for lloyd, H_p for power, H_v (8)
        for temporal (s^2), on the same cells.
    """

    positions: FloatArray
    velocities: FloatArray
    centroids: FloatArray
    masses: FloatArray
    distances: FloatArray
    cost: float


def saturated_law(
    positions: FloatArray,
    centroids: FloatArray,
    speeds: FloatArray,
    gains: FloatArray,
    *,
    saturate: bool = True,
) -> tuple[FloatArray, FloatArray]:
    """``u_i = -k_hat_i (p_i - c_i)`` with (22); returns (velocities (N, 2), distances (N,)).

    Written as ``u_i = -(p_i - c_i) / d_i min(v_i, k_i d_i)`` so that ``||u_i|| <= v_i`` up
    to one rounding, and a robot on its centroid (d_i = 0) gets exactly 0.
    """
    e = positions - centroids
    d = np.hypot(e[:, 0], e[:, 1])
    if not saturate:
        return -gains[:, None] * e, d
    speed = np.minimum(speeds, gains * d)
    scale = np.divide(speed, d, out=np.zeros_like(d), where=d > 0)
    return -scale[:, None] * e, d


@dataclass(frozen=True)
class CoveragePolicy:
    """A coverage controller: its cells and its cost.

    Calling it, ``policy(x, settings)``, is the pure function the testbed loop uses:
    ``x`` is ``(2, N)`` points or ``(3, N)`` poses (testbed columns; only rows x, y are used),
    the result ``(2, N)`` single-integrator velocities. `step` is the same in coverage rows
    with the diagnostics.

    Attributes
    ----------
    name : registry name.
    kind : the partition, as `coverage_policies.cell_moments` names it.
    cost_name : the cost the law descends.
    always_saturate : True when (22) is part of the controller (temporal).
    """

    name: str
    kind: CellKind
    cost_name: str
    always_saturate: bool = False

    def cell_weights(self, settings: CoverageSettings) -> FloatArray | None:
        """The weights of this policy's cells: None, the power w_i or the speeds v_i."""
        if self.kind == "power":
            return settings.power_weight_vector()
        if self.kind == "mw":
            return settings.speeds
        return None

    def step(self, positions: ArrayLike, settings: CoverageSettings) -> PolicyStep:
        """Evaluate at ``positions`` ``(N, 2)`` (coverage rows)."""
        p = np.asarray(positions, dtype=float)
        n = settings.number_of_robots
        if p.shape != (n, 2):
            raise ValueError(
                f"positions must have shape ({n}, 2) for the settings' {n} robots, "
                f"got shape {p.shape}"
            )
        if not np.all(np.isfinite(p)):
            raise ValueError("positions must be finite")
        q = clip_to_domain(p, settings.domain, settings.clip_tolerance)
        w = self.cell_weights(settings)
        if settings.method == "grid":
            grid = grid_partitioner(settings.density, settings.domain, settings.resolution)
            part = grid.partition(q, self.kind, w)
            mass, centroid = part.mass, part.centroid
            second = part.squared_distance_integrals
        else:
            from coverage_policies.exact import centroids, exact_cell_integrals

            integrals = exact_cell_integrals(q, settings.density, self.kind, w, settings.domain)
            mass = np.where(integrals.mass > 0, integrals.mass, 0.0)
            centroid = centroids(integrals, q)
            second = integrals.second_moment
        cost = self._cost(second, mass, w)
        saturate = self.always_saturate or settings.saturate
        u, d = saturated_law(p, centroid, settings.speeds, settings.gains, saturate=saturate)
        return PolicyStep(
            positions=q, velocities=u, centroids=centroid, masses=mass, distances=d, cost=cost
        )

    def _cost(self, second: FloatArray, mass: FloatArray, w: FloatArray | None) -> float:
        if self.kind == "mw":
            assert w is not None
            return float(np.sum(second / (w * w)))
        if self.kind == "power":
            assert w is not None
            return float(np.sum(second - w * w * mass))
        return float(np.sum(second))

    def __call__(self, x: ArrayLike, settings: CoverageSettings) -> FloatArray:
        """Velocities ``(2, N)`` for points ``(2, N)`` or poses ``(3, N)`` (testbed layout)."""
        arr = np.asarray(x, dtype=float)
        if arr.ndim != 2 or arr.shape[0] not in (2, 3):
            raise ValueError(
                f"x must be testbed points (2, N) or poses (3, N), got shape {arr.shape}"
            )
        return self.step(arr[:2].T, settings).velocities.T.copy()


def clip_to_domain(positions: FloatArray, domain: Domain, tolerance: float) -> FloatArray:
    """``positions`` ``(N, 2)`` clipped into ``domain``; ValueError if one is farther out than
    ``tolerance`` metres."""
    lo = np.array([domain.xmin, domain.ymin])
    hi = np.array([domain.xmax, domain.ymax])
    out = np.maximum(lo - positions, 0.0) + np.maximum(positions - hi, 0.0)
    far = np.hypot(out[:, 0], out[:, 1]) > tolerance
    if np.any(far):
        i = int(np.flatnonzero(far)[0])
        raise ValueError(
            f"positions[{i}] = {positions[i].tolist()} lies more than clip_tolerance="
            f"{tolerance} m outside the domain {domain.as_tuple()}"
        )
    return np.clip(positions, lo, hi)


#: The registry: name -> policy.
POLICIES: dict[str, CoveragePolicy] = {
    "lloyd": CoveragePolicy("lloyd", "voronoi", "H (7), locational"),
    "power": CoveragePolicy("power", "power", "H_p, power"),
    "temporal": CoveragePolicy("temporal", "mw", "H_v (8), temporal", always_saturate=True),
}


def get_policy(name: str | CoveragePolicy) -> CoveragePolicy:
    """The registered policy ``name`` (a `CoveragePolicy` passes through)."""
    if isinstance(name, CoveragePolicy):
        return name
    try:
        return POLICIES[name]
    except (KeyError, TypeError):
        valid = ", ".join(repr(k) for k in POLICIES)
        raise ValueError(f"unknown policy {name!r}; valid names: {valid}") from None


def lloyd(x: ArrayLike, settings: CoverageSettings) -> FloatArray:
    """Lloyd's controller on standard Voronoi cells: ``(2|3, N) -> (2, N)``."""
    return POLICIES["lloyd"](x, settings)


def power(x: ArrayLike, settings: CoverageSettings) -> FloatArray:
    """The power-diagram controller: ``(2|3, N) -> (2, N)``."""
    return POLICIES["power"](x, settings)


def temporal(x: ArrayLike, settings: CoverageSettings) -> FloatArray:
    """The temporal-cost controller (21)-(22) on MW cells: ``(2|3, N) -> (2, N)``."""
    return POLICIES["temporal"](x, settings)
