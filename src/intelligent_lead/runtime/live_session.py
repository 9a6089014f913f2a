"""A whole live run as ``ilead live`` makes it: plan, open the devices, run, record, report.

:func:`plan_live` turns the request (devices, mode, scenario, rate) into the system
configuration (the same as the simulator's for that scenario and mode), the driver
configurations (landmark map, wheel limit, skeleton camera mount from the robot file) and
refuses a set-up that lacks a device the mode needs, before anything is opened.
:func:`run_live_session` opens the devices, runs :class:`~intelligent_lead.runtime.live.LivePlant`
with :class:`~intelligent_lead.runtime.system.GuideRobotSystem` and records the run to an
MCAP log that ``ilead replay`` replays; every message can also be passed to live viewers
(the Foxglove bridge). The wheels are stopped and every device closed on every way out.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import typing
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from intelligent_lead._jit import warm_up
from intelligent_lead.errors import ConfigurationError, DeviceError, IntelligentLeadError
from intelligent_lead.messages import DriveMode
from intelligent_lead.runtime.live import (
    ACTUATOR_DEVICE,
    Actuator,
    LiveConfig,
    LivePlant,
    LiveStats,
    MessageSource,
    check_devices,
    device_configs,
    robot_device_configs,
    run_live,
)
from intelligent_lead.runtime.loop import ControlClock, LoopHooks
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord, SystemConfig

__all__ = [
    "LatencySummary",
    "LivePlan",
    "LiveRequest",
    "LiveResult",
    "Opener",
    "plan_live",
    "run_live_session",
]

Opener = Callable[[str, str, object | None], MessageSource]
"""(device name, port, driver config) → an open device (``io.drivers.open_source``)."""

Tap = Callable[[object], None]


@dataclass(frozen=True, slots=True)
class LiveRequest:
    """What ``ilead live`` was asked for.

    Attributes:
        ports: device name → port (``--device NAME=PORT``).
        mode: drive mode; None = the scenario's.
        scenario: scenario name or path (waypoints, landmark map, robot).
        log: record to ``log/log`` (a directory; the log itself must not exist).
        duration: s; inf runs until interrupted.
        rate: control rate, Hz.
    """

    ports: Mapping[str, str]
    mode: DriveMode | None = None
    scenario: str | None = None
    log: Path | None = None
    duration: float = math.inf
    rate: float = 20.0


@dataclass(frozen=True, slots=True)
class LivePlan:
    """A checked live set-up, nothing opened yet.

    Attributes:
        request: the request.
        config: the system configuration (the simulator's for this scenario and mode).
        devices: device name → driver configuration (None: the driver's defaults).
        clock: the control clock.
    """

    request: LiveRequest
    config: SystemConfig
    devices: Mapping[str, object | None]
    clock: ControlClock


@dataclass(frozen=True, slots=True)
class LatencySummary:
    """Encoder frame → wheel command latency of a run, s (see ``LiveStats``)."""

    count: int
    median: float
    p95: float
    max: float

    @staticmethod
    def of(samples: Sequence[float]) -> LatencySummary | None:
        """The summary of ``samples`` (None when there are none)."""
        if not samples:
            return None
        a = np.asarray(samples, dtype=np.float64)
        return LatencySummary(
            len(a), float(np.median(a)), float(np.percentile(a, 95)), float(a.max())
        )


@dataclass(frozen=True, slots=True)
class LiveResult:
    """How a live run went.

    Attributes:
        steps: the control ticks' records.
        stats: the plant's counters.
        latency: encoder → wheel command latency (None without a lead board).
        log: the recorded log, if any.
        failure: the device error that ended the run ("" if none).
        interrupted: the run was ended by Ctrl-C.
        device_stats: device name → its decoder counters at the end.
    """

    steps: tuple[StepRecord, ...]
    stats: LiveStats
    latency: LatencySummary | None
    log: Path | None
    failure: str = ""
    interrupted: bool = False
    device_stats: Mapping[str, Any] = field(default_factory=dict)


ScenarioConfig = Callable[[Any, DriveMode | None], SystemConfig]
"""(scenario, mode) → the system configuration (``ilead live`` passes the experiments'
``system_config_for_scenario``, so a live run is the robot ``ilead run`` reports on)."""


def plan_live(request: LiveRequest, scenario_config: ScenarioConfig | None = None) -> LivePlan:
    """Check a request and work out every configuration; opens nothing.

    Args:
        request: what was asked for.
        scenario_config: builds the configuration of a scenario (default: the robot and
            route of the scenario alone, ``runtime.configure.scenario_system_config``).

    Raises:
        ConfigurationError: no mode and no scenario, a missing device for the mode, a bad
            rate or duration, or an existing log.
        ScenarioError: the scenario cannot be loaded.
    """
    from intelligent_lead.runtime.configure import build_system_config, scenario_system_config
    from intelligent_lead.sim.robot import load_robot_config

    if not (math.isfinite(request.rate) and request.rate > 0):
        raise ConfigurationError(f"--rate must be positive, got {request.rate}")
    if not request.duration > 0:
        raise ConfigurationError(f"--duration must be positive, got {request.duration}")
    configs: dict[str, object]
    if request.scenario is not None:
        from intelligent_lead.sim.scenario import load_scenario

        scenario = load_scenario(request.scenario)
        build = scenario_config or scenario_system_config
        config = build(scenario, request.mode)
        configs = device_configs(scenario)
    elif request.mode is None:
        raise ConfigurationError("give --mode (or --scenario)")
    else:
        # the guide robot's own file, with no route (modes without a pose)
        robot = load_robot_config("guide_robot")
        config = build_system_config(robot, request.mode)
        configs = robot_device_configs(robot)
    check_devices(config, request.ports)
    if request.log is not None and (request.log / "log").exists():
        raise ConfigurationError(
            f"{request.log / 'log'} exists already; a log is never overwritten"
        )
    clock = ControlClock(request.rate)
    return LivePlan(request, config, {n: configs.get(n) for n in request.ports}, clock)


def _open_all(
    plan: LivePlan, opener: Opener, echo: Callable[[str], None]
) -> dict[str, MessageSource]:
    opened: dict[str, MessageSource] = {}
    try:
        for name, port in plan.request.ports.items():
            echo(f"opening {name} on {port} ...")
            opened[name] = opener(name, port, plan.devices.get(name))
    except BaseException:
        for device in opened.values():
            with contextlib.suppress(DeviceError):
                device.close()
        raise
    return opened


def run_live_session(
    plan: LivePlan,
    opener: Opener | None = None,
    *,
    echo: Callable[[str], None] = lambda _line: None,
    taps: Sequence[Tap] = (),
    live: LiveConfig | None = None,
    stop_when: Callable[[StepRecord], bool] | None = None,
) -> LiveResult:
    """Open the devices, run the loop, record the log; always stops the wheels.

    Args:
        plan: from :func:`plan_live`.
        opener: opens one device (default ``io.drivers.open_source``).
        echo: progress lines (the CLI writes them to stderr).
        taps: receive every input and output message (live viewers).
        live: plant settings.
        stop_when: asked after every tick; True ends the run early (as the duration).

    Raises:
        DeviceError: a device cannot be opened (nothing was run).
        IntelligentLeadError: the system refused its configuration.
    """
    from intelligent_lead.io.bag import LogWriter
    from intelligent_lead.runtime.replay import RunMetadata, RunRecorder, write_run_metadata

    if opener is None:
        from intelligent_lead.io.drivers import open_source

        def opener(name: str, port: str, config: object | None) -> MessageSource:
            return open_source(name, port, config)

    request = plan.request
    opened = _open_all(plan, opener, echo)
    actuator = opened[ACTUATOR_DEVICE]
    if not _is_actuator(actuator):
        for device in opened.values():
            with contextlib.suppress(DeviceError):
                device.close()
        raise ConfigurationError(f"--device {ACTUATOR_DEVICE} does not take wheel commands")
    plant = LivePlant(opened, typing.cast(Actuator, actuator), live)
    steps: list[StepRecord] = []
    writer = None
    failure = ""
    interrupted = False
    try:
        hooks = LoopHooks(on_step=steps.append, should_stop=stop_when)
        sinks: list[Tap] = list(taps)
        if request.log is not None:
            request.log.mkdir(parents=True, exist_ok=True)
            writer = LogWriter(request.log / "log")
            writer.prepare()  # serialisers built now, not on the first ticks
            write_run_metadata(
                writer,
                RunMetadata(
                    config=plan.config,
                    control_rate_hz=plan.clock.rate_hz,
                    source="live",
                    scenario=request.scenario or "",
                ),
            )
            recorder = RunRecorder(writer, plan.clock)
            hooks = recorder.hooks(hooks)
            sinks.append(recorder.sink)
        if taps:
            hooks = _tap_inputs(hooks, taps)
        sink = _fan_out(sinks) if sinks else None
        system = GuideRobotSystem(plan.config, sink)
        forever = math.isinf(request.duration)
        echo(
            f"running {plan.config.mode.value} live at {plan.clock.rate_hz:g} Hz"
            + (" until Ctrl-C" if forever else f" for {request.duration:g} s")
        )
        warm_up()  # the compiled kernels load before the clock starts, not on tick 1
        run_live(plant, system, request.duration, plan.clock, hooks)
    except KeyboardInterrupt:
        interrupted = True
    except DeviceError as exc:
        failure = str(exc)
    finally:
        plant.close()
        if writer is not None:
            writer.close()
    device_stats = {}
    for name, device in opened.items():
        with contextlib.suppress(IntelligentLeadError, AttributeError):
            device_stats[name] = device.stats  # type: ignore[attr-defined]
    return LiveResult(
        steps=tuple(steps),
        stats=plant.stats,
        latency=LatencySummary.of(plant.stats.encoder_to_command),
        log=None if request.log is None else request.log / "log",
        failure=failure,
        interrupted=interrupted,
        device_stats=device_stats,
    )


def _is_actuator(device: object) -> bool:
    return callable(getattr(device, "command", None)) and callable(getattr(device, "stop", None))


def _fan_out(sinks: Sequence[Tap]) -> Tap:
    def sink(msg: object) -> None:
        for s in sinks:
            s(msg)

    return sink


def _tap_inputs(hooks: LoopHooks, taps: Sequence[Tap]) -> LoopHooks:
    inner = hooks.on_message

    def on_message(msg: Any) -> None:
        if inner is not None:
            inner(msg)
        for tap in taps:
            tap(msg)

    return dataclasses.replace(hooks, on_message=on_message)
