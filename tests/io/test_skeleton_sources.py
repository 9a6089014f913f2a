"""Skeleton sources: mount transform, network JSON over UDP, CSV replay, OpenNI (faked).

Each source is run end to end through a tracker session with a user joining, being lost
and re-acquired; the network one with a tracker clock far from the host's.
"""

from __future__ import annotations

import json
import math
import socket
import time
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from intelligent_lead.errors import ConfigurationError, DeviceError, LogFormatError
from intelligent_lead.io.drivers import (
    ManualClock,
    SkeletonSourceConfig,
    TrackerAxes,
    open_skeleton,
    open_source,
    parse_device_option,
)
from intelligent_lead.io.drivers.openni import OpenNISkeletonSource, load_nite
from intelligent_lead.io.drivers.skeleton import (
    SkeletonConverter,
    TrackedUser,
    TrackerFrame,
    camera_to_lead_base,
)
from intelligent_lead.io.drivers.skeleton_net import (
    UdpSkeletonSource,
    decode_skeleton_message,
    encode_skeleton_message,
    parse_udp_address,
)
from intelligent_lead.io.drivers.skeleton_replay import CsvSkeletonReplay
from intelligent_lead.messages import Frame, Joint, SkeletonFrame
from intelligent_lead.sim.robot import load_robot_config

# a user 1.4 m behind the camera, in the robot file's camera frame (x toward the user)
CAMERA_JOINTS = {
    "head": ([1.4, 0.0, 0.35], 1.0),
    "left_shoulder": ([1.4, 0.2, 0.1], 1.0),
    "right_shoulder": ([1.4, -0.2, 0.1], 1.0),
    "torso": ([1.4, 0.0, -0.15], 1.0),
    "right_wrist": ([1.1, -0.25, -0.3], 0.3),
}


def _robot_transform() -> np.ndarray:
    robot = load_robot_config("guide_robot")
    return camera_to_lead_base(
        robot.mounts["skeleton_camera"].matrix(), robot.mounts["lead_base"].matrix()
    )


def test_mount_transform_against_hand_computed_point() -> None:
    # guide_robot: camera at (0.30, 0, 1.25) facing backward (yaw π); lead_base at
    # (-0.40, -0.15, 1.00) with yaw -π/2 (x = robot right, y = robot forward)
    t = _robot_transform()
    p_cam = np.array([1.4, 0.0, -0.15, 1.0])  # torso 1.4 m behind the camera
    base = np.array([0.30 - 1.4, 0.0, 1.25 - 0.15])  # in base_link
    rel = base - np.array([-0.40, -0.15, 1.00])
    expected = np.array([-rel[1], rel[0], rel[2]])  # x = −y_base, y = x_base
    np.testing.assert_allclose((t @ p_cam)[:3], expected, atol=1e-12)


@pytest.mark.parametrize(
    ("axes", "point"),
    [
        (TrackerAxes.CAMERA, [1.4, 0.2, 0.1]),
        (TrackerAxes.OPTICAL, [-0.2, -0.1, 1.4]),  # x right, y down, z forward
        (TrackerAxes.OPENNI, [-0.2, 0.1, 1.4]),  # x right, y up, z forward
    ],
)
def test_tracker_axes_agree(axes: TrackerAxes, point: list[float]) -> None:
    conv = SkeletonConverter(SkeletonSourceConfig(), ManualClock(), map_clock=False)
    p = np.array(point)
    frame = TrackerFrame(0.0, axes, (TrackedUser(1, {Joint.TORSO: (p, 1.0)}),))
    msg = conv.convert(frame)
    assert msg is not None
    np.testing.assert_allclose(msg.joints[Joint.TORSO], [1.4, 0.2, 0.1], atol=1e-12)


def test_message_round_trip_and_bad_messages() -> None:
    data = encode_skeleton_message(12.5, {3: CAMERA_JOINTS}, TrackerAxes.OPTICAL, seq=9)
    frame, seq = decode_skeleton_message(data)
    assert (frame.stamp, frame.axes, seq) == (12.5, TrackerAxes.OPTICAL, 9)
    assert frame.users[0].user_id == 3
    p, c = frame.users[0].joints[Joint.RIGHT_WRIST]
    assert c == 0.3
    assert list(p) == [1.1, -0.25, -0.3]
    # a hand-written message with an alias and an unknown joint
    doc = {
        "version": 1,
        "stamp": 1,
        "users": [
            {
                "id": 1,
                "joints": {"left_hand": {"position": [1, 2, 3]}, "pelvis": {"position": [0, 0, 0]}},
            }
        ],
    }
    frame, seq = decode_skeleton_message(json.dumps(doc).encode())
    assert set(frame.users[0].joints) == {Joint.LEFT_WRIST}
    assert seq is None
    for bad in [
        b"\xff",
        b"[]",
        b'{"version": 2, "stamp": 0}',
        b'{"version": 1, "stamp": "x"}',
        b'{"version": 1, "stamp": 0, "frame": "sideways"}',
        b'{"version": 1, "stamp": 0, "users": [{"id": 1, "joints": {"head": {"position": [1]}}}]}',
        b'{"version": 1, "stamp": NaN}',
    ]:
        with pytest.raises(DeviceError):
            decode_skeleton_message(bad)


def test_udp_addresses_and_open_forms() -> None:
    assert parse_udp_address("udp://:9000") == ("0.0.0.0", 9000)
    assert parse_udp_address("udp://127.0.0.1:5") == ("127.0.0.1", 5)
    for bad in ["tcp://x:1", "udp://host", "udp://h:99999"]:
        with pytest.raises(DeviceError):
            parse_udp_address(bad)
    with pytest.raises(ConfigurationError, match="unknown skeleton source"):
        open_skeleton("kinect")
    with pytest.raises(ConfigurationError):
        open_source("skeleton", "udp://:0", config=object())
    assert parse_device_option("skeleton=udp://:9000") == ("skeleton", "udp://:9000")


class Tracker:
    """A body tracker on another computer: sends one datagram per 30 Hz frame."""

    def __init__(self, address: tuple[str, int], clock_offset: float) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.address = ("127.0.0.1", address[1])
        self.offset = clock_offset
        self.seq = 0

    def send(self, host_time: float, user: int | None, axes: TrackerAxes) -> None:
        users = {} if user is None else {user: CAMERA_JOINTS}
        if axes is TrackerAxes.OPTICAL:
            users = {
                u: {n: ([-p[1], -p[2], p[0]], c) for n, (p, c) in j.items()}
                for u, j in users.items()
            }
        self.seq += 1
        msg = encode_skeleton_message(host_time + self.offset, users, axes, self.seq)
        self.sock.sendto(msg, self.address)

    def close(self) -> None:
        self.sock.close()


# 30 frames with user 4, 20 without (lost), 30 with user 5 (re-acquired, new id)
SCRIPT: list[int | None] = [4] * 30 + [None] * 20 + [5] * 30


def test_udp_source_join_loss_reacquisition_and_clock_offset() -> None:
    clock = ManualClock(50.0)
    config = SkeletonSourceConfig.for_mount(_robot_transform(), timeout=0.5)
    source = UdpSkeletonSource(("127.0.0.1", 0), config, clock)
    tracker = Tracker(source.address, clock_offset=-12345.678)  # tracker clock far off
    got: list[SkeletonFrame] = []
    try:
        for k, user in enumerate(SCRIPT):
            clock.advance(1 / 30)
            # the datagram leaves the tracker 2-6 ms after the frame time (network)
            tracker.send(clock.now() - 0.002 - 0.004 * (k % 2), user, TrackerAxes.OPTICAL)
            for _ in range(5000):  # wait (up to ~5 s) for the datagram on a loaded machine
                msgs = source.poll(0.0)
                if msgs or user is None:
                    break
                time.sleep(0.001)
            got += [m for m in msgs if isinstance(m, SkeletonFrame)]
        stats = source.skeleton_stats
    finally:
        tracker.close()
        source.close()
    assert len(got) == 60
    assert [m.user_id for m in got] == [4] * 30 + [5] * 30
    assert stats.joins == 2
    assert stats.losses == 1
    assert stats.low_confidence == 60  # the 0.3-confidence wrist is left out
    # stamps on the host clock: the tracker's offset is gone, within the 4 ms jitter
    host_times = [50.0 + (k + 1) / 30 for k, u in enumerate(SCRIPT) if u is not None]
    stamps = np.array([m.t for m in got])
    assert np.all(np.abs(stamps - np.array(host_times)) < 0.0065)
    assert np.all(np.diff(stamps) > 0)
    # joints in lead_base through the robot file's mount
    expected = _robot_transform() @ np.array([1.4, 0.0, -0.15, 1.0])
    np.testing.assert_allclose(got[0].joints[Joint.TORSO], expected[:3], atol=1e-9)
    assert got[0].frame is Frame.LEAD_BASE
    assert Joint.RIGHT_WRIST not in got[0].joints


def test_udp_source_drops_bad_and_late_datagrams_and_times_out() -> None:
    clock = ManualClock()
    source = UdpSkeletonSource(("127.0.0.1", 0), SkeletonSourceConfig(timeout=0.2), clock)
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        dest = ("127.0.0.1", source.address[1])
        for data in [
            b"not json",
            encode_skeleton_message(1.0, {1: CAMERA_JOINTS}, seq=5),
            encode_skeleton_message(0.9, {1: CAMERA_JOINTS}, seq=4),  # out of order
        ]:
            sock.sendto(data, dest)
        got = []
        for _ in range(2500):  # up to ~5 s for the datagrams on a loaded machine
            got += source.poll(0.0)
            if source.out_of_order and source.skeleton_stats.malformed:
                break
            time.sleep(0.002)
        assert len(got) == 1
        assert source.skeleton_stats.malformed == 1
        assert source.out_of_order == 1
        clock.advance(0.3)
        with pytest.raises(DeviceError, match="no tracker frame"):
            source.poll(0.0)
    finally:
        sock.close()
        source.close()
    with pytest.raises(DeviceError, match="closed"):
        source.poll(0.0)


def _write_csv(path: Path) -> None:
    rows = [
        "t,head_x,head_y,head_z,left_shoulder_x,left_shoulder_y,left_shoulder_z,"
        "right_shoulder_x,right_shoulder_y,right_shoulder_z,torso_x,torso_y,torso_z"
    ]
    for k, user in enumerate(SCRIPT):
        t = 10.0 + k / 30
        if user is None:
            rows.append(f"{t:.6f}" + "," * 12)
        else:
            rows.append(f"{t:.6f},0.1,-1.2,0.5,0.3,-1.2,0.2,-0.1,-1.2,0.2,0.1,-1.2,{k / 100:.2f}")
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")


def test_csv_replay_in_real_time_with_loss_and_reacquisition(tmp_path: Path) -> None:
    path = tmp_path / "skeleton.csv"
    _write_csv(path)
    clock = ManualClock(100.0)
    replay = CsvSkeletonReplay(path, clock=clock, sleep=clock.advance)
    got: list[SkeletonFrame] = []
    polls = 0
    while not replay.finished:
        got += [m for m in replay.poll(0.02) if isinstance(m, SkeletonFrame)]
        polls += 1
    assert clock.now() == pytest.approx(100.0 + 79 / 30, abs=1e-5)  # real time, not faster
    assert polls >= 79
    assert len(got) == 60
    times = np.array([m.t for m in got])
    expected = np.array([100.0 + k / 30 for k, u in enumerate(SCRIPT) if u is not None])
    np.testing.assert_allclose(times, expected, atol=1e-5)  # the file keeps 6 decimals
    # positions pass unchanged (the file is lead_base); row k's torso z is k/100
    zs = [m.joints[Joint.TORSO][2] for m in got]
    assert zs == pytest.approx([k / 100 for k, u in enumerate(SCRIPT) if u is not None])
    stats = replay.skeleton_stats
    assert (stats.joins, stats.losses, stats.empty) == (2, 1, 20)
    assert replay.poll(0.0) == []  # the end: quiet, the user is lost


def test_csv_replay_refuses_bad_files(tmp_path: Path) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("t,torso_x,torso_y,torso_z\n0.0,1,2,\n", encoding="utf-8")
    with pytest.raises(LogFormatError, match=r"bad.csv:2: incomplete group torso"):
        CsvSkeletonReplay(bad)
    back = tmp_path / "back.csv"
    back.write_text("t,torso_x,torso_y,torso_z\n1.0,1,2,3\n0.5,1,2,3\n", encoding="utf-8")
    with pytest.raises(LogFormatError, match="backwards"):
        CsvSkeletonReplay(back)
    (tmp_path / "x.csv").write_text("t,a\n1,2\n", encoding="utf-8")
    with pytest.raises(LogFormatError, match="torso_x"):
        CsvSkeletonReplay(tmp_path / "x.csv")


def test_csv_replay_of_a_gesture_file_from_ilead_lead(tmp_path: Path) -> None:
    from intelligent_lead.lead.gestures import experiment_5_1_trajectory, write_gesture_csv

    path = tmp_path / "gestures.csv"
    write_gesture_csv(path, experiment_5_1_trajectory())
    clock = ManualClock()
    replay = open_skeleton(f"csv:{path}", clock=clock)
    assert isinstance(replay, CsvSkeletonReplay)
    replay._sleep = clock.advance  # type: ignore[attr-defined]
    msgs = replay.poll(1.0)
    assert msgs
    assert all(isinstance(m, SkeletonFrame) for m in msgs)
    assert all(m.t <= clock.now() for m in msgs)


# ----------------------------------------------------------------- OpenNI with a fake NiTE
class FakeNite:
    """The slice of ``openni.nite2`` the source uses, scripted per frame."""

    class JointType:
        pass

    def __init__(self, script: list[int | None]) -> None:
        for name in [
            "NITE_JOINT_HEAD",
            "NITE_JOINT_LEFT_SHOULDER",
            "NITE_JOINT_RIGHT_SHOULDER",
            "NITE_JOINT_TORSO",
            "NITE_JOINT_LEFT_ELBOW",
            "NITE_JOINT_RIGHT_ELBOW",
            "NITE_JOINT_LEFT_HAND",
            "NITE_JOINT_RIGHT_HAND",
        ]:
            setattr(self.JointType, name, name)
        nite = self

        class UserTracker:
            @staticmethod
            def open_any() -> Any:
                return nite

        self.UserTracker = UserTracker
        self.script = script
        self.k = 0
        self.started: list[int] = []
        self.closed = False

    def read_frame(self) -> Any:
        user = self.script[self.k]
        self.k += 1
        users = []
        if user is not None:
            # NiTE world coordinates, mm: x right, y up, z depth; torso 1.4 m away
            joints = {
                name: SimpleNamespace(
                    position=SimpleNamespace(x=-200.0, y=100.0, z=1400.0),
                    positionConfidence=1.0,
                )
                for name in vars(self.JointType)
                if name.startswith("NITE_")
            }
            new = self.k == 1 or self.script[self.k - 2] != user
            tracked = not new  # NiTE needs a frame to calibrate after a user appears
            users.append(
                SimpleNamespace(
                    id=user,
                    is_new=lambda new=new: new,
                    skeleton=SimpleNamespace(
                        state=SimpleNamespace(
                            name="NITE_SKELETON_TRACKED" if tracked else "NITE_SKELETON_NONE"
                        ),
                        joints=joints,
                    ),
                )
            )
        return SimpleNamespace(users=users, timestamp=int(self.k * 33_333 + 7e9))

    def start_skeleton_tracking(self, user_id: int) -> None:
        self.started.append(user_id)

    def close(self) -> None:
        self.closed = True


def test_openni_source_follows_nite_users() -> None:
    nite = FakeNite(SCRIPT)
    clock = ManualClock(5.0)
    source = OpenNISkeletonSource(SkeletonSourceConfig(), clock, nite=nite)
    got = []
    for _ in SCRIPT:
        clock.advance(1 / 30)
        got += source.poll()
    source.close()
    assert nite.closed
    assert nite.started == [4, 5]
    assert len(got) == 58  # each user's first frame is the calibration frame
    assert [m.user_id for m in got] == [4] * 29 + [5] * 29
    np.testing.assert_allclose(got[0].joints[Joint.TORSO], [1.4, 0.2, 0.1])  # identity mount
    assert got[0].t == pytest.approx(5.0 + 2 / 30, abs=2e-3)  # the µs clock mapped to host
    assert source.skeleton_stats.losses == 1


def test_openni_without_native_libraries_is_a_clear_error() -> None:
    try:
        import openni  # noqa: F401
    except ImportError:
        with pytest.raises(DeviceError, match="'openni' package is not installed"):
            load_nite()
        return
    with pytest.raises(DeviceError, match="native OpenNI2/NiTE2 libraries could not be loaded"):
        load_nite("/nonexistent/openni")


def test_open_source_opens_the_udp_tracker() -> None:
    source = open_source("skeleton", "udp://127.0.0.1:0")
    assert isinstance(source, UdpSkeletonSource)
    source.close()
    assert math.isfinite(float(source.config.timeout))


def test_the_example_sender_speaks_the_documented_message() -> None:
    import importlib.util

    path = Path(__file__).parents[2] / "examples" / "skeleton_udp_sender.py"
    spec = importlib.util.spec_from_file_location("skeleton_udp_sender", path)
    assert spec is not None
    assert spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    users = module.read_tracker(1.0)
    doc = {"version": 1, "stamp": 1.0, "frame": module.FRAME, "users": users}
    frame, _ = decode_skeleton_message(json.dumps(doc).encode())
    conv = SkeletonConverter(SkeletonSourceConfig(), ManualClock(), map_clock=False)
    msg = conv.convert(frame)
    assert msg is not None
    # optical (x right, y down, z forward) → camera frame: 1.4 m along the optical axis
    assert msg.joints[Joint.TORSO][0] == pytest.approx(1.4)
    assert module.read_tracker(9.0) == []  # the user leaves the view
