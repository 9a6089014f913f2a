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
from intelligent_lead.io.ros_convert import DEFAULT_TOPICS, RosConverter, custom_typestore
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    Frame,
    ImuSample,
    LaserScan,
)

_STORE = custom_typestore()
_CONV = RosConverter(_STORE)

_TIMES = st.floats(min_value=-1e5, max_value=2e9, allow_nan=False, allow_infinity=False)
_NUMBERS = st.floats(allow_nan=False, allow_infinity=False, width=64)
_VEC3 = st.lists(_NUMBERS, min_size=3, max_size=3)


def _rosbags(msg: object) -> bytes:
    return bytes(_STORE.serialize_cdr(_CONV.to_ros(msg), DEFAULT_TOPICS[type(msg)][1]))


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


def test_other_types_go_through_rosbags() -> None:
    layouts = CdrLayouts(_STORE, _CONV)
    assert layouts.serialize(ForceReading(0.1, 3.0, True)) is None
    scan = LaserScan(0.1, -1.0, 0.5, 0.1, 30.0, np.array([1.0, 2.0, np.inf]))
    assert layouts.serialize(scan) is None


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
