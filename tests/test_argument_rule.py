"""coverage_policies and the video writers check scalars by robotarium_sim.validation's rule:
TypeError for a wrong type (a bool is no number), ValueError for a wrong value, one message
form ``<name> must be ...; got <value>``."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from coverage_policies.densities import paper_density
from coverage_policies.response import run_response
from coverage_policies.runs import run_ideal
from coverage_policies.targets import sample_targets
from robotarium_experiments.figures.charts import figure_costs
from robotarium_experiments.video.checks import at_least, check_trajectory, frame_size

POSES = np.array([[0.0], [0.0], [0.0]])
EVENTS = [[0.5, 0.0]]


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda: paper_density().sample(True, np.random.default_rng(0)), TypeError,
         "n must be an integer; got True"),
        (lambda: paper_density().sample(-1, np.random.default_rng(0)), ValueError,
         "n must be non-negative; got -1"),
        (lambda: sample_targets(paper_density(), 2.0, rng=0), TypeError,
         "n must be an integer; got 2.0"),
        (lambda: run_ideal("lloyd", None, np.zeros((2, 2)), tolerance=True), TypeError,
         "tolerance must be a real number; got True"),
        (lambda: run_ideal("lloyd", None, np.zeros((2, 2)), max_steps=-1), ValueError,
         "max_steps must be non-negative; got -1"),
        (lambda: run_ideal("lloyd", None, np.zeros((2, 2)), dt=0.0), ValueError,
         "dt must be finite and positive; got 0.0"),
        (lambda: run_response(POSES, [0.2], EVENTS, capture_radius=True), TypeError,
         "capture_radius must be a real number; got True"),
        (lambda: run_response(POSES, [0.2], EVENTS, dwell=-0.5), ValueError,
         "dwell must be finite and non-negative; got -0.5"),
        (lambda: run_response(POSES, [0.2], EVENTS, max_time=np.inf), ValueError,
         "max_time must be finite and positive; got inf"),
        (lambda: at_least("strip", 8, 16), ValueError, "strip must be >= 16; got 8"),
        (lambda: at_least("strip", 16.0, 16), TypeError, "strip must be an integer; got 16.0"),
        (lambda: frame_size((640, True)), TypeError, r"size\[1\] must be an integer; got True"),
        (lambda: frame_size((640,)), ValueError, r"size must be \(width, height\); got \(640,\)"),
        (lambda: frame_size((641, 400)), ValueError,
         r"size must be even and at least 16 pixels each way \(yuv420p\); got \(641, 400\)"),
        (lambda: check_trajectory(np.zeros((3, 2)), None), ValueError,
         r"positions must have shape \(T\+1, N, 2\); got shape \(3, 2\)"),
    ],
)  # fmt: skip
def test_scalars_follow_the_testbed_rule(call: Callable[[], object], error: type, message: str):
    with pytest.raises(error, match=f"^{message}$"):
        call()


def test_good_values_pass_through_as_numbers(tmp_path: Path) -> None:
    assert at_least("strip", np.int16(20), 16) == 20
    assert frame_size([np.int64(640), 400]) == (640, 400)
    assert paper_density().sample(np.uint8(3), np.random.default_rng(0)).shape == (3, 2)
    with pytest.raises(TypeError, match=r"^dt must be a real number; got True$"):
        figure_costs(tmp_path / "c.png", {"lloyd": [1.0, 0.5]}, True)
    assert not list(tmp_path.iterdir())
