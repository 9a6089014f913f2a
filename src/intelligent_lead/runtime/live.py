"""Live runs: real devices as the :class:`~intelligent_lead.runtime.loop.Plant`.

:class:`LivePlant` is the third implementation of the plant beside the simulator and a log
(:class:`~intelligent_lead.runtime.replay.LogPlant`). One thread per device polls its
driver and queues the decoded messages; :meth:`LivePlant.advance` waits until the host
clock reaches the control tick (plus a small delivery margin), then hands over the queued
messages stamped at or before it, in arrival order; :meth:`LivePlant.apply` forwards the
wheel command to the servo controller, whose own 200 ms watchdog stops the wheels if the
program dies. Times are seconds of the host's monotonic clock since :meth:`LivePlant.start`
(the drivers stamp on that clock; messages stamped before the start are dropped), rounded
to integer nanoseconds as a ROS bag keeps them.

A mode's inputs (thesis Fig. 5.13, and the sources its safety supervisor requires) are
checked against the devices given before anything moves: :func:`check_devices`.

Recorded with :class:`~intelligent_lead.runtime.replay.RunRecorder`, a live run replays
exactly: each input's bag time is the tick that delivered it.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import queue
import threading
import time
import types
import typing
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from intelligent_lead.errors import ConfigurationError, DeviceError
from intelligent_lead.messages import (
    EncoderReading,
    InputMessage,
    LaserScan,
    Source,
    WheelCommand,
)
from intelligent_lead.runtime.loop import ControlClock, LoopHooks, run_closed_loop
from intelligent_lead.runtime.system import (
    MODE_INPUTS,
    GuideRobotSystem,
    StepRecord,
    SystemConfig,
)

__all__ = [
    "ACTUATOR_DEVICE",
    "DEVICE_SOURCES",
    "Actuator",
    "LiveConfig",
    "LivePlant",
    "LiveStats",
    "MessageSource",
    "check_devices",
    "device_configs",
    "required_sources",
    "robot_device_configs",
    "run_live",
]

DEVICE_SOURCES: Mapping[str, frozenset[Source]] = types.MappingProxyType(
    {
        "hokuyo": frozenset({Source.LASER}),
        "stargazer": frozenset({Source.LANDMARK}),
        "xsens": frozenset({Source.IMU}),
        "servo": frozenset({Source.ODOMETRY}),
        "lead": frozenset({Source.ENCODERS, Source.FORCE, Source.TRIM}),
        "skeleton": frozenset({Source.SKELETON}),
    }
)
"""Registry name of a driver (``io.drivers.DEVICES``) → the input streams it produces."""

ACTUATOR_DEVICE = "servo"
"""The device that takes the wheel commands."""


class MessageSource(Protocol):
    """What a device thread polls (``io.drivers.Device`` satisfies it)."""

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        """Messages decoded within ``timeout`` s."""
        ...

    def close(self) -> None:
        """Release the device."""
        ...


class Actuator(Protocol):
    """The wheel servo controller (``io.drivers.ServoDriver`` satisfies it).

    An actuator that is also one of the plant's devices is polled under a lock shared
    with :meth:`command`, unless it has a true ``commands_while_reading`` attribute (it
    serialises its own port access, so a command never waits for a blocking read).
    """

    def command(self, command: WheelCommand) -> None:
        """Set the wheel rim speeds, m/s."""
        ...

    def stop(self) -> None:
        """Stop the wheels now."""
        ...


def required_sources(config: SystemConfig) -> frozenset[Source]:
    """The input streams the configured mode cannot run without.

    Those its safety supervisor requires fresh, plus the skeleton camera when the mode
    uses the lead (no O_D without a body model, thesis (4.9)).
    """
    needed = set(config.safety.required_sources.get(config.mode, {}))
    if MODE_INPUTS[config.mode].lead:
        needed.add(Source.SKELETON)
    return frozenset(needed)


def check_devices(
    config: SystemConfig,
    devices: Iterable[str],
    sources: Mapping[str, frozenset[Source]] = DEVICE_SOURCES,
) -> None:
    """Refuse to start when a device the mode needs is missing.

    Args:
        config: the system configuration (its mode).
        devices: names of the devices given.
        sources: device name → streams it produces.

    Raises:
        ConfigurationError: the servo (actuator) or a needed stream is missing; the message
            names the ``--device`` that provides each, or says no driver does.
    """
    given = set(devices)
    provided: set[Source] = set()
    for name in given:
        provided |= sources.get(name, frozenset())
    problems = []
    if ACTUATOR_DEVICE not in given:
        problems.append(f"the wheel servo (--device {ACTUATOR_DEVICE}=PORT)")
    for source in sorted(required_sources(config) - provided, key=str):
        drivers = sorted(n for n, s in sources.items() if source in s)
        if drivers:
            options = " or ".join(f"--device {n}=PORT" for n in drivers)
            problems.append(f"{source.value} ({options})")
        else:
            problems.append(f"{source.value} (no driver produces it yet)")
    if problems:
        raise ConfigurationError(
            f"mode {config.mode.value} cannot run live without: " + "; ".join(problems)
        )


@dataclass(frozen=True, slots=True)
class LiveConfig:
    """Settings of :class:`LivePlant`.

    Attributes:
        poll_timeout: slice of each device thread's poll, s.
        delivery_margin: after the host clock reaches a tick, wait this long before
            handing over (messages stamped just before the tick are still in flight), s.
        pace: wait for the wall clock; False hands over at once (tests, benchmarks).
        servo_poll_pause: pause between the servo thread's polls so a command gets the
            port, s.
    """

    poll_timeout: float = 0.02
    delivery_margin: float = 0.005
    pace: bool = True
    servo_poll_pause: float = 0.001

    def __post_init__(self) -> None:
        for name in ("poll_timeout", "delivery_margin", "servo_poll_pause"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ConfigurationError(f"{name} must be finite and ≥ 0, got {v}")


@dataclass(slots=True)
class LiveStats:
    """Counters of a live run.

    Attributes:
        received: messages queued, by device.
        before_start: messages stamped before :meth:`LivePlant.start` (dropped).
        late: messages handed over one or more ticks after their stamp's tick (they
            arrived after that tick had been taken).
        overruns: ticks the loop reached after their delivery time (compute too slow).
        skipped: ticks left out because the loop was a whole tick or more behind the clock
            (it goes on at the newest tick due, on the freshest data, rather than catching
            up on stale ticks; see :meth:`LivePlant.ticks`).
        commands: wheel commands forwarded.
        max_lag: largest (host time at hand-over − tick) seen, s.
        max_compute: largest host time from a tick's hand-over to its wheel command (the
            system's step), s.
        encoder_to_command: per wheel command, host time from the newest encoder
            reading the system had been handed to the command leaving for the servo, s
            (the lead's end-to-end latency; the last 100 000 commands).
        command_lag: per wheel command, host time from its tick to the command leaving
            for the servo, s: how late the loop acts, whatever its sensors do (the last
            100 000 commands).
    """

    received: dict[str, int] = field(default_factory=dict)
    before_start: int = 0
    late: int = 0
    overruns: int = 0
    skipped: int = 0
    commands: int = 0
    max_lag: float = 0.0
    max_compute: float = 0.0
    encoder_to_command: list[float] = field(default_factory=list)
    command_lag: list[float] = field(default_factory=list)


class _HostClock(Protocol):
    def now(self) -> float: ...


class _Monotonic:
    def now(self) -> float:
        return time.monotonic()


class LivePlant:
    """Real devices behind the :class:`~intelligent_lead.runtime.loop.Plant` interface.

    Args:
        devices: name → message source (each polled by its own thread).
        actuator: the servo controller (it may also be one of ``devices``: its thread
            then shares a lock with :meth:`apply`, see :class:`Actuator`).
        config: settings.
        clock: the host clock the drivers stamp with (monotonic by default).
        sleep: the pacing wait, s (injected with ``clock`` for tests).
    """

    def __init__(
        self,
        devices: Mapping[str, MessageSource],
        actuator: Actuator | None,
        config: LiveConfig | None = None,
        clock: _HostClock | None = None,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.devices = dict(devices)
        self.actuator = actuator
        self._self_locking = bool(getattr(actuator, "commands_while_reading", False))
        """The actuator serialises its own port (see :class:`Actuator`)."""
        self.config = config or LiveConfig()
        self._clock = clock or _Monotonic()
        self._sleep = sleep
        self._queue: queue.SimpleQueue[tuple[str, InputMessage]] = queue.SimpleQueue()
        self._pending: list[InputMessage] = []
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._errors: list[DeviceError] = []
        self._lock = threading.Lock()
        """Serialises the actuator's port between its thread and :meth:`apply`."""
        self._t0: float | None = None
        self._last_until = -math.inf
        self._newest_encoder = -math.inf
        self._handed_over = math.nan
        self.stats = LiveStats(received={name: 0 for name in self.devices})

    # ------------------------------------------------------------------ lifecycle
    @property
    def started(self) -> bool:
        """True after :meth:`start`."""
        return self._t0 is not None

    def now(self) -> float:
        """Run time: host seconds since :meth:`start` (0 before)."""
        return 0.0 if self._t0 is None else self._clock.now() - self._t0

    def start(self) -> None:
        """Start the clock and one reader thread per device."""
        if self._t0 is not None:
            raise ConfigurationError("a live plant starts once")
        self._t0 = self._clock.now()
        for name, device in self.devices.items():
            thread = threading.Thread(
                target=self._read, args=(name, device), name=f"ilead-{name}", daemon=True
            )
            self._threads.append(thread)
            thread.start()

    def _port_lock(self) -> contextlib.AbstractContextManager[object]:
        """The lock around the actuator's port (none when the driver keeps its own)."""
        return contextlib.nullcontext() if self._self_locking else self._lock

    def _read(self, name: str, device: MessageSource) -> None:
        shared = device is typing.cast(object, self.actuator) and not self._self_locking
        timeout = 0.0 if shared else self.config.poll_timeout
        while not self._stop.is_set():
            try:
                if shared:
                    with self._lock:
                        messages = device.poll(timeout)
                    # a real pause (not the pacing sleeper): it only lets a command in
                    self._stop.wait(self.config.servo_poll_pause)
                else:
                    messages = device.poll(timeout)
            except DeviceError as exc:
                self._errors.append(exc)
                return
            for msg in messages:
                self._queue.put((name, msg))

    def close(self) -> None:
        """Stop the wheels, the threads and every device (best effort, idempotent)."""
        self._stop.set()
        if self.actuator is not None:
            with self._port_lock(), contextlib.suppress(DeviceError):
                self.actuator.stop()
        for thread in self._threads:
            thread.join(timeout=2.0)
        for device in self.devices.values():
            with contextlib.suppress(DeviceError):
                device.close()
        actuator: object = self.actuator
        if actuator is not None and all(d is not actuator for d in self.devices.values()):
            close = getattr(actuator, "close", None)
            if callable(close):
                with contextlib.suppress(DeviceError):
                    close()

    def ticks(self, clock: ControlClock, duration: float) -> Iterator[float]:
        """The control ticks of a live run up to ``duration`` (s): ``clock``'s, except
        that a loop running a whole tick or more behind the host clock skips to the newest
        tick already due.

        A robot must not drive on stale data: catching up on missed ticks would compute
        each command from inputs up to a tick long past (the lag of a slow first tick, or
        of a stall, would stay for as long as the loop's spare time takes to absorb it).
        Skipping keeps the lag below one tick plus one tick's compute; the supervisor and
        the controllers take the longer step (they read time, not tick counts), and the
        log replays exactly because the replay runs at the recorded ticks.
        """
        k = 1
        while (t := clock.tick(k)) <= duration + 1e-12:
            yield t
            k += 1
            if self.config.pace:
                due = min(self.now() - self.config.delivery_margin, duration + 1e-12)
                while clock.tick(k + 1) <= due:
                    k += 1
                    self.stats.skipped += 1

    # ------------------------------------------------------------------ Plant
    def advance(self, until: float) -> list[InputMessage]:
        """Wait for tick ``until`` (s since start), then hand over what arrived up to it.

        Raises:
            DeviceError: a device failed (stalled, unplugged); the loop must stop.
            ConfigurationError: called before :meth:`start`.
        """
        if self._t0 is None:
            raise ConfigurationError("start the live plant before advancing it")
        due = until + self.config.delivery_margin
        if self.config.pace:
            wait = due - self.now()
            if wait > 0:
                self._sleep(wait)
            else:
                self.stats.overruns += 1
        self.stats.max_lag = max(self.stats.max_lag, self.now() - until)
        if self._errors:
            raise self._errors[0]
        while True:
            try:
                name, msg = self._queue.get_nowait()
            except queue.Empty:
                break
            self.stats.received[name] = self.stats.received.get(name, 0) + 1
            # integer nanoseconds, as the log keeps it (bit-identical replay)
            t = round((msg.t - self._t0) * 1e9) / 1e9
            if t < 0.0:
                self.stats.before_start += 1
                continue
            self._pending.append(_as_logged(msg, t))
        out = [m for m in self._pending if m.t <= until]
        self._pending = [m for m in self._pending if m.t > until]
        for m in out:
            if isinstance(m, EncoderReading):
                self._newest_encoder = max(self._newest_encoder, m.t)
        self.stats.late += sum(1 for m in out if m.t <= self._last_until)
        self._last_until = until
        self._handed_over = self.now()
        return out

    def apply(self, command: WheelCommand) -> None:
        """Send the wheel set-points to the servo controller (held by its keep-alive)."""
        if self.actuator is None:
            return
        with self._port_lock():
            self.actuator.command(command)
        self.stats.commands += 1
        now = self.now()
        if math.isfinite(self._handed_over):
            self.stats.max_compute = max(self.stats.max_compute, now - self._handed_over)
        stats = self.stats
        stats.command_lag.append(now - command.t)
        if self._newest_encoder > -math.inf:
            stats.encoder_to_command.append(now - self._newest_encoder)
        for samples in (stats.command_lag, stats.encoder_to_command):
            if len(samples) > 100_000:
                del samples[:50_000]


def _as_logged(msg: InputMessage, t: float) -> InputMessage:
    """``msg`` restamped at run time ``t`` (s); a scan also rounded to what
    ``sensor_msgs/LaserScan`` (float32 fields) carries.

    The system then sees exactly what the log keeps, so a recorded live run replays
    bit-identically (the simulator rounds its scans the same way). One copy per message:
    each copy validates its fields again.
    """
    if not isinstance(msg, LaserScan):
        return dataclasses.replace(msg, t=t)

    def f32(v: float) -> float:
        return float(np.float32(v))

    return dataclasses.replace(
        msg,
        t=t,
        angle_min=f32(msg.angle_min),
        angle_increment=f32(msg.angle_increment),
        range_min=f32(msg.range_min),
        range_max=f32(msg.range_max),
        ranges=msg.ranges.astype(np.float32).astype(np.float64),
        scan_time=f32(msg.scan_time),
    )


def run_live(
    plant: LivePlant,
    system: GuideRobotSystem,
    duration: float,
    clock: ControlClock | None = None,
    hooks: LoopHooks | None = None,
) -> list[StepRecord]:
    """Start ``plant``, run the loop for ``duration`` s (wall clock; inf: until interrupted).

    The wheels are always stopped and the devices closed at the end.

    An interrupt (Ctrl-C) or a device error ends the run and propagates after that.
    """
    if not duration > 0:  # inf runs until interrupted
        raise ConfigurationError(f"duration must be positive, got {duration}")
    plant.start()
    try:
        clock = clock or ControlClock()
        return run_closed_loop(
            plant, system, duration, clock, hooks, ticks=plant.ticks(clock, duration)
        )
    finally:
        plant.close()


def device_configs(scenario: Any) -> dict[str, object]:
    """Driver configurations matching a scenario's robot and room.

    The StarGazer gets the scenario's landmark map (id → world pose) and the landmark
    camera's mount; the servo the robot's wheel-speed limit; the skeleton tracker the
    mounting transform of the skeleton camera relative to the lead base. Other drivers
    keep their defaults.

    Args:
        scenario: a :class:`~intelligent_lead.sim.scenario.Scenario`.
    """
    from intelligent_lead.io.drivers import StarGazerConfig
    from intelligent_lead.io.drivers.stargazer import LandmarkPose

    robot = scenario.robot
    camera = robot.mounts["landmark_camera"]
    return {
        **robot_device_configs(robot),
        "stargazer": StarGazerConfig(
            landmarks={lm.id: LandmarkPose(lm.x, lm.y, lm.yaw) for lm in scenario.landmarks},
            camera_mount=(camera.x, camera.y, camera.yaw),
        ),
    }


def robot_device_configs(robot: Any) -> dict[str, object]:
    """Driver configurations that depend on the robot file alone (servo, skeleton mount).

    Args:
        robot: a :class:`~intelligent_lead.sim.robot.RobotConfig`.
    """
    from intelligent_lead.io.drivers import ServoConfig, SkeletonSourceConfig
    from intelligent_lead.io.drivers.skeleton import camera_to_lead_base

    mount = camera_to_lead_base(
        robot.mounts["skeleton_camera"].matrix(), robot.mounts["lead_base"].matrix()
    )
    return {
        "servo": ServoConfig(max_wheel_speed=robot.max_wheel_speed),
        "skeleton": SkeletonSourceConfig.for_mount(mount),
    }
