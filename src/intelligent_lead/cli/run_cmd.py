"""``ilead run``: the thesis's chapter-5 experiments in simulation.

``ilead run EXPERIMENT [--out DIR] [--seed N] [--scenario FILE] [--ablation NAME]`` runs one
experiment (or ``all``) into DIR (default ``runs/<experiment>-<timestamp>``): the MCAP log,
``metrics.json``, ``report.md`` and the figures. A progress bar shows simulated time; a
table closes the run. Exit status: 0, or 1 when a run had a robot or user collision (its
own safety check), 2 on bad input. Missed distance or waypoint targets are reported in the
table and the report, not in the exit status.
"""

from __future__ import annotations

import time
from pathlib import Path

import typer

__all__ = ["register"]


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


def run(
    experiment: str = typer.Argument(
        ...,
        help="sensor-outputs | obstacle-avoidance | joystick | collaboration | guide-dog | all",
    ),
    out: Path | None = typer.Option(
        None, "--out", help="Output directory (default runs/<experiment>-<timestamp>)."
    ),
    seed: int = typer.Option(0, "--seed", help="Master seed of the simulation."),
    scenario: Path | None = typer.Option(
        None, "--scenario", help="Scenario TOML replacing the experiment's shipped one."
    ),
    ablation: str | None = typer.Option(
        None,
        "--ablation",
        help="roughness | dropout | manipulability | camera-mount (instead of the run).",
    ),
    max_duration: float | None = typer.Option(
        None, "--max-duration", help="Cap on each run's simulated time, s (smoke runs)."
    ),
    no_log: bool = typer.Option(False, "--no-log", help="Do not write the MCAP logs."),
    foxglove: int | None = typer.Option(
        None, "--foxglove", help="Serve the runs' topics to Foxglove on this WebSocket port."
    ),
) -> None:
    """Run a chapter-5 experiment of the thesis in simulation and write its report."""
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn
    from rich.table import Table

    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.experiments.registry import EXPERIMENTS, run_experiment
    from intelligent_lead.experiments.result import exit_code

    if experiment not in EXPERIMENTS:
        raise _fail(f"unknown experiment {experiment!r}; one of {', '.join(EXPERIMENTS)}")
    if scenario is not None and not scenario.is_file():
        from intelligent_lead.cli.validate import describe_missing_input

        raise _fail(f"scenario file {describe_missing_input(scenario)}")
    if max_duration is not None and not max_duration > 0:
        raise _fail("--max-duration must be positive")
    name = experiment if ablation is None else f"{experiment}-{ablation}"
    out_dir = out or Path("runs") / f"{name}-{time.strftime('%Y%m%d-%H%M%S')}"
    console = Console(stderr=True)
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed:6.1f}/{task.total:.0f} s simulated"),
        TimeElapsedColumn(),
        console=console,
        transient=False,
    ) as bar:
        tasks: dict[str, int] = {}

        def progress(t: float, total: float, label: str) -> None:
            key = label or experiment
            if key not in tasks:
                tasks[key] = bar.add_task(key, total=total)
            bar.update(tasks[key], completed=t)  # type: ignore[arg-type]

        bridge = None
        try:
            if foxglove is not None:
                from intelligent_lead.io.foxglove import FoxgloveBridge

                bridge = FoxgloveBridge(port=foxglove)
                console.print(f"foxglove: ws://localhost:{bridge.port}")
            result = run_experiment(
                experiment,
                out_dir,
                seed=seed,
                scenario_override=scenario,
                ablation=ablation,
                progress=progress,
                max_duration=max_duration,
                write_log=not no_log,
                tap=None if bridge is None else bridge.publish,
            )
        except IntelligentLeadError as exc:
            raise _fail(str(exc)) from None
        finally:
            if bridge is not None:
                bridge.close()
    table = Table(title=f"ilead run {name}")
    table.add_column("")
    table.add_column("")
    for key, value in result.summary:
        table.add_row(key, value)
    robot, user = result.collisions
    table.add_row("collisions robot / user (all runs)", f"{robot} / {user}")
    table.add_row("wall time", f"{result.wall_time:.1f} s")
    console.print(table)
    typer.echo(f"report: {result.out_dir / 'report.md'}")
    code = exit_code(result)
    if code:
        console.print("[red]safety check failed: a collision occurred[/red]")
    raise typer.Exit(code=code)


def register(app: typer.Typer) -> None:
    """Add ``run`` to the ``ilead`` app."""
    app.command("run")(run)
