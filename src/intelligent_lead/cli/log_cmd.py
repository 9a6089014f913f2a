"""``ilead log info LOG``: what a recorded log holds (see docs/logs.md).

Per topic: ROS type, message count, first and last stamp, mean rate and the largest gap
between consecutive stamps; then the duration, the stored run (mode, control rate,
scenario, seed) and, for a log cut short by a crash or a full disk, where it stops.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

__all__ = ["register"]

log_app = typer.Typer(
    name="log",
    help="Inspect recorded logs (ROS 2 bags with MCAP storage).",
    no_args_is_help=True,
)


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


@log_app.command("info")
def info(
    log: Path = typer.Argument(..., help="The bag directory (or its .mcap file)."),
    verify: bool = typer.Option(
        False,
        "--verify",
        help="Check the whole file first: record framing and every chunk's CRC-32; "
        "exit 2 naming each damaged chunk's byte offset.",
    ),
) -> None:
    """Summarise topics, message types, counts, rates, gaps and duration of a log.

    A damaged chunk (CRC-32 mismatch, bad framing) is reported with its byte offset and
    left out of the summary; the command then exits with status 2.
    """
    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.io.bag import LogReader
    from intelligent_lead.runtime.replay import read_run_metadata, summarise_log

    try:
        reader = LogReader(log, skip_corrupt=True)
        if verify:
            report = reader.verify()
            typer.echo(
                f"verify:    {report.path}: {report.size} bytes, {report.chunks} chunks "
                f"({report.chunks_with_crc} with a CRC-32, all checked), "
                f"{report.messages} messages"
            )
            for problem in report.problems:
                typer.echo(f"CORRUPT:   byte {problem.offset}: {problem.message}")
            if report.end_problem:
                typer.echo(f"note:      {report.end_problem}")
            if report.chunks and not report.chunks_with_crc:
                typer.echo("note:      this file records no chunk CRCs; only framing was checked")
            if not report.ok:
                raise _fail(
                    f"{report.path}: {len(report.problems)} damaged region(s), first at byte "
                    f"{report.problems[0].offset}"
                )
        summary = summarise_log(reader)
        if summary.message_count == 0 and not reader.corrupt:
            where = f" ({reader.problem})" if reader.problem else ""
            raise _fail(f"{reader.mcap}: holds no messages{where}")
        meta = read_run_metadata(reader)
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None

    typer.echo(f"log:       {summary.path}")
    typer.echo(f"messages:  {summary.message_count} on {len(summary.topics)} topics")
    typer.echo(
        f"duration:  {summary.duration:.3f} s (from {summary.start:.3f} to {summary.end:.3f} s)"
    )
    if meta is not None:
        typer.echo(
            f"run:       {meta.source}, mode {meta.config.mode.value}, control "
            f"{meta.control_rate_hz:g} Hz"
            + (f", scenario {meta.scenario}" if meta.scenario else "")
            + (f", seed {meta.seed}" if meta.seed is not None else "")
        )
    else:
        typer.echo("run:       no stored configuration (replay needs --mode / --scenario)")
    if summary.truncated:
        typer.echo(
            f"CUT SHORT: {summary.problem}; readable up to t = {summary.end:.3f} s "
            "(everything before the cut is intact)"
        )
    else:
        typer.echo("complete:  yes (closed normally)")
    _print_topics(summary)
    if reader.corrupt:
        for problem in reader.corrupt:
            typer.echo(f"CORRUPT:   byte {problem.offset}: {problem.message} (skipped)")
        raise _fail(
            f"{reader.mcap}: {len(reader.corrupt)} damaged chunk(s) skipped, first at byte "
            f"{reader.corrupt[0].offset}; the summary leaves them out"
        )


def _print_topics(summary: Any) -> None:
    rows = [
        (
            s.topic,
            s.msgtype,
            str(s.count),
            f"{s.rate_hz:.2f}",
            f"{s.max_gap:.3f}",
            f"{s.first:.3f}",
            f"{s.last:.3f}",
        )
        for s in summary.topics
    ]
    header = ("topic", "type", "count", "rate Hz", "max gap s", "first s", "last s")
    widths = [max(len(r[i]) for r in [header, *rows]) for i in range(len(header))]
    typer.echo("")
    for row in [header, *rows]:
        typer.echo(
            "  ".join(
                cell.ljust(w) if i < 2 else cell.rjust(w)
                for i, (cell, w) in enumerate(zip(row, widths, strict=True))
            ).rstrip()
        )


def register(app: typer.Typer) -> None:
    """Add the ``log`` group (``ilead log info``) to the ``ilead`` app."""
    app.add_typer(log_app, name="log")
