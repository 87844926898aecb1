"""The recording hook of ``run_script``: poses, injected starts, replayed draws, the step cap."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import robotarium_sim.utilities.misc as misc
from robotarium_sim.rps_shim import run_script
from robotarium_sim.script_recording import ScriptRecorder, StepLimitReached

# Straight lines (w = 0) so that the exact kinematic backend moves x by v * T per step.
SCRIPT = """
import numpy as np
import rps.robotarium as robotarium
from rps.utilities.misc import generate_initial_conditions

N = 3
r = robotarium.Robotarium(number_of_robots=N, show_figure=False)
goals = generate_initial_conditions(N)
speed = float(goals[0, 0])
while True:
    x = r.get_poses()
    r.set_velocities(np.arange(N), np.vstack((np.full(N, speed), np.zeros(N))))
    r.step()
"""

START = np.array([[-0.5, 0.0, 0.5], [0.2, -0.2, 0.0], [0.0, 0.0, 0.0]])


def run(tmp_path: Path, recorder: ScriptRecorder, text: str = SCRIPT) -> None:
    script = tmp_path / "script.py"
    script.write_text(text)
    run_script(script, on_start=recorder.install, backend="kinematic", sim_in_real_time=False)


def test_records_the_injected_start_and_every_step(tmp_path: Path) -> None:
    goal_draw = np.full((3, 3), 0.1)
    recorder = ScriptRecorder(
        initial_conditions=START, draws=[("generate_initial_conditions", goal_draw)], max_steps=25
    )
    with pytest.raises(StepLimitReached, match="25 steps"):
        run(tmp_path, recorder)
    assert recorder.steps == 25
    assert recorder.trajectory.shape == (26, 3, 3)
    np.testing.assert_allclose(recorder.trajectory[0], START)
    # The replayed draw set the speed: 0.1 m/s for 25 steps of 0.033 s.
    np.testing.assert_allclose(recorder.trajectory[-1, 0] - START[0], 25 * 0.033 * 0.1, atol=1e-12)
    assert (recorder.replayed, recorder.replay_mismatches) == (1, [])
    assert recorder.safety()["steps"] == 25
    assert recorder.robotariums == 1


def test_draws_that_do_not_match_fall_back_to_our_own(tmp_path: Path) -> None:
    recorder = ScriptRecorder(
        initial_conditions=START, draws=[("generate_initial_conditions", np.ones((3, 2)))]
    )
    recorder.max_steps = 2
    with pytest.raises(StepLimitReached):
        run(tmp_path, recorder)
    assert recorder.replayed == 0
    assert recorder.replay_mismatches == ["generate_initial_conditions (3, 3)"]


def test_a_script_passing_its_own_start_keeps_it(tmp_path: Path) -> None:
    text = SCRIPT.replace("show_figure=False)", "show_figure=False, initial_conditions=OWN)")
    text = text.replace(
        "N = 3", "N = 3\nOWN = np.array([[1.0, 1.2, 1.4], [0.5, 0.5, 0.5], [0, 0, 0]])"
    )
    recorder = ScriptRecorder(initial_conditions=START, max_steps=1)
    with pytest.raises(StepLimitReached):
        run(tmp_path, recorder, text)
    np.testing.assert_allclose(recorder.trajectory[0, 0], [1.0, 1.2, 1.4])


def test_nothing_outside_the_run_changes(tmp_path: Path) -> None:
    before = misc.generate_initial_conditions
    recorder = ScriptRecorder(initial_conditions=START, max_steps=1)
    with pytest.raises(StepLimitReached):
        run(tmp_path, recorder)
    assert misc.generate_initial_conditions is before
    assert "rps" not in sys.modules


def test_steps_of_the_constructor_are_counted_apart(tmp_path: Path) -> None:
    """A constructor that steps (as V2's initialization does) adds to initialization_steps."""
    recorder = ScriptRecorder(initial_conditions=START, max_steps=3)

    def install_over_an_initializing_robotarium() -> None:
        module = sys.modules["rps.robotarium"]  # the shim's stand-in for this run
        base = module.Robotarium

        class Initializing(base):  # type: ignore[misc, valid-type]
            def __init__(self, *args: object, **kwargs: object) -> None:
                super().__init__(*args, **kwargs)
                for _ in range(7):
                    self.get_poses()
                    self.set_velocities(np.arange(3), np.array([[0.1] * 3, [0.0] * 3]))
                    self.step()

        module.Robotarium = Initializing
        recorder.install()

    script = tmp_path / "script.py"
    script.write_text(SCRIPT)
    with pytest.raises(StepLimitReached):
        run_script(
            script,
            on_start=install_over_an_initializing_robotarium,
            backend="kinematic",
            sim_in_real_time=False,
        )
    assert (recorder.initialization_steps, recorder.steps) == (7, 3)
    # The start is where the initialization left the robots: 7 steps at 0.1 m/s along x.
    np.testing.assert_allclose(recorder.trajectory[0, 0] - START[0], 7 * 0.033 * 0.1, atol=1e-12)


def test_install_needs_the_aliases() -> None:
    with pytest.raises(RuntimeError, match=r"on_start=recorder\.install"):
        ScriptRecorder().install()


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"initial_conditions": np.zeros((2, 3))}, ValueError, r"shape \(3, N\)"),
        ({"initial_conditions": np.full((3, 1), np.nan)}, ValueError, "NaN"),
        ({"max_steps": 0}, ValueError, "max_steps must be at least 1"),
        ({"max_steps": 2.5}, TypeError, "max_steps must be an int"),
    ],
)
def test_bad_arguments_are_rejected(kwargs: dict, error: type, match: str) -> None:
    with pytest.raises(error, match=match):
        ScriptRecorder(**kwargs)
