"""``ilead replay LOG``: run the lead pipeline and controller again on a recorded log.

The recorded inputs go through a fresh :class:`GuideRobotSystem` with the configuration
stored in the log (or given by ``--scenario``/``--mode`` for a user's bag), at the
recorded control ticks. ``OUT`` (default: ``LOG_replay`` beside the log) receives a bag
with the recorded and the replayed outputs (``/replay/...``) side by side and
``outputs.csv``; the largest difference per output is printed. See docs/logs.md.
"""

from __future__ import annotations

from pathlib import Path

import typer

__all__ = ["register"]


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


def _parse_remap(values: list[str]) -> dict[str, str]:
    remap: dict[str, str] = {}
    for value in values:
        src, sep, dst = value.partition("=")
        src, dst = src.strip(), dst.strip()
        if not sep or not src.startswith("/") or not dst.startswith("/"):
            raise _fail(f"--remap expects /their/topic=/our/topic, got {value!r}")
        remap[src] = dst
    return remap


def _check_remap(log: Path, topics: dict[str, str]) -> None:
    """Refuse a --remap whose source is not in the log or whose target no input uses."""
    from intelligent_lead.errors import InvalidInputError
    from intelligent_lead.io.bag import LogReader
    from intelligent_lead.runtime.replay import INPUT_TOPICS, OUTPUT_TOPICS

    known = set(INPUT_TOPICS) | set(OUTPUT_TOPICS)
    for src, dst in topics.items():
        if dst not in known:
            raise InvalidInputError(
                f"--remap {src}={dst}: the pipeline reads no topic {dst} "
                f"(inputs: {', '.join(sorted(INPUT_TOPICS))})"
            )
    present = {s.topic for s in LogReader(log).info().topics}
    missing = [src for src in topics if src not in present]
    if missing:
        raise InvalidInputError(
            f"--remap: {log} has no topic {', '.join(missing)} "
            f"(it has {', '.join(sorted(present)) or 'none'})"
        )


def _check_target(target: Path, log: Path) -> None:
    """Refuse an output folder that holds anything, or lies inside the log's folder."""
    if target.exists() and not target.is_dir():
        raise _fail(f"output {target} exists and is not a folder")
    if any(parent.exists() and not parent.is_dir() for parent in target.parents):
        raise _fail(f"output {target}: a parent of it is a file, not a folder")
    if target.is_dir() and any(target.iterdir()):
        raise _fail(f"output directory {target} exists already and is not empty")
    bag = _bag_folder(log)
    if bag is None:
        return  # a bare .mcap file: only the file itself is the log (refused above)
    bag_dir = bag.resolve()
    if target.resolve() == bag_dir or bag_dir in target.resolve().parents:
        raise _fail(f"output {target} lies inside the log {bag_dir}; the log is never changed")


def _bag_folder(log: Path) -> Path | None:
    """The bag folder ``log`` names or whose ``.mcap`` it is; None for a bare file.

    A ``.mcap`` file is in a bag folder when ``metadata.yaml`` lies beside it; a file in
    any other folder is no reason to refuse outputs anywhere below that folder.
    """
    if log.is_dir():
        return log
    return log.parent if (log.parent / "metadata.yaml").is_file() else None


def _default_target(log: Path) -> Path:
    """``LOG_replay`` beside the log (beside its bag folder for a bag's ``.mcap`` file)."""
    bag = _bag_folder(log)
    if bag is not None and bag != log:
        return bag.parent / f"{bag.name}_replay"
    return log.parent / f"{log.name.removesuffix('.mcap')}_replay"


def replay(
    log: Path = typer.Argument(..., help="The recorded bag directory (or its .mcap file)."),
    out: Path | None = typer.Option(
        None, "-o", "--out", help="Output directory (default: LOG_replay beside the log)."
    ),
    remap: list[str] = typer.Option(
        [], "--remap", help="Rename a topic of the log: /their/topic=/our/topic (repeatable)."
    ),
    mode: str | None = typer.Option(
        None,
        "--mode",
        help="Drive mode to replay in (autonomous, mobile_joystick, collaboration, "
        "guide_dog); default: the recorded one.",
    ),
    scenario: str | None = typer.Option(
        None,
        "--scenario",
        help="Take the configuration (waypoints, robot) from this scenario instead of the "
        "log; needed for a bag that stores none.",
    ),
    rate: float | None = typer.Option(
        None, "--rate", help="Control rate, Hz (default: the recorded one, else 20)."
    ),
    tolerance: float | None = typer.Option(
        None,
        "--tolerance",
        help="Exit with status 1 when a replayed output differs from the recorded one by "
        "more than this.",
    ),
) -> None:
    """Replay a log through the pipeline and compare the outputs with the recorded ones."""
    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.experiments.definitions import system_config_for_scenario
    from intelligent_lead.messages import DriveMode
    from intelligent_lead.runtime.replay import replay_to

    topics = _parse_remap(remap)
    try:
        drive_mode = None if mode is None else DriveMode(mode)
    except ValueError:
        known = ", ".join(m.value for m in DriveMode)
        raise _fail(f"unknown mode {mode!r}; known: {known}") from None
    target = out if out is not None else _default_target(log)
    _check_target(target, log)
    try:
        if topics:
            _check_remap(log, topics)
        config = None
        if scenario is not None:
            from intelligent_lead.sim.scenario import load_scenario

            config = system_config_for_scenario(load_scenario(scenario), drive_mode)
        result = replay_to(log, target, config, topics, rate, mode=drive_mode)
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None
    except OSError as exc:
        raise _fail(f"cannot write {target}: {exc}") from None

    if result.truncated:
        typer.echo(f"note: the log was cut short ({result.problem}); replayed up to the cut")
    typer.echo(
        f"replayed {result.inputs} inputs over {result.ticks} control ticks at "
        f"{result.control_rate_hz:g} Hz, mode {result.config.mode.value}"
    )
    differences = result.differences
    if not differences.compared:
        typer.echo("the log records no outputs to compare with")
    for name in differences.compared:
        typer.echo(f"  max |recorded - replayed| {name:<14} {differences.difference(name):.3g}")
    worst = differences.max_difference
    if differences.compared:
        typer.echo(f"max difference: {worst:.3g}")
    typer.echo(f"wrote {result.bag} and {result.table}")
    if tolerance is not None and worst > tolerance:
        typer.echo(f"replay differs by {worst:.3g} > tolerance {tolerance:g}", err=True)
        raise typer.Exit(code=1)


def register(app: typer.Typer) -> None:
    """Add ``replay`` to the ``ilead`` app."""
    app.command("replay")(replay)
