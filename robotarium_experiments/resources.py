"""What a run will take, estimated from its scenario before anything is allocated.

A scenario that would not fit in this machine's memory is refused up front, naming the field
that makes it large, the estimate and the limit, instead of failing after minutes of work
with a MemoryError (or the kernel's OOM killer). The estimates are deliberately simple upper
bounds of the big arrays a run holds at once:

- the partition grid: ``rows x cols`` pixels, about `GRID_BYTES_PER_PIXEL` bytes each (the
  density, labels and the partitioner's work arrays);
- the logs: every controller's run is kept until the end, ``(max_steps + 1) x N`` entries of
  `LOG_BYTES_PER_ROBOT_STEP` bytes (positions, headings, distances, costs) per controller;
- the targets: each count scored against every robot, `TARGET_BYTES_PER_ROBOT` bytes per
  target and robot;
- the robots themselves: `ROBOT_BYTES` each (a PyBullet body, its contacts, the barrier's
  rows);
- the response runs: their poses at every step, ``3 N`` float32 per step and event slot.

The time estimate is stated beside it (`validate` prints both) but not enforced: a long run
is a choice, a run that cannot fit is a mistake. ``force`` (``--force``) skips the check.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from robotarium_experiments.scenario import Scenario, ScenarioError

GRID_BYTES_PER_PIXEL = 64
LOG_BYTES_PER_ROBOT_STEP = 40
TARGET_BYTES_PER_ROBOT = 24
ROBOT_BYTES = 200_000
#: Seconds per control step and pixel (the partition), and per robot (physics, barrier),
#: measured on the paper's setting on this 2-core machine: 400 x 640, 10 robots, ~4 ms.
SECONDS_PER_STEP_PIXEL = 1.3e-8
SECONDS_PER_STEP_ROBOT = 4e-5
#: The share of the machine's memory one run may plan to use.
MEMORY_SHARE = 0.5
#: Sweeps: at most this many variants (each is a scenario held in memory and a run to do).
MAX_VARIANTS = 10_000


def machine_memory() -> int:
    """Physical memory of this machine, bytes (16 GiB if it cannot be read)."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return 16 << 30


def memory_limit() -> int:
    """Bytes a run may plan to use: `MEMORY_SHARE` of the machine's memory."""
    return int(MEMORY_SHARE * machine_memory())


#: The defaults the fields are compared with to say which one makes a run too large.
DEFAULT_SIZES = {
    "robots.count": 10,
    "stop.max_steps": 20_000,
    "partition.resolution": 400 * 640,
    "targets.counts": 111_300,
    "response.events": 300,
}


@dataclass(frozen=True)
class Estimate:
    """A run's memory (an upper bound, bytes), rough seconds, and the sizes they come from:
    field -> size (pixels for the resolution, targets for the counts; and ``policies``)."""

    nbytes: int
    seconds: float
    sizes: dict[str, int]

    @property
    def largest(self) -> str:
        """The field that makes the run large: the one whose default would shrink the
        estimate the most."""
        shrink = {
            f: self.nbytes / max(_bytes({**self.sizes, f: default}), 1)
            for f, default in DEFAULT_SIZES.items()
        }
        return max(shrink, key=shrink.__getitem__)


def _bytes(sizes: dict[str, int]) -> int:
    n = max(sizes["robots.count"], 1)
    logs = sizes["policies"] * (sizes["stop.max_steps"] + 1) * LOG_BYTES_PER_ROBOT_STEP
    return (
        sizes["partition.resolution"] * GRID_BYTES_PER_PIXEL
        + n * (ROBOT_BYTES + logs)
        + sizes["targets.counts"] * n * TARGET_BYTES_PER_ROBOT
        + sizes["response.events"] * n * 3 * 4 * 64  # response poses, ~64 steps an event
    )


def estimate(scenario: Scenario) -> Estimate:
    """Upper-bound bytes and rough seconds of running ``scenario`` (see the module)."""
    rows, cols = scenario.partition.resolution
    response = scenario.response
    sizes = {
        "robots.count": scenario.robots.number,
        "stop.max_steps": scenario.stop.max_steps,
        "partition.resolution": rows * cols,
        "targets.counts": sum(scenario.targets.counts) + 100 * scenario.targets.sets_of_100,
        "response.events": 0 if response is None else response.events + response.stream_events,
        "policies": len(scenario.policies.names),
    }
    per_step = SECONDS_PER_STEP_PIXEL * rows * cols + SECONDS_PER_STEP_ROBOT * sizes["robots.count"]
    seconds = sizes["policies"] * sizes["stop.max_steps"] * per_step
    return Estimate(nbytes=_bytes(sizes), seconds=seconds, sizes=sizes)


def _size(nbytes: float) -> str:
    for unit in ("bytes", "kB", "MB", "GB", "TB", "PB"):
        if nbytes < 1000 or unit == "PB":
            return f"{nbytes:,.0f} {unit}" if unit == "bytes" else f"{nbytes:,.1f} {unit}"
        nbytes /= 1000
    raise AssertionError("unreachable")


def describe(est: Estimate) -> str:
    """One line for `validate`: the memory estimate and the time estimate."""
    hours = est.seconds / 3600
    when = f"{est.seconds:,.0f} s" if hours < 1 else f"{hours:,.1f} h"
    return f"estimate: at most {_size(est.nbytes)} of memory, up to {when} of coverage runs"


def check_resources(scenario: Scenario, *, force: bool = False) -> Estimate:
    """The `estimate` of ``scenario``; `ScenarioError` naming the field that makes it too
    large for this machine (unless ``force``)."""
    est = estimate(scenario)
    limit = memory_limit()
    if est.nbytes > limit and not force:
        field = est.largest
        raise ScenarioError(
            [
                f"{field}: the run would need about {_size(est.nbytes)} of memory, more than "
                f"this machine's limit of {_size(limit)} (half its memory); --force runs it "
                "anyway"
            ]
        )
    return est
