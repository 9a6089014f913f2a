"""Live plant: device threads, hand-over at the ticks, servo forwarding, mode checks.

The first tests use fake devices (the Device protocol); the last runs the whole loop on
the drivers against helper H's protocol emulators over pseudo-terminals, records it and
replays the log bit for bit.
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
    WheelOdometry,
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


class FakeSource:
    """Produces one message per ``period`` s of the monotonic clock, stamped at production."""

    def __init__(self, period: float = 0.01, fail_after: float = 0.0, backlog: int = 0) -> None:
        self.period = period
        self.fail_after = fail_after
        self.closed = False
        self.polls = 0
        self.created = time.monotonic()
        self._next = self.created
        self._backlog: list[InputMessage] = [
            WheelOdometry(t=self.created, left=0.0, right=0.0)
        ] * backlog
        """Decoded during the start-up handshake, before the run started."""

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        self.polls += 1
        if self.fail_after and time.monotonic() - self.created > self.fail_after:
            raise DeviceError("fake: cable pulled")
        if self._backlog:
            backlog, self._backlog = self._backlog, []
            return backlog
        now = time.monotonic()
        if now - self._next > self.period:
            self._next = now  # no catch-up burst
        if now < self._next:
            time.sleep(min(self._next - now, timeout or 0.0))
            return []
        self._next += self.period
        out: list[InputMessage] = [WheelOdometry(t=time.monotonic(), left=0.1, right=0.2)]
        return out

    def close(self) -> None:
        self.closed = True


class FakeServo(FakeSource):
    """A message source that also takes commands; checks it is never entered twice."""

    def __init__(self) -> None:
        super().__init__(period=0.02)
        self.commands: list[WheelCommand] = []
        self.stops = 0
        self._busy = threading.Lock()
        self.overlaps = 0

    def _enter(self) -> None:
        if not self._busy.acquire(blocking=False):
            self.overlaps += 1
            return
        time.sleep(0.0005)
        self._busy.release()

    def poll(self, timeout: float | None = None) -> list[InputMessage]:
        self._enter()
        return super().poll(timeout)

    def command(self, command: WheelCommand) -> None:
        self._enter()
        self.commands.append(command)

    def stop(self) -> None:
        self.stops += 1


def test_hand_over_at_ticks_restamped_from_start() -> None:
    source = FakeSource(period=0.01, backlog=3)
    plant = LivePlant({"servo": source}, None)
    time.sleep(0.03)  # the backlog is stamped before the start: dropped
    t0 = time.monotonic()
    plant.start()
    batches = [plant.advance(k * 0.05) for k in range(1, 7)]
    elapsed = time.monotonic() - t0
    plant.close()
    # paced to the wall clock: the last tick (0.3 s) is not handed over before 0.3 s from
    # the start, less the 5 ms delivery margin (slack for a loaded machine's timer: 25 ms)
    assert elapsed >= 0.3 - 0.005 - 0.025
    assert source.closed
    previous = 0.0
    for k, batch in enumerate(batches, start=1):
        for msg in batch:
            assert previous <= msg.t <= k * 0.05  # stamped ≤ the tick, on the run's clock
            previous = msg.t
    count = sum(len(b) for b in batches)
    assert 10 <= count <= 32  # ≈ 100 Hz over 0.3 s (fewer on a loaded machine)
    assert plant.stats.received["servo"] >= count
    assert plant.stats.before_start == 3


def test_unpaced_plant_does_not_wait() -> None:
    plant = LivePlant({}, None, LiveConfig(pace=False))
    plant.start()
    t0 = time.monotonic()
    assert plant.advance(100.0) == []
    assert time.monotonic() - t0 < 0.5
    plant.close()


def test_servo_commands_and_polls_never_overlap() -> None:
    servo = FakeServo()
    plant = LivePlant({"servo": servo}, servo)
    plant.start()
    for k in range(1, 11):
        plant.advance(k * 0.02)
        plant.apply(WheelCommand(t=k * 0.02, left=0.1 * k, right=0.0))
    plant.close()
    assert servo.overlaps == 0
    assert [c.left for c in servo.commands] == pytest.approx([0.1 * k for k in range(1, 11)])
    assert servo.stops == 1  # close() stops the wheels
    assert plant.stats.commands == 10
    assert servo.polls > 10


def test_device_failure_stops_the_run_and_the_wheels() -> None:
    servo = FakeServo()
    flaky = FakeSource(period=0.01, fail_after=0.2)
    config = SystemConfig(mode=DriveMode.MOBILE_JOYSTICK)
    plant = LivePlant({"servo": servo, "laser": flaky}, servo)
    with pytest.raises(DeviceError, match="cable pulled"):
        run_live(plant, GuideRobotSystem(config), 5.0)
    assert servo.stops >= 1
    assert flaky.closed
    assert servo.closed
    assert 0 < len(servo.commands) < 20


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
    class Laser(FakeSource):
        def poll(self, timeout: float | None = None) -> list[InputMessage]:
            time.sleep(0.005)
            return [
                LaserScan(
                    t=time.monotonic(),
                    angle_min=-2.356194490192345,
                    angle_increment=math.radians(0.25),
                    range_min=0.023,
                    range_max=30.0,
                    ranges=np.array([0.523, 1.001, math.inf]),
                )
            ]

    plant = LivePlant({"hokuyo": Laser()}, None)
    plant.start()
    scans = [m for m in plant.advance(0.05) if isinstance(m, LaserScan)]
    plant.close()
    assert scans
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
    assert len(steps) == 30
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
    assert plant.stats.commands == 30
    assert any(s.pose is not None for s in steps)
    # the recorded live run replays bit for bit
    counts = {s.topic: s.count for s in LogReader(log).info().topics}
    assert {"/scan", "/landmark/fix", "/lead/imu", "/odom/wheels", "/wheel_cmd"} <= set(counts)
    result = replay_log(log)
    assert len(result.steps) == 30
    assert {"wheel_left", "linear"} <= set(result.compared)
    assert result.max_difference == 0.0
    for a, b in zip(steps, result.steps, strict=True):
        assert a.control.wheels == b.control.wheels
        assert a.pose == b.pose
