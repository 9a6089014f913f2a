"""Live plant: device threads, hand-over at the ticks, servo forwarding, mode checks.

The first tests use fake devices (the Device protocol) on a stepped host clock injected
into the plant (``tests/runtime/stepped.py``): pacing and hand-over are exact and take no
wall time. The last runs the whole loop in real time on the drivers against the protocol
emulators over pseudo-terminals, records it and replays the log bit for bit.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, DeviceError
from intelligent_lead.messages import (
    DriveMode,
    InputMessage,
    LaserScan,
    Source,
    WheelCommand,
)
from intelligent_lead.runtime.live import (
    DEVICE_SOURCES,
    LiveConfig,
    LivePlant,
    check_devices,
    required_sources,
    run_live,
)
from intelligent_lead.runtime.loop import ControlClock
from intelligent_lead.runtime.system import GuideRobotSystem, SystemConfig
from tests.runtime.stepped import SteppedClock, SteppedSource


class FakeServo(SteppedSource):
    """A message source that also takes commands; checks it is never entered twice."""

    def __init__(self, clock: SteppedClock) -> None:
        super().__init__(clock, period=1 / 64)
        self.commands: list[WheelCommand] = []
        self.stops = 0
        self._busy = threading.Lock()
        self.overlaps = 0

    def _enter(self) -> None:
        if not self._busy.acquire(blocking=False):
            self.overlaps += 1
            return
        time.sleep(0.0005)  # widen the window a second caller would hit
        self._busy.release()

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        self._enter()
        return super().poll(timeout)

    def command(self, command: WheelCommand) -> None:
        self._enter()
        self.commands.append(command)

    def stop(self) -> None:
        self.stops += 1


def stepped_plant(
    clock: SteppedClock,
    devices: dict[str, SteppedSource],
    actuator: FakeServo | None = None,
    config: LiveConfig | None = None,
) -> LivePlant:
    return LivePlant(devices, actuator, config, clock=clock, sleep=clock.sleep)


def test_hand_over_at_ticks_restamped_from_start() -> None:
    clock = SteppedClock(1000.0)
    period = 1 / 128  # binary fractions: production times and ticks add up exactly
    source = SteppedSource(clock, period=period, backlog=3)
    plant = stepped_plant(clock, {"servo": source})
    clock.advance(0.03)  # the backlog and the first three messages precede the start
    t0 = clock.now()
    plant.start()
    ticks = [k / 16 for k in range(1, 7)]
    batches = [plant.advance(t) for t in ticks]
    plant.close()
    margin = plant.config.delivery_margin
    # paced: each tick waits for the host clock to reach it plus the delivery margin
    assert clock.slept == pytest.approx([ticks[0] + margin] + [1 / 16] * 5)
    assert plant.now() == pytest.approx(ticks[-1] + margin)
    assert source.closed
    # each tick hands over exactly what was produced since the last one, restamped from
    # the start; what arrived within the margin past a tick waits for the next
    produced = [1000.0 + j * period for j in range(1, 100)]
    stamps = [round((p - t0) * 1e9) / 1e9 for p in produced]
    previous = 0.0
    for tick, batch in zip(ticks, batches, strict=True):
        assert [m.t for m in batch] == [t for t in stamps if previous < t <= tick]
        previous = tick
    assert plant.stats.before_start == 3 + 3
    assert plant.stats.received["servo"] == 3 + 3 + sum(1 for t in stamps if 0 < t <= 0.38)
    assert (plant.stats.late, plant.stats.overruns) == (0, 0)
    assert plant.stats.max_lag == pytest.approx(margin)


def test_unpaced_plant_does_not_wait() -> None:
    clock = SteppedClock()
    plant = stepped_plant(clock, {}, config=LiveConfig(pace=False))
    plant.start()
    assert plant.advance(100.0) == []
    assert clock.slept == []
    assert plant.stats.overruns == 0
    plant.close()


def test_overrun_is_counted_not_waited() -> None:
    clock = SteppedClock()
    plant = stepped_plant(clock, {})
    plant.start()
    plant.advance(0.05)
    clock.advance(0.2)  # the loop's compute took four ticks
    plant.advance(0.1)
    assert clock.slept == pytest.approx([0.055])
    assert plant.stats.overruns == 1
    assert plant.stats.max_lag == pytest.approx(0.155)
    plant.close()


def test_a_loop_behind_the_clock_skips_to_the_newest_tick() -> None:
    clock = SteppedClock()
    plant = stepped_plant(clock, {})
    control = ControlClock(20.0)
    plant.start()
    ticks = plant.ticks(control, 1.0)
    first = next(ticks)
    plant.advance(first)  # paced: the host clock is at 0.055 s
    clock.advance(0.22)  # that tick's compute took 0.22 s: 0.275 s
    # ticks 2, 3 and 4 (0.10-0.20 s) are long past: the loop goes on at 0.25 s, the
    # newest tick due, instead of running them late on stale data
    assert next(ticks) == control.tick(5)
    assert plant.stats.skipped == 3
    plant.advance(control.tick(5))
    assert plant.stats.overruns == 1
    # back on time: no more skipping
    assert next(ticks) == control.tick(6)
    assert plant.stats.skipped == 3
    # so late that the run's time is up: its last tick still runs, and nothing beyond it
    clock.advance(5.0)
    assert list(ticks) == [control.tick(20)]
    assert plant.stats.skipped == 3 + 13
    plant.close()


def test_an_unpaced_plant_runs_every_tick() -> None:
    clock = SteppedClock()
    plant = stepped_plant(clock, {}, config=LiveConfig(pace=False))
    control = ControlClock(20.0)
    plant.start()
    clock.advance(10.0)
    assert list(plant.ticks(control, 0.5)) == list(control.ticks(0.5))
    assert plant.stats.skipped == 0
    plant.close()


def test_servo_commands_and_polls_never_overlap() -> None:
    clock = SteppedClock()
    servo = FakeServo(clock)
    plant = stepped_plant(clock, {"servo": servo}, servo)
    plant.start()
    received = 0
    for k in range(1, 11):
        received += len(plant.advance(k / 32))
        plant.apply(WheelCommand(t=k / 32, left=0.1 * k, right=0.0))
    plant.close()
    assert servo.overlaps == 0
    assert [c.left for c in servo.commands] == pytest.approx([0.1 * k for k in range(1, 11)])
    assert servo.stops == 1  # close() stops the wheels
    assert plant.stats.commands == 10
    assert received == 20  # 64 Hz for 10/32 s, every one handed over at its tick
    assert servo.polls > 10


class SelfLockingServo(FakeServo):
    """A driver that serialises its own port: its poll blocks until a command arrives."""

    commands_while_reading = True

    def __init__(self, clock: SteppedClock) -> None:
        super().__init__(clock)
        self.polling = threading.Event()
        self.commanded = threading.Event()
        self.commanded_during_poll = False

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        self.polling.set()
        if not self.commanded.is_set():
            self.commanded_during_poll = self.commanded.wait(2.0)
        time.sleep(0.001)
        return []

    def command(self, command: WheelCommand) -> None:
        self.commands.append(command)
        self.commanded.set()


def test_a_self_locking_servo_is_commanded_while_its_poll_blocks() -> None:
    clock = SteppedClock()
    servo = SelfLockingServo(clock)
    plant = stepped_plant(clock, {"servo": servo}, servo)
    plant.start()
    assert servo.polling.wait(2.0)
    plant.apply(WheelCommand(t=0.05, left=0.2, right=0.2))
    plant.close()
    # a plant holding its port lock through the poll would have kept the command out
    assert servo.commanded_during_poll
    assert [c.left for c in servo.commands] == [0.2]


def test_each_command_records_how_late_the_loop_acted() -> None:
    clock = SteppedClock()
    servo = FakeServo(clock)
    plant = stepped_plant(clock, {"servo": servo}, servo)
    plant.start()
    margin = plant.config.delivery_margin
    plant.advance(1 / 32)  # paced: the host clock is at the tick plus the margin
    clock.advance(1 / 64)  # the step took 1/64 s
    plant.apply(WheelCommand(t=1 / 32, left=0.0, right=0.0))
    plant.close()
    assert plant.stats.command_lag == pytest.approx([margin + 1 / 64])
    assert plant.stats.max_compute == pytest.approx(1 / 64)
    # the newest odometry (the only stream here) says nothing of encoders
    assert plant.stats.encoder_to_command == []


def test_device_failure_stops_the_run_and_the_wheels() -> None:
    clock = SteppedClock()
    servo = FakeServo(clock)
    flaky = SteppedSource(clock, period=0.01, fail_after=0.2)
    config = SystemConfig(mode=DriveMode.MOBILE_JOYSTICK)
    plant = stepped_plant(clock, {"servo": servo, "laser": flaky}, servo)
    with pytest.raises(DeviceError, match="cable pulled"):
        run_live(plant, GuideRobotSystem(config), 5.0)
    assert servo.stops >= 1
    assert flaky.closed
    assert servo.closed
    # the laser fails at the poll after 0.2 s (tick 0.20 + margin): ticks 0.05-0.15
    # commanded the wheels, the fourth tick raised
    assert len(servo.commands) == 3


def test_advance_needs_start_and_start_is_once() -> None:
    plant = LivePlant({}, None)
    with pytest.raises(ConfigurationError, match="start"):
        plant.advance(0.05)
    plant.start()
    with pytest.raises(ConfigurationError, match="once"):
        plant.start()
    plant.close()
    plant.close()  # idempotent


def test_scans_are_rounded_to_what_the_log_keeps() -> None:
    class Laser(SteppedSource):
        def make(self, t: float) -> InputMessage:
            return LaserScan(
                t=t,
                angle_min=-2.356194490192345,
                angle_increment=math.radians(0.25),
                range_min=0.023,
                range_max=30.0,
                ranges=np.array([0.523, 1.001, math.inf]),
            )

    clock = SteppedClock()
    plant = stepped_plant(clock, {"hokuyo": Laser(clock, period=0.025)})
    plant.start()
    scans = [m for m in plant.advance(0.05) if isinstance(m, LaserScan)]
    plant.close()
    assert len(scans) == 2  # 40 Hz for 50 ms
    scan = scans[0]
    np.testing.assert_array_equal(
        scan.ranges, np.array([0.523, 1.001, np.inf], np.float32).astype(float)
    )
    assert scan.angle_increment == float(np.float32(math.radians(0.25)))
    assert scan.range_min == float(np.float32(0.023))


@pytest.mark.parametrize(
    ("mode", "devices", "missing"),
    [
        (DriveMode.AUTONOMOUS, ["hokuyo", "stargazer"], "wheel servo"),
        (DriveMode.AUTONOMOUS, ["servo", "stargazer"], "laser (--device hokuyo=PORT)"),
        (DriveMode.AUTONOMOUS, ["servo", "hokuyo"], "landmark (--device stargazer=PORT)"),
        (DriveMode.MOBILE_JOYSTICK, ["servo", "hokuyo"], "encoders (--device lead=PORT)"),
        (DriveMode.GUIDE_DOG, ["servo", "hokuyo", "stargazer", "xsens"], "skeleton"),
    ],
)
def test_missing_devices_are_refused_before_start(
    mode: DriveMode, devices: list[str], missing: str
) -> None:
    waypoints = ((1.0, 1.0),)
    config = SystemConfig(mode=mode, waypoints=waypoints)
    with pytest.raises(ConfigurationError, match=f"mode {mode.value} cannot run live") as info:
        check_devices(config, devices)
    assert missing in str(info.value)


def test_autonomous_mode_runs_on_the_four_drivers() -> None:
    config = SystemConfig(mode=DriveMode.AUTONOMOUS, waypoints=((1.0, 1.0),))
    check_devices(config, ["servo", "hokuyo", "stargazer"])
    assert required_sources(config) == {Source.LASER, Source.ODOMETRY, Source.LANDMARK}
    custom = {**DEVICE_SOURCES, "arm": frozenset({Source.ENCODERS, Source.SKELETON})}
    joystick = SystemConfig(mode=DriveMode.MOBILE_JOYSTICK)
    check_devices(joystick, ["servo", "hokuyo", "xsens", "arm"], custom)


# --------------------------------------------------------------------------- emulators
@pytest.fixture
def emulators() -> Iterator[dict[str, object]]:
    pytest.importorskip("serial")
    from tests.io.emulators.hokuyo import HokuyoEmulator
    from tests.io.emulators.servo import ServoEmulator
    from tests.io.emulators.stargazer import StarGazerEmulator
    from tests.io.emulators.xsens import XsensEmulator

    emus: dict[str, object] = {
        "hokuyo": HokuyoEmulator().start(),
        "stargazer": StarGazerEmulator([(1, 90.0, 50.0, 20.0, 250.0)]).start(),
        "xsens": XsensEmulator().start(),
        "servo": ServoEmulator().start(),
    }
    try:
        yield emus
    finally:
        for emu in emus.values():
            emu.stop()  # type: ignore[attr-defined]


@pytest.mark.slow
def test_live_run_on_emulated_devices_records_and_replays_exactly(
    emulators: dict[str, object], tmp_path: Path
) -> None:
    from intelligent_lead.io.bag import LogReader, LogWriter
    from intelligent_lead.io.drivers import StarGazerConfig, open_device
    from intelligent_lead.io.drivers.stargazer import LandmarkPose
    from intelligent_lead.runtime.replay import (
        RunMetadata,
        RunRecorder,
        replay_log,
        write_run_metadata,
    )

    configs = {"stargazer": StarGazerConfig(landmarks={1: LandmarkPose(1.0, 1.0, 0.0)})}
    devices = {}
    try:
        for name, emu in emulators.items():
            devices[name] = open_device(name, emu.path, configs.get(name))  # type: ignore[attr-defined]
    except DeviceError:
        for device in devices.values():
            device.close()
        raise
    config = SystemConfig(mode=DriveMode.AUTONOMOUS, waypoints=((3.0, 1.5),))
    check_devices(config, devices)
    servo = devices["servo"]
    plant = LivePlant(devices, servo)  # type: ignore[arg-type]
    clock = ControlClock(20.0)
    log = tmp_path / "log"
    with LogWriter(log) as writer:
        write_run_metadata(writer, RunMetadata(config=config, source="live"))
        recorder = RunRecorder(writer, clock)
        steps = run_live(
            plant, GuideRobotSystem(config, recorder.sink), 1.5, clock, recorder.hooks()
        )
    # a tick the loop fell a whole tick behind on is skipped (the first one plans the
    # route and warms the caches), never run late
    assert len(steps) + plant.stats.skipped == 30
    assert len(steps) >= 10
    received = plant.stats.received
    # nominal 60 scans, 150 IMU samples, 30 fixes, 75 odometry frames; a loaded machine
    # delays some past the end
    assert received["hokuyo"] >= 20
    assert received["xsens"] >= 50
    assert received["stargazer"] >= 10
    assert received["servo"] >= 25
    emu = emulators["servo"]
    assert len(emu.set_speed_times) >= 20  # type: ignore[attr-defined]
    assert emu.trips == 0  # type: ignore[attr-defined]  # commands kept the watchdog fed
    assert emu.stops >= 2  # type: ignore[attr-defined]  # one at start-up, one at close
    assert plant.stats.commands == len(steps)
    assert any(s.pose is not None for s in steps)
    # the recorded live run replays bit for bit
    counts = {s.topic: s.count for s in LogReader(log).info().topics}
    assert {"/scan", "/landmark/fix", "/lead/imu", "/odom/wheels", "/wheel_cmd"} <= set(counts)
    result = replay_log(log)
    assert [s.t for s in result.steps] == [s.t for s in steps]  # at the ticks that ran
    assert {"wheel_left", "linear"} <= set(result.compared)
    assert result.max_difference == 0.0
    for a, b in zip(steps, result.steps, strict=True):
        assert a.control.wheels == b.control.wheels
        assert a.pose == b.pose
