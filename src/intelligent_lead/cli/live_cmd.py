"""``ilead live --device NAME=PORT ...``: drive the real robot with the one pipeline.

Each ``--device`` opens a driver of :data:`intelligent_lead.io.drivers.DEVICES`
(``hokuyo``, ``stargazer``, ``xsens``, ``servo``); the mode's inputs are checked against them
before anything moves. ``--scenario`` gives the waypoints, the landmark map and the robot's
geometry; ``--log DIR`` records the run to ``DIR/log`` (replayable with ``ilead replay``).
Ctrl-C stops the wheels and closes the log cleanly. See docs/logs.md and docs/drivers.md.
"""

from __future__ import annotations

import math
from pathlib import Path

import typer

from intelligent_lead.messages import CONTROL_RATE_HZ

__all__ = ["register"]


def _fail(message: str) -> typer.Exit:
    typer.echo(f"error: {message}", err=True)
    return typer.Exit(code=2)


def live(
    device: list[str] = typer.Option(
        [], "--device", help="A device as NAME=PORT, e.g. hokuyo=/dev/ttyACM0 (repeatable)."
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
) -> None:
    """Run the guide robot live on real devices (laser, landmark camera, IMU, wheel servo)."""
    from intelligent_lead.errors import DeviceError, IntelligentLeadError
    from intelligent_lead.experiments.definitions import system_config_for_scenario
    from intelligent_lead.io.bag import LogWriter
    from intelligent_lead.io.drivers import open_device, parse_device_option
    from intelligent_lead.messages import DriveMode
    from intelligent_lead.runtime.configure import build_system_config
    from intelligent_lead.runtime.live import LivePlant, check_devices, device_configs, run_live
    from intelligent_lead.runtime.loop import ControlClock, LoopHooks
    from intelligent_lead.runtime.replay import (
        RunMetadata,
        RunRecorder,
        write_run_metadata,
    )
    from intelligent_lead.runtime.system import GuideRobotSystem
    from intelligent_lead.sim.robot import load_robot_config

    try:
        ports: dict[str, str] = {}
        for option in device:
            name, port = parse_device_option(option)
            if name in ports:
                raise _fail(f"--device {name} given twice")
            ports[name] = port
        drive_mode = None if mode is None else DriveMode(mode)
        configs: dict[str, object] = {}
        if scenario is not None:
            from intelligent_lead.sim.scenario import load_scenario

            loaded = load_scenario(scenario)
            config = system_config_for_scenario(loaded, drive_mode)
            configs = device_configs(loaded)
        elif drive_mode is None:
            raise _fail("give --mode (or --scenario)")
        else:
            # the guide robot's own file, with no route (modes without a pose)
            config = build_system_config(load_robot_config("guide_robot"), drive_mode)
        check_devices(config, ports)
        clock = ControlClock(rate)
        if duration is not None and not duration > 0:
            raise _fail(f"--duration must be positive, got {duration}")
        if log is not None and (log / "log").exists():
            raise _fail(f"{log / 'log'} exists already; a log is never overwritten")
    except ValueError as exc:
        if isinstance(exc, IntelligentLeadError):
            raise _fail(str(exc)) from None
        known = ", ".join(m.value for m in DriveMode)
        raise _fail(f"unknown mode {mode!r}; known: {known}") from None
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None

    opened = {}
    try:
        for name, port in ports.items():
            typer.echo(f"opening {name} on {port} ...", err=True)
            opened[name] = open_device(name, port, configs.get(name))  # type: ignore[arg-type]
    except IntelligentLeadError as exc:
        for dev in opened.values():
            dev.close()
        raise _fail(str(exc)) from None

    plant = LivePlant(opened, opened["servo"])  # type: ignore[arg-type]
    steps = 0

    def count(_record: object) -> None:
        nonlocal steps
        steps += 1

    writer = None
    try:
        hooks = LoopHooks(on_step=count)
        sink = None
        if log is not None:
            log.mkdir(parents=True, exist_ok=True)
            writer = LogWriter(log / "log")
            write_run_metadata(
                writer,
                RunMetadata(
                    config=config, control_rate_hz=rate, source="live", scenario=scenario or ""
                ),
            )
            recorder = RunRecorder(writer, clock)
            hooks, sink = recorder.hooks(hooks), recorder.sink
        system = GuideRobotSystem(config, sink)
        typer.echo(
            f"running {config.mode.value} live at {rate:g} Hz"
            + (f" for {duration:g} s" if duration else " until Ctrl-C"),
            err=True,
        )
        run_live(plant, system, math.inf if duration is None else duration, clock, hooks)
    except KeyboardInterrupt:
        typer.echo("interrupted: wheels stopped", err=True)
    except DeviceError as exc:
        typer.echo(f"device failure, wheels stopped: {exc}", err=True)
        raise typer.Exit(code=1) from None
    except IntelligentLeadError as exc:
        raise _fail(str(exc)) from None
    finally:
        plant.close()
        if writer is not None:
            writer.close()
    stats = plant.stats
    typer.echo(
        f"{steps} control ticks; received "
        + ", ".join(f"{n} {c}" for n, c in sorted(stats.received.items()))
        + f"; {stats.late} late, {stats.overruns} overruns, max lag {stats.max_lag * 1e3:.1f} ms"
        + (f"; log {log / 'log'}" if log is not None else "")
    )


def register(app: typer.Typer) -> None:
    """Add ``live`` to the ``ilead`` app."""
    app.command("live")(live)
