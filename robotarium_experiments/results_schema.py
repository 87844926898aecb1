"""results.json, schema version 2, as pydantic models: the run builds its document from them
(`robotarium_experiments.run_state.build_results`) and `results_check.check_results` reads
files with them, so the two cannot drift apart.

Every object is strict (a bool is not a number, a string is not a number, an integer is a
number), closed (a key the schema does not name is an error) and finite. The README's
results.json section documents each key; its migration note says what version 1 was.
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

from coverage_policies.kinds import CellKind

#: The version written by this code. Version 1 (files written before) is read by
#: `results_check.upgrade_results`.
SCHEMA_VERSION = 2

Number = float
NonNegative = Annotated[float, Field(ge=0)]
Count = Annotated[int, Field(ge=0)]
Status = Literal["running", "complete", "interrupted", "failed"]
ResponseMode = Literal["single", "stream"]

#: The density kinds of results.json's ``density`` entries.
DENSITY_KINDS = ("paper", "gaussian_mixture", "uniform")

#: The per-event quantities of a response entry, each a `Summary`.
RESPONSE_SUMMARIES: tuple[str, ...] = (
    "measured",
    "predicted",
    "predicted_from_station",
    "predicted_to_capture",
    "ratio",
    "capture_ratio",
    "waiting",
    "total",
)

#: The renderers a camera video's ``renderer`` may name.
CAMERA_RENDERERS: tuple[str, ...] = ("osmesa", "egl", "tiny")


class Entry(BaseModel):
    """An object of results.json: strict, closed, finite."""

    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


class Robots(Entry):
    """``robots``: the count, the resolved speeds, gains and power weights ``(N,)``, and the
    initial poses ``(N, 3)`` ``[x, y, theta]``."""

    count: Annotated[int, Field(ge=1)]
    speeds: list[Number]
    gains: list[Number]
    power_weights: list[Number]
    initial_poses: list[list[Number]]


class DensityEntry(Entry):
    """A density: its kind, the Sigma reading of (23) (``paper`` only) and a mixture's
    parameters (``gaussian_mixture`` only; absent otherwise)."""

    kind: Literal["paper", "gaussian_mixture", "uniform"]
    sigma_reading: Literal["covariance", "standard_deviation"] | None
    weights: list[Number] | None = None
    means: list[list[Number]] | None = None
    covariances: list[list[list[Number]]] | None = None


class Densities(Entry):
    """``density``: the policies' and the targets' densities."""

    policies: DensityEntry
    targets: DensityEntry


class TargetsEntry(Entry):
    """``targets``: what was drawn and with which generator."""

    counts: list[Annotated[int, Field(ge=1)]]
    sets_of_100: Count
    seed: int | None
    rng: str
    file: str | None


class SingleIntegratorBarrier(Entry):
    """The response runs' barrier for scenario barrier kind ``si_with_boundary``."""

    kind: Literal["unicycle_with_boundary"]
    gain: Number
    safety_radius: Number
    projection_distance: Number
    magnitude_limit: Number


class BodySafeBarrier(Entry):
    """The response runs' barrier for scenario barrier kind ``body_safe``."""

    kind: Literal["body_safe"]
    gain: Number
    projection_distance: Number
    recovery_speed: Number
    safety_margin: Number
    liveness: bool


class PairedMeans(Entry):
    """``response.paired.<mode>``: means by policy over the events every policy captured."""

    policies: list[str]
    events: Count
    of: Count
    predicted_mean: dict[str, Number | None]
    measured_mean: dict[str, Number | None]
    total_mean: dict[str, Number | None]


class ResponseSettings(Entry):
    """``response``: the settings the response runs used."""

    modes: Annotated[list[ResponseMode], Field(min_length=1)]
    events: Annotated[int, Field(ge=1)]
    stream_events: Annotated[int, Field(ge=1)]
    rate: Number | None
    rule: Literal["owner", "fastest"]
    capture_radius: NonNegative
    dwell: NonNegative
    wall_margin: NonNegative
    region: list[Number] | None
    walls: list[Number]
    backend: str
    backend_options: dict[str, int] | None
    barrier: Annotated[SingleIntegratorBarrier | BodySafeBarrier, Field(discriminator="kind")]
    give_up: list[Number]
    seed: int | None
    rng: str
    max_time: Number | None
    paired: dict[str, PairedMeans]
    file: str | None


class Safety(Entry):
    """A safety report: ``robotarium_sim.safety.SafetyReport.to_dict()`` and who checked it
    (``testbed``, or ``log`` for an ideal run's logged points)."""

    steps: Count
    boundary_violations: Count
    collisions: Count
    actuator_violations: Count
    body_contacts: Count
    barrier_failures: Count
    worst_robot_boundary_steps: Count
    worst_robot_collision_steps: Count
    barrier_failure_messages: list[str]
    boundary_steps: Count
    worst_robot_collision_events: Count
    diameter_collisions: Count
    robot_violation_seconds: list[NonNegative]
    starting_violations: Count = 0  # new in version 2; version-1 files had no such check
    ok: bool
    checked_by: Literal["testbed", "log"]


class TimeStats(Entry):
    """``{mean, median, p95, worst}`` of times to reach targets, seconds."""

    mean: NonNegative
    median: NonNegative
    p95: NonNegative
    worst: NonNegative


class RuleStats(Entry):
    """The two rules' statistics: ``owner`` (the paper's metric) and ``fastest``."""

    owner: TimeStats
    fastest: TimeStats


class Summary(Entry):
    """ "stats" of a response entry: ``count`` and the statistics over the events where the
    quantity is defined, null when ``count`` is 0."""

    count: NonNegative
    mean: Number | None
    median: Number | None
    p5: Number | None
    p95: Number | None
    min: Number | None
    max: Number | None


class ResponseEntry(Entry):
    """``policies.<name>.response.<mode>``: one response run."""

    events: Count
    captured: Count
    abandoned: Count
    unserved: Count
    served_by_non_owner: Count
    detoured: Count
    return_detour_steps: Count
    measured: Summary
    predicted: Summary
    predicted_from_station: Summary
    predicted_to_capture: Summary
    ratio: Summary
    capture_ratio: Summary
    waiting: Summary
    total: Summary
    departures: dict[str, Summary]
    safety: Safety
    barrier_failures: Count
    completed: bool
    steps: Count
    simulated_time_s: NonNegative
    max_time_s: NonNegative
    wall_time_s: NonNegative


class PolicyEntry(Entry):
    """``policies.<name>``: one controller's run and its scores (``response`` only with a
    response section)."""

    kind: CellKind
    cost: str
    cell_weights: list[Number] | None
    final_poses: list[list[Number]]
    speeds: list[Number]
    steps: Count
    converged: bool
    tolerance: Number
    simulated_time_s: NonNegative
    wall_time_s: NonNegative
    initial_cost: Number
    final_cost: Number
    max_distance_to_centroid: NonNegative
    cost_history: Annotated[list[Number], Field(min_length=1)]
    cost_history_steps: list[int]
    cost_history_subsampled: bool
    safety: Safety
    barrier_failures: Count
    targets: dict[str, RuleStats]
    target_sets: list[RuleStats]
    response: dict[str, ResponseEntry] | None = None


class VideoEntry(Entry):
    """``videos[i]``: a video written (``mode``, ``event``, ``window`` for response videos,
    ``policies`` for the side-by-side one; absent otherwise)."""

    file: str
    policy: str | None
    frames: Count
    view: Literal["topdown", "camera", "response", "compare"]
    renderer: str
    mode: ResponseMode | None = None
    event: Count | None = None
    window: list[Number] | None = None
    policies: list[str] | None = None


class Files(Entry):
    """``files``: the run directory's files by role, relative paths (null: not written)."""

    scenario: str
    provenance: str
    trajectories: str | None
    targets: str | None
    response: str | None
    tables: list[str]


class Results(Entry):
    """A results.json document, schema version 2."""

    schema_version: Literal[2]
    scenario: str
    status: Status
    interrupted: bool
    phase: str | None
    stopped_during: str | None
    error: str | None
    backend: str
    paper_setting: bool
    seed: int
    dt: Number
    tolerance: Number
    max_steps: Count
    robots: Robots
    density: Densities
    targets: TargetsEntry
    response: ResponseSettings | None
    policies: dict[str, PolicyEntry]
    figures: list[str]
    videos: list[VideoEntry]
    files: Files
    warnings: list[str]
    notes: list[str]

    def document(self) -> dict[str, object]:
        """The JSON document: keys in schema order; the optional keys of `DensityEntry`,
        `PolicyEntry` and `VideoEntry` only where they were given."""
        return self.model_dump(mode="json", exclude_unset=True)
