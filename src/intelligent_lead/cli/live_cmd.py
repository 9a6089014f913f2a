"""``ilead live --device NAME=PORT ...``: drive the real robot with the one pipeline.

Each ``--device`` opens a source of :data:`intelligent_lead.io.drivers.SOURCE_NAMES`
(``hokuyo``, ``stargazer``, ``xsens``, ``servo``, ``lead`` serial drivers and the
``skeleton`` tracker: ``udp://HOST:PORT``, ``openni``, ``csv:PATH``); the mode's inputs are
checked against them before anything moves. ``--scenario`` gives the waypoints, the
landmark map and the robot's geometry; ``--log DIR`` records the run to ``DIR/log``
(replayable with ``ilead replay``); ``--foxglove PORT`` serves the live topics to
Foxglove. Ctrl-C stops the wheels and closes the log cleanly. The orchestration is
:mod:`intelligent_lead.runtime.live_session`; see docs/hardware.md and docs/drivers.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import typer

from intelligent_lead.messages import CONTROL_RATE_HZ

__all__ = ["register"]


def _fail(message: str) -> typer.Exit:
    from intelligent_lead.cli.guard import one_line

    typer.echo(f"error: {one_line(message)}", err=True)
    return typer.Exit(code=2)


def live(
    device: list[str] = typer.Option(
        [],
        "--device",
        help="A device as NAME=PORT, e.g. hokuyo=/dev/ttyACM0, lead=/dev/ttyUSB2, "
        "skeleton=udp://:9870 (repeatable).",
    ),
    mode: str | None = typer.Option(
        None,
        "--mode",
        help="Drive mode (autonomous, mobile_joystick, collaboration, guide_dog); "
        "default: the scenario's.",
    ),
    scenario: str | None = typer.Option(
        None, "--scenario", help="Scenario giving the waypoints, landmark map and robot."
    ),
    log: Path | None = typer.Option(
        None, "--log", help="Record the run to DIR/log (a ROS 2 MCAP bag)."
    ),
    duration: float | None = typer.Option(
        None, "--duration", help="Stop after this many seconds (default: run until Ctrl-C)."
    ),
    rate: float = typer.Option(CONTROL_RATE_HZ, "--rate", help="Control rate, Hz."),
    foxglove: int | None = typer.Option(
        None, "--foxglove", help="Serve the live topics to Foxglove on this WebSocket port."
    ),
) -> None:
    """Run the guide robot live on real devices (laser, landmark camera, IMU, servo, lead)."""
    from intelligent_lead.errors import IntelligentLeadError
    from intelligent_lead.experiments.definitions import system_config_for_scenario
    from intelligent_lead.io.drivers import parse_device_option
    from intelligent_lead.messages import DriveMode
    from intelligent_lead.runtime.live_session import LiveRequest, plan_live, run_live_session

    try:
        ports: dict[str, str] = {}
        for option in device:
            name, port = parse_device_option(option)
            if name in ports:
                raise _fail(f"--device {name} given twice")
            ports[name] = port
        try:
            drive_mode = None if mode is None else DriveMode(mode.replace("-", "_"))
        except ValueError:
            known = ", ".join(m.value for m in DriveMode)
            raise _fail(f"unknown mode {mode!r}; known: {known}") from None
        plan = plan_live(
            LiveRequest(
                ports=ports,
                mode=drive_mode,
                scenario=scenario,
                log=log,
                duration=math.inf if duration is None else duration,
                rate=rate,
            ),
            system_config_for_scenario,
        )
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None

    def echo(line: str) -> None:
        typer.echo(line, err=True)

    bridge = None
    try:
        if foxglove is not None:
            from intelligent_lead.io.foxglove import FoxgloveBridge

            bridge = FoxgloveBridge(port=foxglove)
            echo(f"foxglove: ws://localhost:{bridge.port}")
        taps = () if bridge is None else (bridge.publish,)
        result = run_live_session(plan, echo=echo, taps=taps)
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None
    finally:
        if bridge is not None:
            bridge.close()
    if result.interrupted:
        echo("interrupted: wheels stopped")
    stats = result.stats
    latency = result.latency
    typer.echo(
        f"{len(result.steps)} control ticks; received "
        + ", ".join(f"{n} {c}" for n, c in sorted(stats.received.items()))
        + f"; {stats.late} late, {stats.overruns} overruns, {stats.skipped} skipped ticks, "
        f"max lag {stats.max_lag * 1e3:.1f} ms, max step {stats.max_compute * 1e3:.1f} ms"
        + (
            ""
            if latency is None
            else f"; encoder→command latency median {latency.median * 1e3:.1f} ms, "
            f"p95 {latency.p95 * 1e3:.1f} ms, max {latency.max * 1e3:.1f} ms"
        )
        + (f"; log {result.log}" if result.log is not None else "")
    )
    if result.failure:
        echo(f"device failure, wheels stopped: {result.failure}")
        raise typer.Exit(code=1)


def register(app: typer.Typer) -> None:
    """Add ``live`` to the ``ilead`` app."""
    app.command("live")(live)
