"""The ``ilead`` command: a thin layer; each subcommand lives in its own module.

Heavy imports happen inside the command functions so that ``ilead --help`` starts fast.
"""

from __future__ import annotations

import typer

from intelligent_lead import __version__
from intelligent_lead.cli.guard import GuardedGroup, guard_app

app = typer.Typer(
    name="ilead",
    help="The Intelligent Lead guide-robot toolkit: estimation, lead outputs, VFH+ control, "
    "simulation and the thesis's experiments.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    cls=GuardedGroup,
)


def _version(value: bool) -> None:
    if value:
        typer.echo(f"intelligent-lead {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: bool = typer.Option(
        False, "--version", callback=_version, is_eager=True, help="Print the version and exit."
    ),
) -> None:
    """The Intelligent Lead guide-robot toolkit."""


def _register() -> None:
    # Each module adds its commands to ``app`` (register(app)); keep this list sorted.
    # --- command modules (one line each) ---
    from intelligent_lead.cli import ahrs_cmd

    ahrs_cmd.register(app)
    from intelligent_lead.cli import gps_ins_cmd

    gps_ins_cmd.register(app)
    from intelligent_lead.cli import kinematics_cmd

    kinematics_cmd.register(app)
    from intelligent_lead.cli import lead_cmd

    lead_cmd.register(app)
    from intelligent_lead.cli import live_cmd

    live_cmd.register(app)
    from intelligent_lead.cli import log_cmd

    log_cmd.register(app)
    from intelligent_lead.cli import monitor_cmd

    monitor_cmd.register(app)
    from intelligent_lead.cli import navigate_cmd

    navigate_cmd.register(app)
    from intelligent_lead.cli import replay_cmd

    replay_cmd.register(app)
    from intelligent_lead.cli import run_cmd

    run_cmd.register(app)
    from intelligent_lead.cli import sweep_cmd

    sweep_cmd.register(app)
    # --- end of command modules ---


_register()
guard_app(app)  # every command: options range-checked, bad input → "error: …", exit 2


def main() -> None:
    """Entry point of the ``ilead`` console script."""
    app()
