"""Time MW (and Voronoi, power) cell moments on the paper's 400 x 640 grid.

Run: python benchmarks/partition.py [--repeat R] [--n 10 100 1000]

Columns: the plain numpy baseline (all N distance images, argmin over robots, three
np.bincount moments; images in chunks of 128 robots to bound memory, so N = 10 and 100 are
one chunk), the block-refinement `GridPartitioner.partition` and the public `cell_moments`
(validation and cache lookup included), milliseconds per call as the median and the minimum
of R timed calls after one warm-up (the minimum is the figure least disturbed by other load on
the machine). Both methods use the density already evaluated on the grid (the baseline is
not charged for it); the one-off cost of building the partitioner is printed separately.
"labels" says whether the refinement's label image equals the baseline's argmin pixel for
pixel. The exact (gridless) method is timed when coverage_policies.exact provides it.
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np

from coverage_policies import Domain, GridPartitioner, cell_moments, paper_density
from coverage_policies.partitions import grid_partitioner

RATIOS = np.array([2, 3, 1, 1, 2, 2, 3, 2, 2, 3])  # the paper's speed ratios
RESOLUTION = (400, 640)


def baseline_mw(
    X: np.ndarray, Y: np.ndarray, w: np.ndarray, p: np.ndarray, v: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Plain numpy: distance images ||q - p_i|| / v_i, argmin, bincount moments."""
    n = p.shape[0]
    best = np.full(X.size, np.inf)
    label = np.zeros(X.size, dtype=np.intp)
    x, y = X.ravel(), Y.ravel()
    for s in range(0, n, 128):
        ps, vs = p[s : s + 128], v[s : s + 128]
        t = np.sqrt((x - ps[:, 0, None]) ** 2 + (y - ps[:, 1, None]) ** 2) / vs[:, None]
        k = np.argmin(t, axis=0)
        tk = t[k, np.arange(x.size)]
        better = tk < best
        best[better] = tk[better]
        label[better] = k[better] + s
    mass = np.bincount(label, weights=w, minlength=n)
    mx = np.bincount(label, weights=w * x, minlength=n)
    my = np.bincount(label, weights=w * y, minlength=n)
    safe = np.where(mass > 0, mass, 1.0)
    centroid = np.where((mass > 0)[:, None], np.column_stack([mx, my]) / safe[:, None], p)
    return mass, centroid, label.reshape(X.shape)


def timed(
    fn: Callable[[], object], repeat: int, *, warm: bool = True
) -> tuple[float, float, object]:
    """(median ms, min ms, last result) over ``repeat`` calls, after one warm-up call."""
    if warm:
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return 1e3 * statistics.median(times), 1e3 * min(times), out


def fmt(t: tuple[float, float, object]) -> str:
    return f"{t[0]:.2f} ({t[1]:.2f})"


def exact_backend() -> Callable | None:
    try:
        from coverage_policies.exact import exact_cell_moments
    except ImportError:
        return None
    return exact_cell_moments


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=30, help="timed calls per entry (N <= 100)")
    ap.add_argument("--n", type=int, nargs="+", default=[10, 100, 1000], help="robot counts")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    domain = Domain()
    density = paper_density()
    t0 = time.perf_counter()
    part = GridPartitioner(domain, density, RESOLUTION)
    build_ms = 1e3 * (time.perf_counter() - t0)
    grid = domain.grid(RESOLUTION)
    X, Y = grid.mesh()
    w = density(X, Y).ravel() * grid.pixel_area
    grid_partitioner(density, domain, RESOLUTION)  # warm the cache cell_moments uses
    exact = exact_backend()
    rng = np.random.default_rng(args.seed)

    print(
        f"grid {RESOLUTION[0]} x {RESOLUTION[1]}, density (23); partitioner built once in "
        f"{build_ms:.1f} ms; ms per call: median (min)"
    )
    header = (
        f"{'N':>5} {'kind':>8} {'baseline':>16} {'refine':>13} {'speedup':>13} "
        f"{'cell_moments':>13} {'labels':>7} {'max|dm|':>8} {'exact':>13}"
    )
    print(header)
    print("-" * len(header))
    for n in args.n:
        p = np.column_stack([rng.uniform(-1.6, 1.6, n), rng.uniform(-1.0, 1.0, n)])
        v = 0.05 * np.resize(RATIOS, n)
        reps = args.repeat if n <= 100 else max(3, args.repeat // 6)
        for kind, weights in (("mw", v), ("voronoi", None), ("power", 2.0 * v)):
            print(row(part, density, domain, (X, Y, w), p, kind, weights, reps, exact))


def row(
    part: GridPartitioner,
    density: object,
    domain: Domain,
    pixels: tuple[np.ndarray, np.ndarray, np.ndarray],
    p: np.ndarray,
    kind: str,
    weights: np.ndarray | None,
    reps: int,
    exact: Callable | None,
) -> str:
    """One table row: time the refinement, cell_moments, and for MW the baseline."""
    n = p.shape[0]
    t_ref = timed(lambda: part.partition(p, kind, weights), reps)
    t_pub = timed(lambda: cell_moments(p, density, kind=kind, weights=weights), reps)
    base = speed = same = dm = ""
    if kind == "mw":
        base_reps = max(3, reps // 3) if n <= 100 else 1
        t_base = timed(lambda: baseline_mw(*pixels, p, weights), base_reps, warm=n <= 100)
        mass_b, _, label_b = t_base[2]
        got = part.partition(p, kind, weights, labels=True)
        diff = int((got.labels != label_b).sum())
        same = "same" if diff == 0 else f"{diff} px"
        dm = f"{np.abs(got.mass - mass_b).max():.0e}"
        base = fmt(t_base)
        speed = f"{t_base[0] / t_ref[0]:.0f}x ({t_base[1] / t_ref[1]:.0f}x)"
    t_exact = "n/a"
    # The exact (gridless) method: timed here once coverage_policies.exact provides it.
    if exact is not None and n <= 100:
        t_exact = fmt(timed(lambda: exact(p, density, kind, weights, domain), max(3, reps // 10)))
    return (
        f"{n:>5} {kind:>8} {base:>16} {fmt(t_ref):>13} {speed:>13} "
        f"{fmt(t_pub):>13} {same:>7} {dm:>8} {t_exact:>13}"
    )


if __name__ == "__main__":
    main()
