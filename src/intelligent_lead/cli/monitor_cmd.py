"""``ilead monitor``: watch a simulated scenario or a recorded log in the browser.

Needs the optional extra ``[monitor]`` (starlette, uvicorn, plotly). The server only reads
the pipeline and binds to 127.0.0.1 unless ``--host`` says otherwise. See docs/monitor.md.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import typer

__all__ = ["register"]

_EXTRA_HINT = "pip install 'intelligent-lead[monitor]'"


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


def _missing_extra() -> list[str]:
    return [m for m in ("starlette", "uvicorn", "plotly") if importlib.util.find_spec(m) is None]


def monitor(
    scenario: str | None = typer.Option(
        None, "--scenario", help="Run this scenario live (shipped name or TOML path)."
    ),
    replay: Path | None = typer.Option(
        None, "--replay", help="Play back this log (bag directory or .mcap file)."
    ),
    port: int = typer.Option(8765, "--port", help="TCP port (0 picks a free one)."),
    host: str = typer.Option(
        "127.0.0.1", "--host", help="Address to bind; anything but loopback exposes the page."
    ),
    speed: float = typer.Option(1.0, "--speed", help="Playback speed, × real time (0–100]."),
    seed: int = typer.Option(1, "--seed", help="Seed of the live simulation."),
    duration: float | None = typer.Option(
        None, "--duration", help="Simulated seconds (live; default: the scenario's)."
    ),
    allow_control: bool = typer.Option(
        False,
        "--allow-control",
        help="With a non-loopback --host: let remote users pause, resume, change the speed "
        "of and seek the playback (off by default; on loopback control is always on).",
    ),
) -> None:
    """Serve the monitor page: serial link and user in 3-D, map, VFH+, lead outputs.

    With --replay, --scenario (optional) names the scenario whose room map is drawn.
    """
    missing = _missing_extra()
    if missing:
        raise _fail(f"the monitor needs {', '.join(missing)}: {_EXTRA_HINT}")
    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.monitor.app import serve
    from intelligent_lead.monitor.sources import (
        LiveConfig,
        LiveSource,
        MonitorSource,
        ReplayConfig,
        ReplaySource,
    )

    if not 0 <= port <= 65535:
        raise _fail(f"--port must be in 0..65535, got {port}")
    try:
        source: MonitorSource
        if replay is not None:
            if not replay.exists():
                raise _fail(f"{replay} does not exist")
            typer.echo(f"reading {replay} …")
            source = ReplaySource(ReplayConfig(path=replay, scenario=scenario, speed=speed))
        else:
            source = LiveSource(
                LiveConfig(
                    scenario=scenario or "guide_dog", seed=seed, speed=speed, duration=duration
                )
            )
        serve(source, host=host, port=port, echo=typer.echo, allow_control=allow_control)
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from exc


def register(app: typer.Typer) -> None:
    """Add ``monitor`` to the ``ilead`` app."""
    app.command("monitor")(monitor)
