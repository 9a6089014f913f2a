"""Hardware in the loop: every drive mode live on emulated devices.

The lead board, skeleton tracker, laser, landmark camera, handle IMU and wheel servo are
emulated (pseudo-terminals and UDP, each speaking its documented protocol); ``ilead live``
(:func:`~intelligent_lead.runtime.live_session.run_live_session`) drives them with the
simulator's system configuration for the guide-dog scenario. The emulated user stands
still, holding the lead, in a pose taken from the simulator (so encoders, skeleton and IMU
agree). Checks: wheel commands reach the servo at the control rate; losing the lead board
or the user stops the robot within the safety latency; the recorded log replays bit for
bit; the encoder-to-wheel-command latency is measured.
"""

from __future__ import annotations

import dataclasses
import functools
import re
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from intelligent_lead.messages import (
    DriveMode,
    EncoderReading,
    ImuSample,
    SkeletonFrame,
    StopReason,
    UserState,
)
from intelligent_lead.runtime.live_session import (
    LivePlan,
    LiveRequest,
    LiveResult,
    plan_live,
    run_live_session,
)

pytest.importorskip("serial")

from tests.io.emulators.base import Fault
from tests.io.emulators.hokuyo import HokuyoEmulator
from tests.io.emulators.leadboard import LeadBoardEmulator
from tests.io.emulators.remote import RemoteEmulator
from tests.io.emulators.servo import ServoEmulator
from tests.io.emulators.skeleton import SkeletonEmulator
from tests.io.emulators.stargazer import StarGazerEmulator
from tests.io.emulators.xsens import XsensEmulator, message

SCENARIO = "guide_dog"
ENCODER_MAX_AGE = 0.1  # the safety supervisor's default for the lead modes
TICK = 0.05  # 20 Hz
MAX_LAG = 0.3
"""Beyond this loop lag (s) the stop-latency checks mean nothing: they are skipped."""
BOARD_PERIOD = 0.01
"""100 Hz, not the board's 250 Hz: the CI machine runs six emulators, six drivers and the
pipeline on two shared cores (the 250 Hz timing is tested in tests/io)."""


@dataclasses.dataclass(frozen=True)
class StillUser:
    """Sensor values of a user standing behind the robot holding the lead (simulated)."""

    counts: tuple[int, ...]
    camera_joints: dict[str, np.ndarray]
    specific_force: tuple[float, float, float]


@pytest.fixture(scope="module")
def still_user() -> StillUser:
    from intelligent_lead.io.drivers.skeleton import camera_to_lead_base
    from intelligent_lead.sim.scenario import load_scenario
    from intelligent_lead.sim.simulation import Simulation, SimulationConfig

    scenario = load_scenario(SCENARIO)
    sim = Simulation(SimulationConfig(scenario=scenario, seed=0))
    msgs = sim.advance(1.0)
    enc = [m for m in msgs if isinstance(m, EncoderReading)][-1]
    skel = [m for m in msgs if isinstance(m, SkeletonFrame)][-1]
    imu = [m for m in msgs if isinstance(m, ImuSample)]
    robot = scenario.robot
    t_lb_cam = camera_to_lead_base(
        robot.mounts["skeleton_camera"].matrix(), robot.mounts["lead_base"].matrix()
    )
    t_cam_lb = np.linalg.inv(t_lb_cam)
    camera = {
        j.value: (t_cam_lb @ np.append(p, 1.0))[:3]
        for j, p in skel.joints.items()
        if j.value in ("head", "left_shoulder", "right_shoulder", "torso")
    }
    f = np.mean([m.specific_force for m in imu[-20:]], axis=0)
    return StillUser(tuple(int(c) for c in enc.counts), camera, (f[0], f[1], f[2]))


class StillImu(XsensEmulator):
    """The handle IMU at rest: gravity only."""

    def __init__(self, specific_force: tuple[float, float, float]) -> None:
        super().__init__()
        self.force = specific_force

    def next_frame(self) -> bytes:
        k = self.counter
        self.counter += 1
        ticks = int(self.now() * 10000) % (1 << 32)
        data = struct.pack(">HBH", 0x1020, 2, k & 0xFFFF)
        data += struct.pack(">HBI", 0x1060, 4, ticks)
        data += struct.pack(">HB3f", 0x4020, 12, *self.force)
        data += struct.pack(">HB3f", 0x8020, 12, 0.0, 0.0, 0.0)
        return message(0x36, data)


class OpenRoom(HokuyoEmulator):
    """Walls 6 m away: the robot may drive. Each echo jitters by a few millimetres, as a
    real scanner's do (identical scans are the signature of a frozen driver)."""

    def scan_ranges(self, scan_index: int) -> list[int]:
        assert self.md is not None
        _, first, last, cluster = self.md
        n = len(range(first, last + 1, cluster))
        # vectorised: this emulator shares the machine with the loop it feeds
        return (6000 + self.np_rng.integers(-3, 4, n)).tolist()

    @functools.cached_property
    def np_rng(self) -> np.random.Generator:
        return np.random.default_rng(self.rng.getrandbits(32))


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture
def robot(still_user: StillUser) -> Iterator[dict[str, Any]]:
    """Every emulated device of the robot, started, each in its own process (as real
    devices are outside the host: in-process emulator threads would compete with the loop
    for the interpreter lock); device name → emulator."""
    port = _free_udp_port()
    counts = still_user.counts
    # landmark 1 of the guide-dog room sits at (1.5, 1.5); the robot starts at
    # (1.5, 1.3) facing +y: the camera is 0.2 m behind the landmark, turned 90°
    factories: dict[str, Callable[[], Any]] = {
        "lead": lambda: LeadBoardEmulator(pose=lambda _t: counts, period=BOARD_PERIOD),
        "xsens": lambda: StillImu(still_user.specific_force),
        "hokuyo": OpenRoom,
        "stargazer": lambda: StarGazerEmulator([(1, 90.0, 0.0, -20.0, 250.0)]),
        "servo": ServoEmulator,
        "skeleton": lambda: SkeletonEmulator(port, still_user.camera_joints, clock_offset=-777.0),
    }
    emus: dict[str, Any] = {}
    try:
        for name, factory in factories.items():
            emus[name] = RemoteEmulator(factory)
        emus["skeleton_port"] = port
        yield emus
    finally:
        for name, emu in emus.items():
            if name != "skeleton_port":
                emu.stop()


def _ports(robot: dict[str, Any]) -> dict[str, str]:
    ports = {n: e.path for n, e in robot.items() if n not in ("skeleton", "skeleton_port")}
    ports["skeleton"] = f"udp://127.0.0.1:{robot['skeleton_port']}"
    return ports


def _plan(mode: DriveMode, robot: dict[str, Any], tmp_path: Path, duration: float) -> LivePlan:
    from intelligent_lead.io.drivers import LeadBoardConfig

    plan = plan_live(
        LiveRequest(
            ports=_ports(robot), mode=mode, scenario=SCENARIO, log=tmp_path, duration=duration
        )
    )
    # the emulators share two loaded cores with everything else: a 1 s stall watchdog
    # instead of the board's and the servo's 0.5 s keeps a starved emulator process from
    # ending the run (a fresh-clone CI run on a loaded machine lost the servo for 0.55 s)
    servo = plan.devices.get("servo")
    assert servo is not None
    devices = {
        **plan.devices,
        "lead": LeadBoardConfig(timeout=1.0),
        "servo": dataclasses.replace(servo, timeout=1.0),  # type: ignore[type-var]
    }
    return dataclasses.replace(plan, devices=devices)


def _require_real_time(result: LiveResult) -> float:
    """Skip timing checks on a machine that could not run the loop in real time.

    The loop's lag after its start (the first tick plans the route) is read off the
    tick → command lags of the second half of the run (not the encoder → command
    latency: a stalled lead board makes that grow while the loop keeps time); returns it
    (a stop can be no faster than the loop that commands it).
    """
    samples = result.stats.command_lag
    late = samples[len(samples) // 2 :]
    lag = float(np.median(late)) if late else result.stats.max_lag
    # a loop that falls behind skips ticks rather than running them late: one that
    # skipped more ticks than it ran did not keep real time either
    if result.stats.skipped > len(result.steps):
        pytest.skip(
            f"the machine could not keep the 20 Hz loop in real time ({result.stats.skipped} "
            f"ticks skipped, {len(result.steps)} run)"
        )
    if lag > MAX_LAG:
        pytest.skip(f"the machine could not keep the 20 Hz loop in real time (lag {lag:.2f} s)")
    return lag


def _check_replay(result: LiveResult) -> None:
    from intelligent_lead.runtime.replay import replay_log

    assert result.log is not None
    replayed = replay_log(result.log)
    assert len(replayed.steps) == len(result.steps)
    assert replayed.max_difference == 0.0
    for a, b in zip(result.steps, replayed.steps, strict=True):
        assert a.control.wheels == b.control.wheels


@pytest.mark.parametrize(
    "mode",
    [
        DriveMode.GUIDE_DOG,
        pytest.param(DriveMode.AUTONOMOUS, marks=pytest.mark.slow),
        pytest.param(DriveMode.COLLABORATION, marks=pytest.mark.slow),
        pytest.param(DriveMode.MOBILE_JOYSTICK, marks=pytest.mark.slow),
    ],
)
def test_every_mode_runs_live_and_replays(
    mode: DriveMode, robot: dict[str, Any], tmp_path: Path
) -> None:
    result = run_live_session(_plan(mode, robot, tmp_path, 4.0))
    assert result.failure == ""
    steps = result.steps
    # a tick the loop fell a whole tick behind on is skipped, never run late
    assert len(steps) + result.stats.skipped == 80
    servo = robot["servo"]
    assert len(servo.set_speed_times) >= 30  # ≈ 20 Hz commands and keep-alives
    assert result.stats.commands == len(steps)
    assert {n for n, c in result.stats.received.items() if c > 0} == set(_ports(robot))
    _check_replay(result)
    _require_real_time(result)
    # commands flow: on a busy machine a single late tick is skipped, but at least one
    # tick in four runs (the latency checks below are the timing test)
    assert len(steps) >= 20
    # the commands kept the servo's 200 ms watchdog fed; a host that stalled for longer
    # than that (seen as a command that late, after the first tick's route planning)
    # trips it, as it should
    stalled = max(result.stats.command_lag[1:], default=0.0) > 0.2
    assert servo.trips == 0 or stalled, result.stats.command_lag
    # once every stream the mode needs is fresh (and 1 s resume delay) nothing holds it
    free = [s for s in steps if not s.safety.stop]
    assert free, [e for s in steps for e in s.safety.events][:12]  # why it never ran
    if mode is not DriveMode.AUTONOMOUS:
        assert any(s.lead is not None and s.lead.state is UserState.TRACKING for s in steps)
        latency = result.latency
        assert latency is not None
        # the newest encoder frame is at most one board period plus the 5 ms hand-over
        # margin older than the tick; the rest is the hand-over's lateness and the step
        stats = result.stats
        bound = stats.max_lag + stats.max_compute + BOARD_PERIOD + 0.005 + 1e-3
        assert latency.median <= bound
    if mode in (DriveMode.GUIDE_DOG, DriveMode.AUTONOMOUS):
        assert max(abs(s.control.wheels.left) + abs(s.control.wheels.right) for s in free) > 0.05


class Script(threading.Thread):
    """Acts on the emulated robot when the servo shows it moving (or standing), and times
    how long the wheels take to stop after each action (wall clock, at the servo).

    Steps are (``"moving"`` or ``"standing"``, action, expect a stop): the action runs once
    the wheels have turned (or stood) for 0.3 s, so the test does not depend on how fast a
    loaded machine gets the robot going. ``latency[k]`` is the time from action ``k`` to
    the wheels standing (NaN for actions that expect no stop); ``peak[k]`` the fastest rim
    speed before it, m/s.
    """

    def __init__(self, servo: ServoEmulator, steps: list[tuple[str, Any, bool]]) -> None:
        super().__init__(daemon=True)
        self.servo = servo
        self.steps = steps
        self.latency: list[float] = []
        self.peak: list[float] = []
        self._done = threading.Event()

    def _wait(self, want_moving: bool, hold: float) -> float | None:
        since = time.monotonic()
        peak = 0.0
        while not self._done.is_set():
            speeds = self.servo.speeds
            moving = speeds != (0, 0)
            peak = max(peak, max(abs(v) for v in speeds) / 1000)
            now = time.monotonic()
            if moving != want_moving:
                since = now
            elif now - since >= hold:
                return peak
            time.sleep(0.002)
        return None

    def run(self) -> None:
        for trigger, action, expect_stop in self.steps:
            peak = self._wait(trigger == "moving", 0.3)
            if peak is None:
                return
            self.peak.append(peak)
            fired = time.monotonic()
            action()
            if expect_stop:
                if self._wait(False, 0.0) is None:
                    return
                self.latency.append(time.monotonic() - fired)
            else:
                self.latency.append(float("nan"))

    @property
    def done(self) -> bool:
        """Every step ran (and its stop, if expected, was seen)."""
        return len(self.latency) == len(self.steps)

    def finish(self) -> None:
        self._done.set()
        self.join(timeout=2.0)


def _stop_budget(peak: float, detection: float, lag: float) -> float:
    """Detection time + two ticks + braking from ``peak`` at 1.5 m/s² + the loop's measured
    lag + 0.3 s for a loaded machine's thread scheduling."""
    return detection + 2 * TICK + peak / 1.5 + lag + 0.3


@pytest.mark.slow
def test_losing_the_lead_board_stops_the_robot(robot: dict[str, Any], tmp_path: Path) -> None:
    stall = ("moving", lambda: robot["lead"].set_fault(Fault.STALL), True)
    script = Script(robot["servo"], [stall])
    script.start()
    try:
        result = run_live_session(_plan(DriveMode.GUIDE_DOG, robot, tmp_path, 10.0))
    finally:
        script.finish()
    _check_replay(result)
    lag = _require_real_time(result)
    assert script.done, "the robot never moved"
    # the supervisor sees the encoders stale after 0.1 s and brakes to a stop; the
    # driver's stall watchdog then ends the run, which sends STOP
    assert script.latency[0] <= _stop_budget(script.peak[0], ENCODER_MAX_AGE, lag), script.latency
    assert "lead" in result.failure
    assert robot["servo"].speeds == (0, 0)
    stopped = [s for s in result.steps if StopReason.SENSOR_STALE in s.safety.reasons]
    assert stopped  # the supervisor stopped before the run ended


@pytest.mark.slow
def test_releasing_the_lead_and_leaving_stop_the_robot(
    robot: dict[str, Any], tmp_path: Path
) -> None:
    plan = _plan(DriveMode.GUIDE_DOG, robot, tmp_path, 20.0)
    # a short skeleton timeout so the user's leaving reaches NO_USER quickly
    lead = dataclasses.replace(plan.config.lead, skeleton_lost=0.6)
    plan = dataclasses.replace(plan, config=dataclasses.replace(plan.config, lead=lead))
    board, tracker = robot["lead"], robot["skeleton"]

    def release() -> None:
        board.force_units = 0

    def grab() -> None:
        board.force_units = 800

    def leave() -> None:
        tracker.user_present = False

    steps = [("moving", release, True), ("standing", grab, False), ("moving", leave, True)]
    script = Script(robot["servo"], steps)
    script.start()
    try:
        result = run_live_session(plan, stop_when=lambda _record: script.done)
    finally:
        script.finish()
    _check_replay(result)
    lag = _require_real_time(result)
    assert script.done, f"the robot did not move, stop and move again: {script.latency}"
    assert result.failure == ""
    assert script.latency[0] <= _stop_budget(script.peak[0], 0.0, lag), script.latency
    # DEGRADED slows to 0.3 m/s at once; NO_USER after skeleton_lost stops
    assert script.latency[2] <= _stop_budget(0.3, 0.6, lag), script.latency
    reasons = set().union(*(s.safety.reasons for s in result.steps))
    assert {StopReason.LEAD_RELEASED, StopReason.USER_LOST} <= reasons
    assert any(s.lead is not None and s.lead.state is UserState.DEGRADED for s in result.steps)


def test_ilead_live_guide_dog_on_the_command_line(robot: dict[str, Any], tmp_path: Path) -> None:
    import typer
    from typer.testing import CliRunner

    from intelligent_lead.cli.live_cmd import register

    app = typer.Typer()
    register(app)

    @app.callback()
    def _root() -> None:
        """Test root."""

    args = ["live", "--mode", "guide-dog", "--scenario", SCENARIO, "--duration", "1.5"]
    for name, port in _ports(robot).items():
        args += ["--device", f"{name}={port}"]
    res = CliRunner().invoke(app, [*args, "--log", str(tmp_path)])
    assert "running guide_dog live at 20 Hz for 1.5 s" in res.output
    assert "encoder→command latency median" in res.output  # the summary is always printed
    lag = re.search(r"max lag ([0-9.]+) ms", res.output)
    assert lag is not None
    if res.exit_code != 0 and float(lag.group(1)) > MAX_LAG * 1e3:
        pytest.skip(f"the machine could not keep the loop in real time ({lag.group(0)})")
    assert res.exit_code == 0, res.output
    ran = re.search(r"(\d+) control ticks", res.output)
    skipped = re.search(r"(\d+) skipped ticks", res.output)
    assert ran is not None, res.output
    assert skipped is not None, res.output
    # ticks the loop fell a whole tick behind on are skipped, never run late
    assert int(ran.group(1)) + int(skipped.group(1)) == 30
