"""The response runs' part of a plan: their events (drawn per mode), walls, region,
certificate and time caps, and the checks of the response section (:mod:`.plan` builds the
rest and re-exports these names)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from coverage_policies.array_types import FloatArray
from coverage_policies.domain import Domain
from coverage_policies.response import DEFAULT_GIVE_UP, poisson_arrivals
from coverage_policies.targets import sample_targets
from robotarium_experiments.scenario import DEFAULT_BARRIER_GAINS, Scenario, ScenarioError

if TYPE_CHECKING:
    from robotarium_experiments.plan import Plan

#: Order of the children spawned from the response generator, one per mode.
RESPONSE_MODES: tuple[str, ...] = ("single", "stream")
#: Slack added to the default response ``max_time`` per event, s.
RESPONSE_SLACK = 10.0


@dataclass(frozen=True, eq=False)
class ResponseEvents:
    """The events of one response mode, the same for every policy (a paired comparison).

    Attributes
    ----------
    mode : ``"single"`` (one at a time) or ``"stream"`` (Poisson arrivals).
    events : (M, 2) event points, m.
    arrival_times : (M,) appearance times of the stream, s; None in single-event mode (each
        event is released once the previous one is served and every robot is home).
    """

    mode: str
    events: FloatArray
    arrival_times: FloatArray | None


def response_walls(scenario: Scenario) -> tuple[float, float, float, float]:
    """``(xmin, xmax, ymin, ymax)`` of the walls of the response runs' barrier: the
    scenario's ``barrier.boundary``, else the domain (as for the coverage runs)."""
    boundary = scenario.barrier.boundary
    return scenario.domain.as_tuple() if boundary is None else boundary.as_tuple()


def response_region(scenario: Scenario) -> Domain | None:
    """Where response events are drawn: the domain, intersected with the walls moved
    ``response.wall_margin`` inwards; None when that leaves nothing (or no response section)."""
    spec = scenario.response
    if spec is None:
        return None
    m = spec.wall_margin
    d = scenario.domain.as_tuple()
    w = response_walls(scenario)
    xmin, xmax = max(d[0], w[0] + m), min(d[1], w[1] - m)
    ymin, ymax = max(d[2], w[2] + m), min(d[3], w[3] - m)
    if not (xmin < xmax and ymin < ymax):
        return None
    return Domain(xmin, xmax, ymin, ymax)


@dataclass(frozen=True)
class ResponseBarrier:
    """The certificate the response runs drive through (``response.certificate``).

    Attributes
    ----------
    kind : str
        ``"body_safe"`` or ``"unicycle_with_boundary"``.
    gain : float
        ``barrier.gain`` when ``barrier.kind`` is the same family (body-safe, or the SI
        certificate for rps' unicycle one), else that kind's default (5 /s, 100).
    body_safe_options : dict or None
        ``barrier``'s body-safe keywords (``recovery_speed``, ``safety_margin``, ``liveness``)
        for the body-safe kind, None for rps' one.
    """

    kind: str
    gain: float
    body_safe_options: dict[str, Any] | None


def response_barrier(scenario: Scenario) -> ResponseBarrier:
    """The response runs' certificate and its gain (:class:`ResponseBarrier`)."""
    spec, b = scenario.response, scenario.barrier
    kind = "body_safe" if spec is None else spec.certificate
    family = "body_safe" if kind == "body_safe" else "si_with_boundary"
    gain = b.resolved_gain if b.kind == family else DEFAULT_BARRIER_GAINS[family]
    return ResponseBarrier(kind, gain, b.body_safe_keywords if kind == "body_safe" else None)


def response_safety_radius(scenario: Scenario) -> float:
    """The unicycle certificate's radius for the response runs, m.

    rps 1.x's unicycle certificate certifies the points ``projection_distance`` ahead with
    radius ``safety_radius + projection_distance``; the scenario's barrier is the SI
    certificate at those same points with radius ``barrier.safety_radius``. So the same
    constraint on the projected points is ``barrier.safety_radius - barrier.projection_distance``
    (0.17 - 0.05 = 0.12, rps' default), and the walls keep the points the same
    ``barrier.safety_radius / 2`` inside.
    """
    b = scenario.barrier
    return round(b.safety_radius - b.projection_distance, 12)  # 0.12, not 0.12000000000000001


def response_backend_options(scenario: Scenario) -> dict[str, int] | None:
    """PyBullet's ``substeps`` / ``solver_iterations`` of the scenario for response runs on
    PyBullet (None: the backend's defaults)."""
    spec = scenario.response
    if spec is None or spec.backend != "pybullet" or scenario.backend.kind != "pybullet":
        return None
    b = scenario.backend
    options = {
        key: getattr(b, key)
        for key in ("substeps", "solver_iterations")
        if getattr(b, key) is not None
    }
    return options or None


def response_event_budget(scenario: Scenario, speeds: FloatArray) -> float:
    """Simulated seconds one event can take at most without a hang, s: the slowest robot
    crossing the walls' diagonal to the give-up time (``3 d / v + 10`` s), the dwell, the
    drive home, and `RESPONSE_SLACK`."""
    spec = scenario.response
    assert spec is not None
    w = response_walls(scenario)
    crossing = math.hypot(w[1] - w[0], w[3] - w[2]) / float(np.min(speeds))
    factor, extra = DEFAULT_GIVE_UP
    return (factor + 1.0) * crossing + extra + spec.dwell + RESPONSE_SLACK


def response_max_time(plan: Plan, events: ResponseEvents) -> float:
    """The simulated-time cap of one response run, s: ``response.max_time`` if given, else
    generous from the count: single-event mode ``M`` times `response_event_budget` (each event
    served alone); a stream its last arrival plus ``ceil(M / N)`` budgets (the N robots
    sharing the events)."""
    spec = plan.scenario.response
    assert spec is not None
    if spec.max_time is not None:
        return spec.max_time
    m = events.events.shape[0]
    budget = response_event_budget(plan.scenario, plan.speeds)
    if events.arrival_times is None:
        return m * budget
    share = math.ceil(m / plan.number_of_robots)
    return float(events.arrival_times[-1]) + share * budget


def draw_response_events(plan: Plan) -> dict[str, ResponseEvents]:
    """The response events of each mode of ``response.modes``, in that order.

    The parent generator `Plan.response_rng` spawns one child per entry of `RESPONSE_MODES`
    (``single``, ``stream``). ``single`` draws ``response.events`` points; ``stream`` draws
    ``response.stream_events`` points and then their Poisson arrival times at
    ``response.rate`` (`poisson_arrivals`). Points come from the targets' density restricted to
    `response_region` (the paper's redraw rule applied to the shrunk rectangle, i.e. draws
    closer than ``wall_margin`` to a wall are redrawn).
    """
    spec = plan.scenario.response
    if spec is None:
        return {}
    region = response_region(plan.scenario)
    if region is None:
        raise ScenarioError(["response.wall_margin: leaves no room for events in the domain"])
    children = dict(
        zip(RESPONSE_MODES, plan.response_rng().spawn(len(RESPONSE_MODES)), strict=True)
    )
    density = plan.target_density
    out: dict[str, ResponseEvents] = {}
    for mode in spec.modes:
        rng = children[mode]
        if mode == "single":
            q = sample_targets(density, spec.events, region, rng)
            out[mode] = ResponseEvents(mode, q, None)
        else:
            assert spec.rate is not None
            q = sample_targets(density, spec.stream_events, region, rng)
            out[mode] = ResponseEvents(mode, q, poisson_arrivals(spec.rate, q.shape[0], rng))
    return out


def response_problems(scenario: Scenario) -> list[str]:
    """What is wrong with the scenario's response section (numbers, not types)."""
    spec = scenario.response
    if spec is None:
        return []
    problems = []
    if response_region(scenario) is None:
        d = spec.wall_margin
        problems.append(
            f"response.wall_margin: {d:g} m from the walls {response_walls(scenario)} leaves no "
            f"room for events in the domain {scenario.domain.as_tuple()}"
        )
    b = scenario.barrier
    rps_certificate = response_barrier(scenario).kind == "unicycle_with_boundary"
    if rps_certificate and b.safety_radius <= b.projection_distance:
        problems.append(
            f"barrier.safety_radius: must be > barrier.projection_distance "
            f"({b.projection_distance:g}) for the response runs' unicycle certificate (radius "
            f"safety_radius - projection_distance), got {b.safety_radius:g}"
        )
    return problems
