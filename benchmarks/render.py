"""Frames per second of the camera video's renderers: OSMesa, EGL and TinyRenderer, at
640 x 400 and 1280 x 800, for 10 and 50 robots, in one run.

Run: python benchmarks/render.py [--frames F] [--sizes 640x400 1280x800] [--robots 10 50]

Each renderer draws the same `CameraScene` (walls, density floor, GRITSbots with heading
arrows; OSMesa also the MW cells' boundaries, given as lines computed once) through the same
camera, robots on a lattice over the arena moving a little every frame. The renderers take
turns frame by frame (OSMesa, EGL, TinyRenderer, OSMesa, ...), so load from other processes
falls on all of them alike. A frame is `CameraScene.render`: poses into PyBullet, drawing, the
pixels back as a numpy array (not the numbers, the clock or the MP4 encoding, which every
renderer shares). Printed: milliseconds per frame as the median and the minimum of F frames
after two warm-up frames, frames per second from the median, the load average before and
after, and whether the goals hold (OSMesa at least 30 fps at 640 x 400 for 10 robots, and not
slower than TinyRenderer at any size). A renderer that does not work here is left out, with
the reason.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import time

import numpy as np

from coverage_policies import Domain, paper_density
from robotarium_experiments.video import CameraScene, cell_lines, egl, egl_status, osmesa_status

GOAL_FPS = 30.0


def lattice(n: int, domain: Domain, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """``n`` positions ``(n, 2)`` on a lattice filling the arena and random headings."""
    cols = math.ceil(math.sqrt(n * domain.width / domain.height))
    rows = math.ceil(n / cols)
    xs = np.linspace(domain.xmin + 0.15, domain.xmax - 0.15, cols)
    ys = np.linspace(domain.ymin + 0.15, domain.ymax - 0.15, rows)
    grid = np.array([[x, y] for y in ys for x in xs])[:n]
    return grid, rng.uniform(-math.pi, math.pi, n)


def renderers() -> list[str]:
    """The renderers that work here, OSMesa first; prints the reason for any left out."""
    # The EGL test loads Mesa in a child process; on a busy machine that takes minutes.
    egl.EGL_PROBE_TIMEOUT = max(egl.EGL_PROBE_TIMEOUT, 900.0)
    found = []
    for name, status in (("osmesa", osmesa_status), ("egl", egl_status)):
        ok, reason = status()
        if ok:
            found.append(name)
        else:
            print(f"{name}: left out ({reason})")
    return [*found, "tiny"]


def bench(names: list[str], size: tuple[int, int], n: int, frames: int) -> dict[str, list[float]]:
    """Seconds per frame of each renderer, frame by frame in turn."""
    domain = Domain()
    rng = np.random.default_rng(0)
    p0, h0 = lattice(n, domain, rng)
    speeds = rng.uniform(0.05, 0.15, n)
    lines = cell_lines(p0, "mw", speeds, domain, None if n <= 20 else _grid(domain))
    scenes = {
        name: CameraScene(domain, n, size, renderer=name, density=paper_density()) for name in names
    }
    times: dict[str, list[float]] = {name: [] for name in names}
    try:
        for k in range(frames + 2):
            p = p0 + 0.002 * k * np.column_stack([np.cos(h0), np.sin(h0)])
            h = h0 + 0.01 * k
            for name, scene in scenes.items():
                start = time.perf_counter()
                image = scene.render(p, h, lines=lines)
                elapsed = time.perf_counter() - start
                if image.shape != (size[1], size[0], 4):
                    raise RuntimeError(f"{name} gave a frame of shape {image.shape}")
                if k >= 2:
                    times[name].append(elapsed)
    finally:
        for scene in scenes.values():
            scene.close()
    return times


def _grid(domain: Domain):  # the label grid of the camera video with many robots
    from coverage_policies.partitions import GridPartitioner

    return GridPartitioner(domain, 1.0, (200, 320))


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=30, help="timed frames per renderer and case")
    ap.add_argument("--sizes", nargs="+", default=["640x400", "1280x800"])
    ap.add_argument("--robots", nargs="+", type=int, default=[10, 50])
    args = ap.parse_args(argv)
    sizes = [tuple(int(v) for v in s.lower().split("x")) for s in args.sizes]
    names = renderers()
    gl = None
    if "osmesa" in names:
        from robotarium_experiments.video import osmesa_info

        gl = osmesa_info()
    print(f"python {sys.version.split()[0]}, {os.cpu_count()} cores, OSMesa GL: {gl}")
    print(f"load average before: {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    rows = []
    for width, height in sizes:
        for n in args.robots:
            times = bench(names, (width, height), n, args.frames)
            for name in names:
                t = times[name]
                median, best = statistics.median(t), min(t)
                rows.append((f"{width} x {height}", n, name, median, best))
    print(f"load average after:  {' '.join(f'{x:.2f}' for x in os.getloadavg())}")
    print()
    print(
        "| size | robots | renderer | ms / frame (median) | fps (median) | ms / frame (min) "
        "| fps (min) |"
    )
    print("|---|---|---|---|---|---|---|")
    for size, n, name, median, best in rows:
        print(
            f"| {size} | {n} | {name} | {1000 * median:.1f} | {1 / median:.1f} | "
            f"{1000 * best:.1f} | {1 / best:.1f} |"
        )
    by = {(size, n, name): median for size, n, name, median, _ in rows}
    if "osmesa" in names:
        key = ("640 x 400", 10, "osmesa")
        if key in by:
            fps = 1 / by[key]
            verdict = "met" if fps >= GOAL_FPS else "not met"
            print(
                f"\ngoal OSMesa >= {GOAL_FPS:.0f} fps at 640 x 400, 10 robots: {fps:.1f} "
                f"({verdict})"
            )
        slower = [
            f"{size}, {n} robots"
            for (size, n, name), m in by.items()
            if name == "tiny" and by[(size, n, "osmesa")] > m
        ]
        print(
            "goal OSMesa not slower than TinyRenderer: "
            + ("met at every size" if not slower else f"not met at {', '.join(slower)}")
        )


if __name__ == "__main__":
    main()
