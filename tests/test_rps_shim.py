"""Unmodified rps scripts run through ``robotarium-sim script``."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from robotarium_experiments.cli import main
from robotarium_sim.rps_shim import rps_aliases, run_script

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "swap_with_barriers.py"

TINY_SCRIPT = """
import numpy as np
import rps.robotarium as robotarium
from rps.utilities.misc import generate_initial_conditions
import rps.utilities.transformations as transformations

N = 3
r = robotarium.Robotarium(number_of_robots=N, show_figure=True,
                          initial_conditions=generate_initial_conditions(N, rng=1))
print("backend", r.backend_name, "real_time", r.sim_in_real_time)
for _ in range(20):
    x = r.get_poses()
    r.set_velocities(np.arange(N), np.tile([[0.05], [0.0]], (1, N)))
    r.step()
r.call_at_scripts_end()
"""


def test_aliases_exist_only_inside_the_block() -> None:
    with rps_aliases():
        import rps.utilities.barrier_certificates as barriers  # type: ignore[import-not-found]

        from robotarium_sim.utilities import barrier_certificates

        assert barriers is barrier_certificates
    assert "rps" not in sys.modules
    assert not any(name.startswith("rps.") for name in sys.modules)


def test_tiny_script_runs_with_overrides(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = tmp_path / "tiny.py"
    script.write_text(TINY_SCRIPT)
    run_script(script, backend="kinematic", sim_in_real_time=False)
    out = capsys.readouterr().out
    assert "backend kinematic real_time False" in out
    assert "approximately 1 real seconds" in out  # ceil(20 * 0.033)
    assert "No errors in your simulation!" in out


def test_missing_script_exits_with_code_2(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["script", "no/such/script.py"]) == 2
    assert "script not found: no/such/script.py" in capsys.readouterr().err


def test_example_script_through_the_console_command() -> None:
    """The README's example, on the default PyBullet backend, in a fresh process."""
    result = subprocess.run(
        [sys.executable, "-m", "robotarium_experiments.cli", "script", str(EXAMPLE), "--fast"],
        capture_output=True,
        text=True,
        timeout=300,
        check=False,
    )
    assert result.returncode == 0, result.stderr
    assert "##### DEBUG OUTPUT #####" in result.stdout
    assert "No errors in your simulation!" in result.stdout


def test_script_arguments_after_the_separator_reach_the_script(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    script = tmp_path / "argv.py"
    script.write_text("import sys\nprint('argv', sys.argv[1:])\n")
    assert main(["script", str(script), "--fast", "--", "-x", "1"]) == 0
    assert "argv ['-x', '1']" in capsys.readouterr().out


def test_each_tree_has_its_robotarium_abc() -> None:
    with rps_aliases("classic"):
        import rps.robotarium as robotarium  # type: ignore[import-not-found]
        from rps.robotarium_abc import RobotariumABC  # type: ignore[import-not-found]

        assert issubclass(robotarium.Robotarium, RobotariumABC)
    with rps_aliases("v2"):
        import rps.robotarium as robotarium  # type: ignore[import-not-found]
        from rps.robotarium_abc import ARobotarium  # type: ignore[import-not-found]
        from rps.utilities.graph import cycleGL  # type: ignore[import-not-found]

        assert issubclass(robotarium.Robotarium, ARobotarium)
        assert cycleGL(3)[0].tolist() == [2.0, -1.0, -1.0]
    assert "rps" not in sys.modules


def test_draw_idle_renders_nothing_off_screen_inside_a_script_run(tmp_path: Path) -> None:
    import matplotlib
    from matplotlib.backend_bases import FigureCanvasBase

    assert not matplotlib.get_backend().lower().startswith(("qt", "tk", "gtk", "wx", "macosx"))
    script = tmp_path / "redraws.py"
    script.write_text(
        "import json, sys\n"
        "import matplotlib.pyplot as plt\n"
        "import rps.robotarium as robotarium\n"
        "fig, ax = plt.subplots()\n"
        "draws = []\n"
        "fig.canvas.mpl_connect('draw_event', lambda event: draws.append(1))\n"
        "line, = ax.plot([0, 1], [0, 1])\n"
        "for k in range(50):\n"
        "    line.set_data([0, k], [0, k])\n"
        "    fig.canvas.draw_idle()\n"
        "idle = len(draws)\n"
        "fig.savefig(sys.argv[1])\n"
        "fig.canvas.draw()\n"
        "json.dump([idle, len(draws)], open(sys.argv[2], 'w'))\n"
    )
    before = FigureCanvasBase.draw_idle
    run_script(script, [str(tmp_path / "out.png"), str(tmp_path / "draws.json")])
    import json

    idle, total = json.loads((tmp_path / "draws.json").read_text())
    assert (idle, total) == (0, 2)  # 50 requests, no render; savefig and draw() render
    assert (tmp_path / "out.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert FigureCanvasBase.draw_idle is before  # restored after the run
