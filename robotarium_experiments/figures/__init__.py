"""The run's figures as PNG files of one fixed pixel size.

Analogues of the paper's Fig. 1 and 2 (standard and MW cells of the same poses), Fig. 3 (two
robots and their Apollonius circle), Fig. 4 (Lemma 2's centre and radius), Fig. 5 (final
formations over the density, with trajectories) and Fig. 6 (target sets); the controllers'
trajectories from the common start, Table II beside the published values, cost against time,
the distribution of times to reach a target and the response runs' travel times. Robots are
numbered from 1, in the order of the position arrays.

Modules: `style` (sizes, colours, names), `canvas` (a figure and its PNG, written
atomically), `drawing` (blocks shared with the top-down videos), then one module per figure
family: `cells`, `formations`, `charts`, `response`.
"""

from robotarium_experiments.figures.canvas import new_figure, save_figure
from robotarium_experiments.figures.cells import (
    apollonius_circle,
    figure_lemma2,
    figure_partition,
    figure_two_robots,
    paper_pair_layout,
)
from robotarium_experiments.figures.charts import (
    figure_costs,
    figure_table2,
    figure_time_distributions,
)
from robotarium_experiments.figures.drawing import (
    PartitionDrawing,
    arena_axes,
    check_figure_weights,
    density_image,
    draw_density,
    draw_partition,
    draw_robots,
    exact_loops,
    exact_outlines,
    inside,
)
from robotarium_experiments.figures.formations import (
    figure_formations,
    figure_target_sets,
    figure_trajectories,
)
from robotarium_experiments.figures.response import (
    ResponseDrawing,
    check_responses,
    draw_response,
    figure_response,
)
from robotarium_experiments.figures.style import (
    CELL_ALPHA,
    DENSITY_LABEL,
    FIGURE_SIZE,
    KIND_NAMES,
    POLICY_NAMES,
    policy_color,
    policy_name,
    robot_colors,
)

__all__ = [
    "CELL_ALPHA",
    "DENSITY_LABEL",
    "FIGURE_SIZE",
    "KIND_NAMES",
    "POLICY_NAMES",
    "PartitionDrawing",
    "ResponseDrawing",
    "apollonius_circle",
    "arena_axes",
    "check_figure_weights",
    "check_responses",
    "density_image",
    "draw_density",
    "draw_partition",
    "draw_response",
    "draw_robots",
    "exact_loops",
    "exact_outlines",
    "figure_costs",
    "figure_formations",
    "figure_lemma2",
    "figure_partition",
    "figure_response",
    "figure_table2",
    "figure_target_sets",
    "figure_time_distributions",
    "figure_trajectories",
    "figure_two_robots",
    "inside",
    "new_figure",
    "paper_pair_layout",
    "policy_color",
    "policy_name",
    "robot_colors",
    "save_figure",
]
