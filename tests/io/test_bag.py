"""Round trips through the ROS 2 MCAP log, crash recovery, and the file's format rules."""

from __future__ import annotations

import math
import os
import shutil
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import LogFormatError
from intelligent_lead.io.bag import LogReader, LogWriter
from intelligent_lead.io.ros_convert import HistogramRecord
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    GateReason,
    GpsFix,
    ImuSample,
    Joint,
    LandmarkFix,
    LaserScan,
    LeadOutput,
    Pose2D,
    SafetyEvent,
    SkeletonFrame,
    Source,
    StopReason,
    TrimPressed,
    UserState,
    VelocityCommand,
    WheelCommand,
    WheelOdometry,
)


def _messages() -> list[object]:
    ranges = np.float32(np.linspace(0.2, 29.0, 1081)).astype(np.float64)
    ranges[::7] = np.inf
    return [
        EncoderReading(t=0.004, counts=np.array([0, 1, 2047, 2048, 4095, 7, 100, 3000])),
        ImuSample(
            t=0.01,
            angular_velocity=np.array([0.1, -0.2, 0.3]),
            specific_force=np.array([0.0, 0.1, 9.8]),
        ),
        SkeletonFrame(
            t=0.033,
            joints={
                Joint.HEAD: np.array([0.0, -1.0, 1.7]),
                Joint.TORSO: np.array([0.1, -0.9, 1.1]),
            },
        ),
        ForceReading(t=0.04, force=12.5, attached=True),
        TrimPressed(t=0.05),
        # sensor_msgs/LaserScan is float32: values a scanner can report survive exactly.
        LaserScan(
            t=0.025,
            angle_min=float(np.float32(-2.356)),
            angle_increment=float(np.float32(math.radians(0.25))),
            range_min=float(np.float32(0.1)),
            range_max=30.0,
            ranges=ranges,
            scan_time=float(np.float32(0.025)),
        ),
        LandmarkFix(t=0.1, x=1.5, y=1.3, yaw=0.3, landmark_id=17),
        WheelOdometry(t=0.02, left=0.3, right=0.31),
        GpsFix(
            t=1.0,
            latitude=0.65,
            longitude=2.2,
            height=50.0,
            velocity_ned=np.array([1.0, 0.0, 0.0]),
            dop=1.2,
        ),
        LeadOutput(
            t=0.1,
            user_distance=0.8,
            speed_command=0.01,
            turn_command=-0.05,
            gate_open=True,
            reason=GateReason.OPEN,
            state=UserState.TRACKING,
            theta_v=0.2,
            theta_h=1.5,
            theta_e=2.9,
            shoulder_wrist=0.55,
            fresh=frozenset({Source.IMU, Source.SKELETON}),
        ),
        VelocityCommand(t=0.1, linear=0.4, angular=-0.1),
        WheelCommand(t=0.1, left=0.35, right=0.45),
        SafetyEvent(t=0.2, reason=StopReason.USER_LOST, active=True, detail="no O_D for 1.0 s"),
        Pose2D(t=0.1, x=1.0, y=2.0, yaw=-0.7),
        HistogramRecord(
            t=0.1,
            sector_width=math.radians(5),
            primary=np.arange(72.0),
            binary=np.zeros(72, np.uint8),
            masked=np.ones(72, np.uint8),
            candidates=np.array([0.1, 0.2]),
            direction=0.1,
            speed_factor=0.5,
        ),
    ]


def _fields(value: object) -> dict[str, object]:
    return {k: getattr(value, k) for k in value.__dataclass_fields__}  # type: ignore[attr-defined]


@pytest.mark.parametrize("prepared", [False, True])
def test_every_message_type_round_trips(tmp_path: Path, prepared: bool) -> None:
    written = _messages()
    with LogWriter(tmp_path / "log") as writer:
        if prepared:  # serialisers built ahead (a live run): same bytes, no extra topics
            writer.prepare()
        for msg in sorted(written, key=lambda m: m.t):  # type: ignore[attr-defined]
            writer.write(msg)
    reader = LogReader(tmp_path / "log")
    assert not reader.truncated
    read = {type(r.value): r.value for r in reader.messages()}
    assert set(read) == {type(m) for m in written}
    for msg in written:
        got = read[type(msg)]
        for name, want in _fields(msg).items():
            have = getattr(got, name)
            if isinstance(want, np.ndarray):
                np.testing.assert_array_equal(have, want)
            elif isinstance(want, float) and math.isnan(want):
                assert math.isnan(have)
            elif isinstance(want, float):
                assert have == pytest.approx(want, abs=1e-12), name
            elif isinstance(want, dict):
                assert set(want) == set(have)
                for k in want:
                    np.testing.assert_array_equal(have[k], want[k])
            else:
                assert have == want, name


def test_a_stranger_reads_the_bag_with_rosbags_alone(tmp_path: Path) -> None:
    from rosbags.highlevel import AnyReader

    with LogWriter(tmp_path / "log") as writer:
        for msg in sorted(_messages(), key=lambda m: m.t):  # type: ignore[attr-defined]
            writer.write(msg)
    with AnyReader([tmp_path / "log"]) as reader:
        types = {c.topic: c.msgtype for c in reader.connections}
        assert types["/scan"] == "sensor_msgs/msg/LaserScan"
        assert types["/lead/imu"] == "sensor_msgs/msg/Imu"
        assert types["/lead/joint_states"] == "sensor_msgs/msg/JointState"
        assert types["/cmd_vel"] == "geometry_msgs/msg/TwistStamped"
        decoded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages()]
    skeleton = next(m for m in decoded if hasattr(m, "joint_names"))
    assert list(skeleton.joint_names) == ["head", "torso"]


def test_file_follows_mcap_rules(tmp_path: Path) -> None:
    """Checked with the MCAP project's own reader (independent of rosbags)."""
    mcap_reader = pytest.importorskip("mcap.reader")
    with LogWriter(tmp_path / "log") as writer:
        for msg in sorted(_messages(), key=lambda m: m.t):  # type: ignore[attr-defined]
            writer.write(msg)
    path = next((tmp_path / "log").glob("*.mcap"))
    with path.open("rb") as f:
        reader = mcap_reader.make_reader(f)
        header = reader.get_header()
        assert header.profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        assert summary.statistics is not None
        assert summary.statistics.message_count == len(_messages())
        encodings = {s.encoding for s in summary.schemas.values()}
        assert encodings == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        count = sum(1 for _ in reader.iter_messages())
    assert count == len(_messages())


def test_log_cut_short_is_read_up_to_the_cut(tmp_path: Path) -> None:
    with LogWriter(tmp_path / "log", flush_interval=0.5) as writer:
        for i in range(2500):
            writer.write(EncoderReading(t=i * 0.004, counts=np.full(8, i % 4096)))
    cut = tmp_path / "cut"
    shutil.copytree(tmp_path / "log", cut)
    (cut / "metadata.yaml").unlink()
    mcap = next(cut.glob("*.mcap"))
    os.truncate(mcap, mcap.stat().st_size // 2)
    reader = LogReader(cut)
    info = reader.info()
    assert reader.truncated
    assert "cut" in reader.problem
    records = list(reader.messages())
    assert 0 < len(records) < 2500
    # Everything up to the cut is intact and in order.
    for i, rec in enumerate(records):
        assert rec.t == pytest.approx(i * 0.004)
        assert int(rec.value.counts[0]) == i % 4096  # type: ignore[attr-defined]
    assert info.end == pytest.approx(records[-1].t)


def test_killed_writer_loses_at_most_one_second(tmp_path: Path) -> None:
    writer = LogWriter(tmp_path / "log", flush_interval=1.0)
    for i in range(1000):  # 4 s at 250 Hz, never closed: a killed process
        writer.write(EncoderReading(t=i * 0.004, counts=np.full(8, 1)))
    records = list(LogReader(tmp_path / "log").messages())
    assert records[-1].t >= 3.996 - 1.0
    writer.close()


def test_errors_are_typed(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no log"):
        LogReader(tmp_path / "missing")
    (tmp_path / "bad.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(LogFormatError, match="bad magic"):
        LogReader(tmp_path / "bad.mcap")
    with LogWriter(tmp_path / "log") as writer, pytest.raises(LogFormatError, match="no log topic"):
        writer.write(object())
    with pytest.raises(LogFormatError, match="exists already"):
        LogWriter(tmp_path / "log")


def test_info_reports_rates_and_gaps(tmp_path: Path) -> None:
    with LogWriter(tmp_path / "log") as writer:
        for i in range(100):
            if 40 <= i < 60:
                continue  # a 0.2 s gap at 100 Hz
            writer.write(
                ImuSample(
                    t=i * 0.01, angular_velocity=np.zeros(3), specific_force=np.array([0, 0, 9.8])
                )
            )
    info = LogReader(tmp_path / "log").info()
    (imu,) = info.topics
    assert imu.count == 80
    assert imu.max_gap == pytest.approx(0.21)
    assert imu.rate_hz == pytest.approx(79 / 0.99)
