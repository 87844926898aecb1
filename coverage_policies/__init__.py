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
from coverage_policies.targets import sample_targets

__all__ = [
    "PAPER_RESOLUTION",
    "CallableDensity",
    "Density",
    "Domain",
    "GaussianMixture",
    "GridPartition",
    "GridPartitioner",
    "ImageDensity",
    "PixelGrid",
    "ResponseTimes",
    "Uniform",
    "as_density",
    "cell_moments",
    "generalized_cost",
    "grid_partitioner",
    "locational_cost",
    "paper_density",
    "power_cost",
    "response_times",
    "sample_targets",
    "score_coefficients",
    "temporal_cost",
]
