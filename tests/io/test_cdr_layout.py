"""The log's fixed-layout fast path writes rosbags' bytes exactly, or steps aside."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.io import _cdr_layout as cdr_layout
from intelligent_lead.io._cdr_layout import CdrLayouts
from intelligent_lead.io.bag import LogReader, LogWriter
from intelligent_lead.io.ros_convert import (
    DEFAULT_TOPICS,
    RECORD_TOPICS,
    RosConverter,
    custom_typestore,
)
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    Frame,
    GateReason,
    HistogramRecord,
    ImuSample,
    Joint,
    LandmarkFix,
    LaserScan,
    LeadOutput,
    NamedValuesRecord,
    Pose2D,
    SkeletonFrame,
    Source,
    TrimPressed,
    UserState,
    VelocityCommand,
    WheelCommand,
    WheelOdometry,
)

_STORE = custom_typestore()
_CONV = RosConverter(_STORE)

_TIMES = st.floats(min_value=-1e5, max_value=2e9, allow_nan=False, allow_infinity=False)
_NUMBERS = st.floats(allow_nan=False, allow_infinity=False, width=64)
_VEC3 = st.lists(_NUMBERS, min_size=3, max_size=3)


def _rosbags(msg: object) -> bytes:
    msgtype = (DEFAULT_TOPICS.get(type(msg)) or RECORD_TOPICS[type(msg)])[1]
    return bytes(_STORE.serialize_cdr(_CONV.to_ros(msg), msgtype))


@settings(max_examples=150)
@given(
    _TIMES,
    st.lists(st.integers(0, 4095), min_size=1, max_size=12),
    st.sampled_from([Frame.LEAD_BASE, Frame.BASE, Frame.LEAD_SENSOR]),
)
def test_encoder_bytes_are_rosbags_bytes(t: float, counts: list[int], frame: Frame) -> None:
    layouts = CdrLayouts(_STORE, _CONV)
    msg = EncoderReading(t, np.array(counts, dtype=np.int64), frame)
    assert layouts.serialize(msg) == _rosbags(msg)
    again = EncoderReading(t + 0.004, np.array(counts[::-1], dtype=np.int64), frame)
    assert layouts.serialize(again) == _rosbags(again)  # the layout reused


@settings(max_examples=150)
@given(_TIMES, _VEC3, _VEC3, st.sampled_from([Frame.LEAD_SENSOR, Frame.BASE]))
def test_imu_bytes_are_rosbags_bytes(
    t: float, rate: list[float], force: list[float], frame: Frame
) -> None:
    layouts = CdrLayouts(_STORE, _CONV)
    msg = ImuSample(t, np.array(rate), np.array(force), np.array([0.2, 0.0, 0.4]), frame)
    assert layouts.serialize(msg) == _rosbags(msg)
    second = ImuSample(t + 0.01, np.array(force), np.array(rate), frame=frame)
    assert layouts.serialize(second) == _rosbags(second)


_FINITE_OR_NOT = st.floats(width=64)  # NaN and ±inf too: LeadOutput's unknowns are NaN


def _other_messages(t: float, a: float, b: float, c: float, flag: bool) -> list[object]:
    """One message of every other type with a layout, built from the drawn numbers."""
    joints = {
        Joint.HEAD: np.array([a, b, c]),
        Joint.TORSO: np.array([c, a, b]),
        Joint.RIGHT_WRIST: np.array([b, c, a]),
    }
    fresh = frozenset({Source.IMU, Source.SKELETON} if flag else set())
    gate = GateReason.OPEN if flag else GateReason.NO_SKELETON
    state = UserState.TRACKING if flag else UserState.DEGRADED
    ranges = np.abs(np.array([a, b, c, np.inf]))
    histogram = HistogramRecord(
        t, 0.1, np.array([a, b, c]), np.array([0, 1, 1], np.uint8),
        np.array([1, 0, 1], np.uint8), np.array([c] if flag else []),
        b if flag else None, 0.5,
    )  # fmt: skip
    return [
        ForceReading(t, a, flag),
        WheelOdometry(t, a, b),
        WheelCommand(t, b, c),
        LandmarkFix(t, a, b, c, 7),
        VelocityCommand(t, a, b if flag else -0.0),
        Pose2D(t, a, b, c),
        SkeletonFrame(t, joints),
        LaserScan(t, -1.0, 0.5, 0.1, 30.0, np.minimum(ranges, 3e38)),
        NamedValuesRecord(t, {"user_distance": a, "speed": b}),
        LeadOutput(t, a, b, c, flag, gate, state, c, b, a, fresh=fresh, latency=abs(b)),
        histogram,
    ]


@settings(max_examples=100)
@given(
    _TIMES,
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    st.floats(min_value=-1e6, max_value=1e6, allow_nan=False),
    st.booleans(),
)
def test_other_bytes_are_rosbags_bytes(t: float, a: float, b: float, c: float, flag: bool) -> None:
    layouts = CdrLayouts(_STORE, _CONV)
    for first, second in zip(
        _other_messages(t, a, b, c, flag), _other_messages(t + 0.05, c, a, b, flag), strict=True
    ):
        assert layouts.serialize(first) == _rosbags(first), type(first).__name__
        assert layouts.serialize(second) == _rosbags(second), type(second).__name__


@settings(max_examples=50)
@given(_TIMES, _FINITE_OR_NOT, _FINITE_OR_NOT, st.booleans())
def test_lead_output_with_unknowns_is_rosbags_bytes(
    t: float, a: float, b: float, flag: bool
) -> None:
    layouts = CdrLayouts(_STORE, _CONV)
    state = UserState.NO_USER if flag else UserState.TRACKING
    for msg in (
        LeadOutput(t, a, 0.0, 0.0, False, GateReason.NO_USER, state),
        LeadOutput(t + 0.05, b, a, b, False, GateReason.NO_USER, state, a, b, a, b),
    ):
        assert layouts.serialize(msg) == _rosbags(msg)


def test_a_shape_no_probe_can_place_goes_through_rosbags() -> None:
    layouts = CdrLayouts(_STORE, _CONV)
    # the trim press has no layout; a GPS fix neither
    assert layouts.serialize(TrimPressed(0.1)) is None
    # an empty skeleton frame: only the stamp varies, its layout still writes rosbags' bytes
    empty = SkeletonFrame(0.2, {})
    assert layouts.serialize(empty) in (None, _rosbags(empty))


def test_a_layout_that_fails_its_check_is_not_used(monkeypatch: pytest.MonkeyPatch) -> None:
    kind = cdr_layout._KINDS[EncoderReading]

    def off_by_a_count(msg: EncoderReading) -> cdr_layout.Values:
        return kind.values(EncoderReading(msg.t, msg.counts + 1, msg.frame))

    monkeypatch.setitem(
        cdr_layout._KINDS, EncoderReading, dataclasses.replace(kind, values=off_by_a_count)
    )
    layouts = CdrLayouts(_STORE, _CONV)
    assert layouts.serialize(EncoderReading(0.5, np.arange(8), Frame.LEAD_BASE)) is None


def test_a_log_of_fast_path_messages_reads_back_exactly(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    sent: list[object] = []
    with LogWriter(tmp_path / "log") as log:
        for k in range(50):
            t = k * 4_000_000 / 1e9  # a whole number of ns, as the log stores it
            enc = EncoderReading(t, rng.integers(0, 4096, 8), Frame.LEAD_BASE)
            imu = ImuSample(t, rng.normal(size=3), rng.normal(size=3) * 9.8)
            for msg in (enc, imu):
                log.write(msg)
                sent.append(msg)
    back = [r.value for r in LogReader(tmp_path / "log").messages()]
    assert len(back) == len(sent)
    for a, b in zip(sent, back, strict=True):
        assert type(a) is type(b)
        assert a.t == b.t  # type: ignore[attr-defined]
        if isinstance(a, EncoderReading):
            assert isinstance(b, EncoderReading)
            np.testing.assert_array_equal(a.counts, b.counts)
        else:
            assert isinstance(a, ImuSample)
            assert isinstance(b, ImuSample)
            np.testing.assert_array_equal(a.angular_velocity, b.angular_velocity)
            np.testing.assert_array_equal(a.specific_force, b.specific_force)


def test_direct_record_appends_write_rosbags_file(tmp_path: Path) -> None:
    """The writer's own record appends give the file rosbags' Writer.write gives."""
    rng = np.random.default_rng(5)
    messages: list[object] = []
    for k in range(1000):
        t = k * 4_000_000 / 1e9
        messages.append(EncoderReading(t, rng.integers(0, 4096, 8), Frame.LEAD_BASE))
        messages.append(ImuSample(t, rng.normal(size=3), rng.normal(size=3)))
        a, b, c = rng.normal(size=3).tolist()
        messages.extend(_other_messages(t, a, b, c, k % 3 == 0))
    files = []
    for direct in (True, False):
        path = tmp_path / str(direct) / "log"  # the name is in the file's metadata
        # no flush by time: the chunks close where their size says, the same in both
        with LogWriter(path, flush_interval=1e9, compress=False) as log:
            assert log._direct
            log._direct = direct
            for msg in messages:
                log.write(msg)
        files.append((path / f"{path.name}.mcap").read_bytes())
    assert len(files[0]) > 2**20  # more than one (uncompressed) chunk
    assert files[0] == files[1]
