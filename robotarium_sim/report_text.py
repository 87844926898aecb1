"""The end-of-run report in the words of each Robotarium release.

The testbed's verdict on a script is what its simulator prints at the end
(``call_at_scripts_end()`` in the classic API, ``debug()`` in V2), so each release's report
is printed with that release's words and figures: the classic simulator (5f4b290) prints
(robot, step) and (pair, step) totals, v1.0.0 (8f00bdc) the worst robot's figures, V2.0.0
(b23069e) steps with a robot outside and (pair, step) collisions, with hard errors apart from
actuator warnings. Our two physics-level counts, which no release has, follow as extra lines.

Each function returns the text that the release writes with its ``print`` calls (lines
joined by newlines, without the final one), so ``print(text)`` reproduces it byte for byte.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from robotarium_sim.constants import TIME_STEP

if TYPE_CHECKING:
    from robotarium_sim.safety import SafetyReport

#: The releases whose wording this module knows, by the name ``robotarium-sim script
#: --release`` takes.
RELEASES = ("classic", "v1", "v2")

_CLASSIC_HEADER = "##### DEBUG OUTPUT #####"
_CLASSIC_NO_ERRORS = "No errors in your simulation! Acceptance of your experiment is likely!"
_CLASSIC_BOUNDARY = "iteration(s) robots were outside the boundaries."
_CLASSIC_COLLISION = "iteration(s) where robots collided."
_ACTUATOR_WORDS = {
    "classic": "iteration(s) where the actuator limits were exceeded.",
    "v1": "iteration(s) where the actuator limits of at least one robot were exceeded and "
    "thresholded to their maximum rotational velocity.",
}


def emulator_lines(report: SafetyReport) -> list[str]:
    """Our counts beyond every release's checks, one line each, only those that occurred."""
    findings = [
        (
            report.starting_violations,
            "starting violation(s): robots placed overlapping, at the same point or outside "
            "the arena",
        ),
        (report.body_contacts, "robot-pair contact(s) between bodies in the physics engine"),
        (report.barrier_failures, "barrier certificate failure(s); robots braked"),
    ]
    return [f"\t Simulation had {n} {what}." for n, what in findings if n]


def classic_report(report: SafetyReport, release: str = "v1", time_step: float = TIME_STEP) -> str:
    """``call_at_scripts_end()``'s text for the classic API.

    Parameters
    ----------
    report : SafetyReport
    release : {"classic", "v1"}
        ``"classic"`` (5f4b290): totals of (robot, step) boundary events and (pair, step)
        events with centres at most one robot diameter apart. ``"v1"`` (8f00bdc): the most
        boundary steps and the most collision events of any one robot, by the offset check.
    time_step : float
        Seconds per step for the real-time estimate.

    Raises
    ------
    ValueError
        If ``release`` is not ``"classic"`` or ``"v1"``.
    """
    if release not in _ACTUATOR_WORDS:
        raise ValueError(f"release must be 'classic' or 'v1', got {release!r}")
    seconds = math.ceil(report.steps * time_step)
    lines = [
        _CLASSIC_HEADER,
        f"Your simulation will take approximately {seconds} real seconds when deployed on "
        "the Robotarium. \n",
    ]
    if release == "classic":
        boundary, collision = report.boundary_violations, report.diameter_collisions
    else:
        boundary, collision = report.worst_robot_boundary_steps, report.worst_robot_collision_events
    if boundary:
        lines.append(f"\t Simulation had {boundary} {_CLASSIC_BOUNDARY}\n")
    if collision:
        lines.append(f"\t Simulation had {collision} {_CLASSIC_COLLISION}\n")
    if report.actuator_violations:
        lines.append(f"\t Simulation had {report.actuator_violations} {_ACTUATOR_WORDS[release]}")
    if not (boundary or collision or report.actuator_violations):
        lines.append(_CLASSIC_NO_ERRORS)
    return "\n".join(lines + emulator_lines(report))


def v2_report(report: SafetyReport, time_step: float = TIME_STEP) -> str:
    """``debug()``'s text for V2.0.0.

    Robots too close count (pair, step) events, robots outside count steps, both hard errors;
    steps over the actuator limit are a warning, printed only when there is no hard error. The
    elapsed time counts every step, the initialization phase's too.
    """
    steps = report.steps
    too_close, outside = report.collisions, report.boundary_steps
    actuator = report.actuator_violations
    lines = [
        f"Your simulation took approximately {steps * time_step:.2f} real seconds to execute.\n"
    ]
    if not (too_close or outside):
        if not actuator:
            lines.append(
                "No errors or warnings in your simulation!  "
                "Your script will run on the Robotarium!\n"
            )
        else:
            share = 100 * actuator / max(steps, 1)
            lines += [
                "No hard errors detected, your script will run on the Robotarium!\n",
                f"WARNING: {actuator} out of {steps} (~{share:.0f}%) timesteps had velocity "
                "command(s) exceed actuator limits.\n"
                "         A large percentage of exceeded actuator commands will cause noticeable\n"
                "         differences between this simulation and the physical Robotarium.",
            ]
    else:
        lines += ["Errors detected, your script will NOT run on the Robotarium!\n", "Errors:"]
        if too_close:
            lines.append(
                f"\t Simulation had {too_close} time steps where robots were too close "
                "(potential collision)."
            )
        if outside:
            lines.append(
                f"\t Simulation had {outside} time steps where robots were outside boundaries."
            )
        lines.append(
            "\nPlease fix the noted errors in your simulation; otherwise, your experiment will "
            "be rejected."
        )
    return "\n".join(lines + emulator_lines(report))
