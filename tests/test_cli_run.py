"""`robotarium-sim run` and `validate` through `main()` in-process: small variants of every
bundled scenario, bad files, the run directory, figures, video, Ctrl-C, and the paper run."""

from __future__ import annotations

import json
import re
import struct
from pathlib import Path

import numpy as np
import pytest

from robotarium_experiments import runner
from robotarium_experiments.cli import main
from robotarium_experiments.results import check_results

REPO = Path(__file__).resolve().parents[1]
SCENARIOS = REPO / "scenarios"

#: A small variant of any scenario: coarse grid, few steps, few targets, no figures.
SMALL = [
    "--set",
    "partition.resolution=[50, 80]",
    "--set",
    "stop.max_steps=40",
    "--set",
    "targets.counts=[300]",
    "--set",
    "outputs.figures=false",
    "--quiet",
]
#: SMALL with figures on.
SMALL_WITH_FIGURES = SMALL[:6] + SMALL[8:]
#: Per scenario: the backend for its small variant and any further overrides.
VARIANTS = {
    "paper": ["--set", "backend.kind=kinematic"],
    "paper_printed_sigma": ["--set", "backend.kind=kinematic"],
    "two_robots": ["--set", "backend.kind=kinematic"],
    "uniform": ["--set", "backend.kind=kinematic"],
    "fifty_robots": ["--set", "backend.kind=kinematic", "--set", "robots.count=12"],
}


def load_results(directory: Path) -> dict:
    data = json.loads((directory / "results.json").read_text())
    assert check_results(data) == []
    return data


def png_size(path: Path) -> tuple[int, int]:
    """(width, height) from a PNG's IHDR; fails unless the file is a PNG."""
    head = path.read_bytes()[:24]
    assert head[:8] == b"\x89PNG\r\n\x1a\n" and head[12:16] == b"IHDR", path
    return struct.unpack(">II", head[16:24])


@pytest.mark.parametrize("name", sorted(VARIANTS))
def test_small_variant_of_each_bundled_scenario_runs(
    name: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "run"
    code = main(
        ["run", str(SCENARIOS / f"{name}.yaml"), "--out", str(out), *SMALL, *VARIANTS[name]]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    assert captured.out.strip() == str(out)
    data = load_results(out)
    assert data["scenario"] == name and data["status"] == "complete"
    # --quiet leaves only the warnings: one per controller stopped at max_steps, the same in
    # results.json.
    unconverged = [n for n, e in data["policies"].items() if not e["converged"]]
    lines = captured.err.splitlines()
    assert [line.split()[1] for line in lines] == unconverged
    assert all(line.startswith("warning: ") for line in lines)
    assert [f"warning: {w}" for w in data["warnings"] if "did not converge" in w] == lines
    tables = (out / "tables.md").read_text()
    assert all(f"- {w}" in tables.split("## ")[0] for w in data["warnings"])  # at the top
    assert list(data["policies"]) == ["lloyd", "temporal", "power"]
    for entry in data["policies"].values():
        assert entry["steps"] <= 40
        assert entry["safety"]["boundary_violations"] == 0
        if data["backend"] != "ideal":  # the ideal model has no bodies and no barrier
            assert entry["safety"]["collisions"] == 0
    # The resolved scenario validates as it is; the overrides are recorded.
    assert main(["validate", str(out / "scenario.yaml")]) == 0
    prov = json.loads((out / "provenance.json").read_text())
    assert "stop.max_steps=40" in prov["overrides"] and prov["status"] == "complete"
    assert set(prov["phases_s"]) >= {"policy:lloyd", "policy:temporal", "policy:power", "targets"}
    assert prov["packages"]["numpy"] == np.__version__


def test_paper_variant_with_figures(tmp_path: Path) -> None:
    from robotarium_experiments.figures import FIGURE_SIZE

    out = tmp_path / "run"
    args = SMALL_WITH_FIGURES
    code = main(
        [
            "run",
            str(SCENARIOS / "paper.yaml"),
            "--out",
            str(out),
            *args,
            "--set",
            "backend.kind=kinematic",
        ]
    )
    assert code == 0
    data = load_results(out)
    assert data["figures"] == [
        "figures/fig1_voronoi.png",
        "figures/fig2_mw.png",
        "figures/fig3_two_robots.png",
        "figures/fig4_lemma2.png",
        "figures/fig5_formations.png",
        "figures/trajectories.png",
        "figures/costs.png",
        "figures/fig6_target_sets.png",
        "figures/table2.png",
        "figures/time_distributions.png",
    ]
    for rel in data["figures"]:
        assert png_size(out / rel) == FIGURE_SIZE, rel
    assert data["notes"] == []


def test_paper_short_run_on_pybullet_is_safe(tmp_path: Path) -> None:
    """A shortened paper run on the PyBullet testbed: no collision, no boundary violation."""
    pytest.importorskip("pybullet")
    out = tmp_path / "run"
    code = main(
        [
            "run",
            str(SCENARIOS / "paper.yaml"),
            "--out",
            str(out),
            "--quiet",
            "--set",
            "partition.resolution=[100, 160]",
            "--set",
            "stop.max_steps=300",
            "--set",
            "targets.counts=[1000]",
            "--set",
            "outputs.figures=false",
        ]
    )
    assert code == 0
    data = load_results(out)
    for name, entry in data["policies"].items():
        safety = entry["safety"]
        assert safety["checked_by"] == "testbed", name
        assert safety["steps"] == entry["steps"] == 300
        assert safety["collisions"] == 0 and safety["boundary_violations"] == 0, name
        assert safety["barrier_failures"] == 0 and safety["body_contacts"] == 0, name
        assert entry["final_cost"] < 0.6 * entry["initial_cost"]


BAD = {
    "unknown key": ("robots:\n  cont: 3\n", "robots.cont: unknown field (did you mean 'count'?)"),
    "wrong type": ("stop:\n  max_steps: many\n", "stop.max_steps: must be an integer, got 'many'"),
    "negative count": ("robots:\n  count: -2\n", "robots.count: must be >= 1, got -2"),
    "negative speed": (
        "robots:\n  speeds: [0.1, 0.1, 0.1, -0.2]\n",
        "robots.speeds[3]: must be > 0, got -0.2",
    ),
    "nan": ("robots:\n  top_speed: .nan\n", "robots.top_speed: must be a finite number, got nan"),
    "duplicate key": (
        "stop:\n  tolerance: 0.01\n  tolerance: 0.02\n",
        "stop.tolerance: duplicate key at line 3 (first at line 2)",
    ),
    "syntax": ("robots: {count: 3\n", "YAML syntax error at line 2"),
}


@pytest.mark.parametrize("command", ["run", "validate"])
@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_file_exit_2_message_and_no_run_directory(
    case: str, command: str, tmp_path: Path, monkeypatch, capsys
) -> None:
    text, message = BAD[case]
    (tmp_path / "bad.yaml").write_text(text)
    monkeypatch.chdir(tmp_path)
    assert main([command, "bad.yaml"]) == 2
    err = capsys.readouterr().err
    assert any(line.startswith(f"robotarium-sim: bad.yaml: {message}") for line in err.splitlines())
    assert "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.yaml"]  # no runs/


def test_missing_file_and_bad_overrides(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    assert main(["run", "nope.yaml"]) == 2
    assert capsys.readouterr().err == "robotarium-sim: nope.yaml: scenario file not found\n"
    paper = str(SCENARIOS / "paper.yaml")
    assert main(["run", paper, "--set", "robots.cont=3", "--set", "stop.max_steps=-1"]) == 2
    assert capsys.readouterr().err.splitlines() == [
        f"robotarium-sim: {paper}: --set robots.cont: robots has no field 'cont' (did you mean "
        "'count'?)"
    ]
    assert main(["run", paper, "--set", "stop.max_steps=-1"]) == 2
    assert "stop.max_steps: must be >= 1, got -1" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


def test_out_must_be_new_or_empty(tmp_path: Path, capsys) -> None:
    full = tmp_path / "full"
    full.mkdir()
    (full / "results.json").write_text("{}")
    paper = str(SCENARIOS / "paper.yaml")
    assert main(["run", paper, "--out", str(full)]) == 2
    assert "exists and is not empty" in capsys.readouterr().err
    assert [p.name for p in full.iterdir()] == ["results.json"]


def test_default_run_directory_and_progress(tmp_path: Path, monkeypatch, capsys) -> None:
    monkeypatch.chdir(tmp_path)
    args = [a for a in SMALL if a != "--quiet"]
    code = main(
        [
            "run",
            str(SCENARIOS / "two_robots.yaml"),
            *args,
            "--set",
            "backend.kind=ideal",
            "--set",
            "policies.names=[temporal]",
        ]
    )
    assert code == 0
    (run_dir,) = (tmp_path / "runs").iterdir()
    assert run_dir.name.startswith("two_robots-") and len(run_dir.name) == len("two_robots-") + 15
    captured = capsys.readouterr()
    assert captured.out.strip() == str(Path("runs") / run_dir.name)
    assert "temporal: stopped at max_steps after 40 steps" in captured.err
    assert "targets: 3 x 100 + 300 drawn and scored" in captured.err


def test_validate_prints_a_summary_and_the_resolved_file(capsys) -> None:
    assert main(["validate", str(SCENARIOS / "paper.yaml")]) == 0
    out = capsys.readouterr().out
    assert "ok (paper: 10 robots, speeds 0.05-0.15 m/s; lloyd, temporal, power on pybullet" in out
    assert main(["validate", str(SCENARIOS / "paper.yaml"), "--set", "seed=7", "--print"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("name: paper\n") and "\nseed: 7\n" in out
    args = ["validate", str(SCENARIOS / "paper_response.yaml"), "--set", "response.rate=0.25"]
    assert main(args) == 0
    out = capsys.readouterr().out
    assert "; response on pybullet: 200 single events + 100 at 0.25/s, owner rule; " in out
    assert re.search(
        r"; estimate: at most [0-9.]+ MB of memory, up to \d+ s of coverage runs\)", out
    )


def test_ctrl_c_exits_130_and_keeps_finished(tmp_path: Path, monkeypatch, capsys) -> None:
    real = runner.run_policy

    def interrupt_temporal(plan, policy, observer=None):
        if policy.name == "temporal":
            raise KeyboardInterrupt
        return real(plan, policy, observer)

    monkeypatch.setattr(runner, "run_policy", interrupt_temporal)
    out = tmp_path / "run"
    code = main(
        [
            "run",
            str(SCENARIOS / "paper.yaml"),
            "--out",
            str(out),
            *SMALL,
            "--set",
            "backend.kind=ideal",
        ]
    )
    assert code == 130
    assert "interrupted; what finished is in" in capsys.readouterr().err
    data = load_results(out)
    assert data["status"] == "interrupted" and list(data["policies"]) == ["lloyd"]


def test_broken_figure_exit_1_and_the_rest_is_kept(tmp_path: Path, monkeypatch) -> None:
    import robotarium_experiments.figures as figures

    def broken(*args, **kwargs):
        raise RuntimeError("renderer bug")

    monkeypatch.setattr(figures, "figure_costs", broken)
    out = tmp_path / "run"
    args = SMALL_WITH_FIGURES
    code = main(
        [
            "run",
            str(SCENARIOS / "two_robots.yaml"),
            "--out",
            str(out),
            *args,
            "--set",
            "backend.kind=ideal",
        ]
    )
    assert code == 1
    data = load_results(out)
    assert "figures/costs.png failed: RuntimeError: renderer bug" in data["notes"]
    assert len(data["figures"]) == 9 and not (out / "figures" / "costs.png").exists()
    assert [p.name for p in (out / "figures").iterdir() if p.name.startswith(".")] == []


def test_short_video_run_gives_mp4s_with_the_expected_frames(tmp_path: Path) -> None:
    imageio_ffmpeg = pytest.importorskip("imageio_ffmpeg")
    out = tmp_path / "run"
    extra = [
        "stop.max_steps=20",
        "outputs.video_every=5",
        "backend.kind=kinematic",
        "outputs.camera_renderer=tiny",
    ]
    sets = [a for x in extra for a in ("--set", x)]
    code = main(
        ["run", str(SCENARIOS / "two_robots.yaml"), "--out", str(out), "--video", *SMALL, *sets]
    )
    assert code == 0
    data = load_results(out)
    frames = len(range(0, 21, 5))
    assert [v["file"] for v in data["videos"]] == [
        "video_topdown_temporal.mp4",
        "video_camera_temporal.mp4",
        "video_compare.mp4",
    ]
    for video in data["videos"]:
        path = out / video["file"]
        assert path.read_bytes()[4:8] == b"ftyp"
        assert video["frames"] == frames
        assert imageio_ffmpeg.count_frames_and_secs(str(path))[0] == frames
    assert [v["renderer"] for v in data["videos"]] == ["agg", "tiny", "agg"]
    assert data["videos"][2]["policies"] == ["lloyd", "temporal", "power"]
    assert data["videos"][2]["policy"] is None
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["rendering"]["video_camera_temporal.mp4"] == {"renderer": "tiny", "gl": None}


@pytest.mark.slow
def test_full_paper_run(tmp_path: Path) -> None:
    """The benchmark run: scenarios/paper.yaml as bundled (PyBullet, 400 x 640, 100,000
    targets, figures). Measured on this 2-core machine: about 45 s."""
    out = tmp_path / "paper"
    assert main(["run", str(SCENARIOS / "paper.yaml"), "--out", str(out), "--quiet"]) == 0
    data = load_results(out)
    assert data["warnings"] == []
    for name, entry in data["policies"].items():
        assert entry["converged"], name
        assert entry["safety"]["collisions"] == 0, name
        assert entry["safety"]["boundary_violations"] == 0, name
        assert entry["safety"]["barrier_failures"] == 0, name
    means = {n: e["targets"]["100000"]["owner"]["mean"] for n, e in data["policies"].items()}
    assert means["temporal"] < min(means["lloyd"], means["power"])
    assert len(data["figures"]) == 10
    prov = json.loads((out / "provenance.json").read_text())
    assert set(prov["phases_s"]) >= {"policy:lloyd", "targets", "figures"}


def test_sigint_in_a_real_process_exits_130_and_keeps_the_finished_policy(tmp_path: Path) -> None:
    """Ctrl-C as the terminal sends it: SIGINT to the process while its second policy runs."""
    import signal
    import subprocess
    import sys

    out = tmp_path / "run"
    sets = [
        "backend.kind=kinematic",
        "partition.resolution=[100, 160]",
        # Long enough (several seconds a policy) that the signal lands while temporal runs,
        # even when this test reads the child's progress late on a busy machine.
        "stop.max_steps=1500",
        "stop.tolerance=1e-6",
        "policies.names=[lloyd, temporal]",
        "outputs.figures=false",
    ]
    cmd = [
        sys.executable,
        "-m",
        "robotarium_experiments.cli",
        "run",
        str(SCENARIOS / "paper.yaml"),
        "--out",
        str(out),
    ]
    cmd += [a for x in sets for a in ("--set", x)]
    proc = subprocess.Popen(cmd, stderr=subprocess.PIPE, stdout=subprocess.DEVNULL, text=True)
    assert proc.stderr is not None
    lines = []
    for line in proc.stderr:
        lines.append(line)
        if line.startswith("lloyd: stopped at max_steps"):
            proc.send_signal(signal.SIGINT)
            break
    rest = proc.stderr.read()
    assert proc.wait(timeout=60) == 130, "".join(lines) + rest
    assert "Traceback" not in rest and "interrupted during policies" in rest
    data = load_results(out)
    assert data["status"] == "interrupted" and list(data["policies"]) == ["lloyd"]
    assert data["policies"]["lloyd"]["steps"] == 1500
    assert set(data["policies"]["lloyd"]["targets"]) == {"1000", "10000", "100000"}


def test_resolved_scenario_repeats_the_run(tmp_path: Path) -> None:
    first, second = tmp_path / "first", tmp_path / "second"
    args = [*SMALL, "--set", "backend.kind=kinematic", "--set", "robots.count=4"]
    assert main(["run", str(SCENARIOS / "uniform.yaml"), "--out", str(first), *args]) == 0
    assert main(["run", str(first / "scenario.yaml"), "--out", str(second), "--quiet"]) == 0
    a, b = load_results(first), load_results(second)
    assert (first / "scenario.yaml").read_text() == (second / "scenario.yaml").read_text()
    for name in a["policies"]:
        assert a["policies"][name]["final_poses"] == b["policies"][name]["final_poses"]
        assert a["policies"][name]["targets"] == b["policies"][name]["targets"]


def test_an_unwritable_out_is_exit_2_naming_it(tmp_path: Path, monkeypatch, capsys) -> None:
    import robotarium_experiments.runner as runner

    def read_only(path, text):
        raise PermissionError(13, "Read-only file system", str(path))

    monkeypatch.setattr(runner, "atomic_write_text", read_only)
    out = tmp_path / "ro"
    assert main(["run", str(SCENARIOS / "two_robots.yaml"), "--out", str(out), *SMALL]) == 2
    err = capsys.readouterr().err
    assert f"--out {out}: cannot write the run directory: PermissionError" in err
    assert "error.txt" not in err


@pytest.mark.parametrize("delay", [0.3, 0.8, 1.5])
def test_ctrl_c_at_any_moment_is_exit_130_without_a_traceback(delay: float) -> None:
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import sys; from robotarium_experiments.entry import main; "
        f"sys.argv = ['robotarium-sim', 'validate', {str(SCENARIOS / 'paper.yaml')!r}]; "
        "sys.exit(main())"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    time.sleep(delay)
    proc.send_signal(signal.SIGINT)
    out, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # it finished first: nothing to interrupt
        assert b": ok (" in out
        return
    assert proc.returncode == 130, err
    assert b"Traceback" not in err and err.strip().endswith(b"interrupted")
