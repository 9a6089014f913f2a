"""StarGazer: frame decoding, resync, fuzzing, pose conversion, live emulator."""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Iterator

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers import (
    ManualClock,
    StarGazerConfig,
    StarGazerDriver,
    open_device,
)
from intelligent_lead.io.drivers.stargazer import (
    LandmarkPose,
    StarGazerAck,
    StarGazerDeadZone,
    StarGazerDecoder,
    StarGazerParameter,
    StarGazerPose,
    camera_fix_to_base_pose,
    encode_command,
)
from intelligent_lead.messages import LandmarkFix
from tests.io.emulators.base import Fault, poll_repeatedly
from tests.io.emulators.stargazer import StarGazerEmulator, pose_frame


def test_decode_each_frame_kind() -> None:
    d = StarGazerDecoder()
    out = d.feed(b"~^I2320|+12.34|-56.78|+90.12|210.00`~*DeadZone`~!CalcStart`~$MarkType|HLD1L`")
    assert out == [
        StarGazerPose(2320, 12.34, -56.78, 90.12, 210.0),
        StarGazerDeadZone(),
        StarGazerAck("CalcStart"),
        StarGazerParameter("MarkType", "HLD1L"),
    ]
    assert d.stats.frames_ok == 4
    assert d.stats.dropped == 0


def test_encode_command() -> None:
    assert encode_command("#", "CalcStart") == b"~#CalcStart`"
    assert encode_command("@", "MarkType") == b"~@MarkType`"
    with pytest.raises(DeviceError):
        encode_command("#", "Bad`Name")


def test_truncated_malformed_and_garbage_are_counted() -> None:
    d = StarGazerDecoder()
    good = pose_frame(7, 1.0, 2.0, 3.0, 200.0)
    out = d.feed(b"xx" + good[:10] + good + b"~^I7|nan|1|2|3`" + good)
    assert len(out) == 2
    s = d.stats
    assert (s.resyncs, s.truncated, s.malformed) == (1, 1, 1)
    assert s.bytes_discarded == 2 + 10 + len(b"~^I7|nan|1|2|3`")


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=2000))
def test_fuzz_random_bytes_never_raise(data: bytes) -> None:
    d = StarGazerDecoder()
    d.feed(data)
    assert d.stats.bytes_discarded <= len(data)


def test_fuzz_garbage_between_frames_recovers_every_frame() -> None:
    rng = random.Random(3)
    poses = [
        (
            rng.randrange(1, 9999),
            rng.uniform(-180, 180),
            rng.uniform(-300, 300),
            rng.uniform(-300, 300),
            rng.uniform(150, 400),
        )
        for _ in range(200)
    ]
    # garbage never contains '`' right after a '~'-less run, but may contain '~'
    stream = b"".join(
        bytes(rng.randrange(256) for _ in range(rng.randrange(0, 30))) + pose_frame(*p)
        for p in poses
    )
    d = StarGazerDecoder()
    got = []
    for i in range(0, len(stream), 17):
        got += d.feed(stream[i : i + 17])
    fixes = [f for f in got if isinstance(f, StarGazerPose)]
    assert [f.landmark_id for f in fixes[-len(poses) :]] == [p[0] for p in poses]
    for f, p in zip(fixes[-len(poses) :], poses, strict=True):
        assert f.angle_deg == pytest.approx(p[1], abs=0.005)  # 2 decimals printed
        assert f.x_cm == pytest.approx(p[2], abs=0.005)


def test_pose_conversion_closed_form() -> None:
    # landmark at (2, 3) rotated 90°; camera 1 m along the landmark's x, heading 0 in it →
    # camera in world at (2, 4) heading 90°; camera mounted 0.2 m ahead of the base
    fix = StarGazerPose(1, 0.0, 100.0, 0.0, 250.0)
    x, y, yaw = camera_fix_to_base_pose(fix, LandmarkPose(2.0, 3.0, math.pi / 2), (0.2, 0.0, 0.0))
    assert (x, y, yaw) == pytest.approx((2.0, 3.8, math.pi / 2))


@given(
    st.floats(-179, 179),
    st.floats(-300, 300),
    st.floats(-300, 300),
    st.floats(-math.pi, math.pi),
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    st.floats(-math.pi, math.pi),
)
def test_pose_conversion_round_trip(
    angle: float, fx: float, fy: float, lyaw: float, mx: float, my: float, myaw: float
) -> None:
    """Re-applying the mount to the base pose gives the camera pose from the landmark."""
    lm = LandmarkPose(1.0, -2.0, lyaw)
    x, y, yaw = camera_fix_to_base_pose(StarGazerPose(1, angle, fx, fy, 200.0), lm, (mx, my, myaw))
    cam_x = x + math.cos(yaw) * mx - math.sin(yaw) * my
    cam_y = y + math.sin(yaw) * mx + math.cos(yaw) * my
    c, s = math.cos(lm.yaw), math.sin(lm.yaw)
    assert cam_x == pytest.approx(lm.x + c * fx / 100 - s * fy / 100, abs=1e-9)
    assert cam_y == pytest.approx(lm.y + s * fx / 100 + c * fy / 100, abs=1e-9)
    d = math.remainder(yaw + myaw - lm.yaw - math.radians(angle), 2 * math.pi)
    assert abs(d) < 1e-9
    assert -math.pi < yaw <= math.pi


POSES = [(11, 30.0, 120.0, -40.0, 250.0), (12, -90.0, 0.0, 55.5, 250.0), (99, 0.0, 0.0, 0.0, 250.0)]
CONFIG = StarGazerConfig(
    landmarks={11: LandmarkPose(1.0, 1.0, 0.0), 12: LandmarkPose(4.0, 1.0, math.pi)},
    camera_mount=(0.1, 0.0, 0.0),
    parameters=(("MarkType", "HLD1L"),),
    timeout=0.4,
)


@pytest.fixture
def emulator() -> Iterator[StarGazerEmulator]:
    emu = StarGazerEmulator(POSES, dead_every=4).start()
    try:
        yield emu
    finally:
        emu.stop()


def collect(driver: StarGazerDriver, n: int) -> list[LandmarkFix]:
    out: list[LandmarkFix] = []
    while len(out) < n:
        for msg in driver.poll(0.5):
            assert isinstance(msg, LandmarkFix)
            out.append(msg)
    return out


def test_live_fixes_match_emulator(emulator: StarGazerEmulator) -> None:
    with open_device("stargazer", emulator.path, CONFIG) as driver:
        assert isinstance(driver, StarGazerDriver)
        assert emulator.parameters["MarkType"] == "HLD1L"
        fixes = collect(driver, 6)
        assert driver.no_fix_count >= 1
        assert driver.unknown_landmark_count >= 1  # id 99 is not in the map
    for fix in fixes:
        pose = next(p for p in POSES if p[0] == fix.landmark_id)
        expected = camera_fix_to_base_pose(
            StarGazerPose(*pose), CONFIG.landmarks[pose[0]], CONFIG.camera_mount
        )
        assert (fix.x, fix.y, fix.yaw) == pytest.approx(expected)
    assert all(b.t > a.t for a, b in itertools.pairwise(fixes))


def test_read_parameter(emulator: StarGazerEmulator) -> None:
    with open_device("stargazer", emulator.path, CONFIG) as driver:
        assert isinstance(driver, StarGazerDriver)
        assert driver.read_parameter("MarkMode") == "Alone"


@pytest.mark.parametrize("fault", [Fault.CORRUPT, Fault.TRUNCATE, Fault.GARBAGE])
def test_live_faults_counted(emulator: StarGazerEmulator, fault: Fault) -> None:
    with open_device("stargazer", emulator.path, CONFIG) as driver:
        collect(driver, 1)
        emulator.set_fault(fault, frames=3)
        collect(driver, 4)
        stats = driver.stats
    if fault is Fault.CORRUPT:
        assert stats.malformed == 3  # no checksum in this protocol: a bad field
    elif fault is Fault.TRUNCATE:
        assert stats.truncated == 3
    else:
        assert stats.bytes_discarded > 0


def test_stall_raises_at_the_timeout() -> None:
    clock = ManualClock(100.0)
    emulator = StarGazerEmulator(POSES, dead_every=4, clock=clock)
    with open_device("stargazer", emulator.port(CONFIG.read_timeout), CONFIG, clock) as driver:
        collect(driver, 1)
        last = clock.now()
        emulator.set_fault(Fault.STALL)
        with pytest.raises(DeviceError, match="no valid data"):
            poll_repeatedly(driver)
        # detected on the first read after the timeout has passed
        assert CONFIG.timeout < clock.now() - last <= CONFIG.timeout + CONFIG.read_timeout + 1e-9


def test_live_unplug_raises(emulator: StarGazerEmulator) -> None:
    with open_device("stargazer", emulator.path, CONFIG) as driver:
        collect(driver, 1)
        emulator.set_fault(Fault.UNPLUG)
        with pytest.raises(DeviceError):
            poll_repeatedly(driver)


def test_no_ack_raises() -> None:
    emu = StarGazerEmulator(POSES)
    emu.set_fault(Fault.STALL)
    emu.start()
    try:
        with pytest.raises(DeviceError, match="no acknowledgement of ~#CalcStop"):
            open_device("stargazer", emu.path, StarGazerConfig(timeout=0.2))
    finally:
        emu.stop()
