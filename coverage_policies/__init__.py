"""Coverage control for robots of different maximum speeds.

Densities, the domain and its grid, partitions (standard Voronoi, power, multiplicatively
weighted) with their cell moments and costs, target sampling and response-time metrics. The
controllers build on `cell_moments`. Exact (gridless) geometry lives in
``coverage_policies.exact`` and is imported only on demand (``method="exact"``).
"""

from coverage_policies.densities import (
    CallableDensity,
    Density,
    GaussianMixture,
    ImageDensity,
    Uniform,
    as_density,
    paper_density,
)
from coverage_policies.domain import PAPER_RESOLUTION, Domain, PixelGrid
from coverage_policies.metrics import ResponseTimes, response_times
from coverage_policies.moments import cell_moments
from coverage_policies.partitions import (
    GridPartition,
    GridPartitioner,
    generalized_cost,
    grid_partitioner,
    locational_cost,
    power_cost,
    score_coefficients,
    temporal_cost,
)
from coverage_policies.policies import (
    PAPER_SPEED_RATIOS,
    POLICIES,
    PUBLISHED_SPEED_SCALE,
    CoveragePolicy,
    CoverageSettings,
    PolicyStep,
    get_policy,
    paper_setting,
)
from coverage_policies.runs import RunResult, initial_poses, run_ideal, run_testbed
from coverage_policies.targets import sample_targets

__all__ = [
    "PAPER_RESOLUTION",
    "PAPER_SPEED_RATIOS",
    "POLICIES",
    "PUBLISHED_SPEED_SCALE",
    "CallableDensity",
    "CoveragePolicy",
    "CoverageSettings",
    "Density",
    "Domain",
    "GaussianMixture",
    "GridPartition",
    "GridPartitioner",
    "ImageDensity",
    "PixelGrid",
    "PolicyStep",
    "ResponseTimes",
    "RunResult",
    "Uniform",
    "as_density",
    "cell_moments",
    "generalized_cost",
    "get_policy",
    "grid_partitioner",
    "initial_poses",
    "locational_cost",
    "paper_density",
    "paper_setting",
    "power_cost",
    "response_times",
    "run_ideal",
    "run_testbed",
    "sample_targets",
    "score_coefficients",
    "temporal_cost",
]
