"""``ilead lead``: the Intelligent Lead's outputs O_D, O_S, O_T from a CSV log (thesis §4.1).

Wrist form: ``t``, ``head_*``, ``left_shoulder_*``, ``right_shoulder_*``, ``torso_*``,
``wrist_*`` (``_x _y _z``, m, lead_base, z up; a missing joint is an empty cell). Sensor
form: the skeleton groups plus ``enc_1..enc_8`` and ``gyr_* acc_*`` (and optional
``attached``, ``trim``), run through the full fusion, configured as the robot runs it
(``runtime.system.default_lead_config``). Output columns exactly
``t user_distance speed_command turn_command gate theta_v theta_h theta_e shoulder_wrist
reason``. Bad rows are reported on stderr with their line number. See docs/lead.md.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import typer

from intelligent_lead.lead.outputs import DEFAULT_FOREARM, DEFAULT_UPPER_ARM

__all__ = ["register"]


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


def lead(
    input_csv: Path | None = typer.Argument(
        None, help="Lead CSV (wrist form or sensor form); not needed with --demo."
    ),
    output: Path | None = typer.Option(None, "-o", "--output", help="Output CSV."),
    upper_arm: float = typer.Option(
        DEFAULT_UPPER_ARM, "--upper-arm", help="Upper-arm length L_UA, m."
    ),
    forearm: float = typer.Option(DEFAULT_FOREARM, "--forearm", help="Forearm length L_LA, m."),
    left_handed: bool = typer.Option(False, "--left-handed", help="The left hand holds the lead."),
    rate: float = typer.Option(30.0, "--rate", help="Output rate of the sensor form, Hz."),
    demo: Path | None = typer.Option(
        None, "--demo", help="Write the experiment-5.1 gesture script to this CSV and use it."
    ),
) -> None:
    """Compute user distance, speed and turn commands and the gate for every row."""
    from intelligent_lead.cli.validate import describe_missing_input
    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.lead.gestures import experiment_5_1_trajectory, write_gesture_csv
    from intelligent_lead.lead.offline import process_csv, write_output_csv
    from intelligent_lead.lead.outputs import ArmLengths, Handedness
    from intelligent_lead.runtime.system import default_lead_config

    if output is None:
        raise _fail("an output file is required (-o OUT.csv)")
    hand = Handedness.LEFT if left_handed else Handedness.RIGHT
    try:
        arms = ArmLengths(upper_arm, forearm)
        # the sensor form runs the lead pipeline as the robot runs it (ilead run, replay, live)
        robot = default_lead_config()
        config = dataclasses.replace(
            robot, arms=arms, output=dataclasses.replace(robot.output, handedness=hand)
        )
        if demo is not None and input_csv is not None:
            raise _fail(
                f"give an input CSV or --demo, not both (--demo writes {demo}, it would "
                "replace the input when they are one file)"
            )
        if demo is not None:
            write_gesture_csv(demo, experiment_5_1_trajectory(arms=arms, handedness=hand))
            input_csv = demo
        if input_csv is None:
            raise _fail("give an input CSV (or --demo GESTURES.csv)")
        if not input_csv.is_file():
            raise _fail(describe_missing_input(input_csv))
        result = process_csv(input_csv, config, rate)
        write_output_csv(output, result.rows)
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None
    except OSError as exc:
        raise _fail(f"cannot write {output}: {exc}") from None
    for err in result.errors:
        typer.echo(f"{input_csv}:{err.line}: {err.message}", err=True)
    typer.echo(
        f"{result.form.value} form: {result.rows_read} rows read, {len(result.rows)} outputs, "
        f"{len(result.errors)} bad rows → {output}",
        err=True,
    )


def register(app: typer.Typer) -> None:
    """Add ``lead`` to the ``ilead`` app."""
    app.command("lead")(lead)
