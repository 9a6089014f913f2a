"""Fixed-layout CDR bytes for the log's high-rate sensor messages (a fast path).

A run logs every encoder reading (250 Hz), lead IMU sample and force reading (100 Hz),
and every scan, skeleton frame, odometry sample and control tick's records. rosbags'
serialiser builds a ROS message object for each and walks its fields (a ``JointState``
with its eight joint names costs tens of microseconds), yet for one message type, frame,
array lengths and strings (the *key*) the bytes differ only in the stamp and the numbers.
A :class:`_Layout` is the bytes rosbags writes for one *probe* message with the key and
distinctive values, plus where each of those values sits in them; a message then costs a
copy of the bytes and a ``struct.pack_into`` per field. The values functions below
convert each field as :meth:`RosConverter.to_ros` does (``float()``, float32 arrays, a
zero vector for a zero yaw rate, ...).

rosbags stays the reference: a layout is built from its output, and each layout checks
itself on its first real message against rosbags' own bytes for that message. A type
without a layout, a probe whose values cannot be located unambiguously, or a failed
check sends that kind of message through rosbags as before (:meth:`CdrLayouts.serialize`
returns None).
"""

from __future__ import annotations

import math
import struct
import sys
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from intelligent_lead.io.ros_convert import (
    COUNTS_PER_REV,
    DEFAULT_TOPICS,
    RECORD_TOPICS,
    RosConverter,
    stamp_parts,
)
from intelligent_lead.messages import (
    EncoderReading,
    ForceReading,
    GateReason,
    HistogramRecord,
    ImuSample,
    LandmarkFix,
    LaserScan,
    LeadOutput,
    NamedValuesRecord,
    Pose2D,
    SkeletonFrame,
    Source,
    UserState,
    VelocityCommand,
    WheelCommand,
    WheelOdometry,
)

__all__ = ["CdrLayouts"]

_PROBE_T = 1234.567891234
"""Probe stamp: 1234 s and 567891234 ns, a byte pattern no other field of a probe has."""

FloatArray = NDArray[np.float64]
Values = list[tuple[str, Sequence[float | int] | bytes]]
"""A message's numbers by field: (struct format, values) in the order the fields are packed;
the format :data:`_RAW` takes the field's bytes as they stand (a float32 array's)."""
_RAW = "raw"


@dataclass(frozen=True, slots=True)
class _Kind:
    """How one message class maps onto a fixed layout."""

    key: Callable[[Any], Hashable]
    values: Callable[[Any], Values]
    probe: Callable[[Any], object]  # a message with the key's shape and distinctive values


@dataclass(frozen=True, slots=True)
class _Layout:
    template: bytes
    # (offset, packer or None for raw bytes), in the values' order
    fields: tuple[tuple[int, struct.Struct | None], ...]

    def pack(self, values: Values) -> bytes:
        buf = bytearray(self.template)
        for (offset, packer), (_, numbers) in zip(self.fields, values, strict=True):
            if packer is None:
                assert isinstance(numbers, bytes)
                buf[offset : offset + len(numbers)] = numbers
            else:
                packer.pack_into(buf, offset, *numbers)
        return bytes(buf)


def _stamp(t: float) -> tuple[str, Sequence[int]]:
    return ("iI", stamp_parts(t))


_RAD_PER_COUNT = 2.0 * math.pi / COUNTS_PER_REV


def _encoder_values(msg: EncoderReading) -> Values:
    # RosConverter.joint_positions in Python floats: the same double products
    positions = [c * _RAD_PER_COUNT for c in msg.counts.tolist()]
    return [_stamp(msg.t), (f"{len(positions)}d", positions)]


def _encoder_probe(key: Any) -> EncoderReading:
    frame, n = key
    return EncoderReading(_PROBE_T, np.arange(101, 101 + 37 * n, 37, dtype=np.int64), frame)


def _imu_values(msg: ImuSample) -> Values:
    return [
        _stamp(msg.t),
        ("3d", msg.angular_velocity.tolist()),
        ("3d", msg.specific_force.tolist()),
    ]


def _imu_probe(key: Any) -> ImuSample:
    rate = np.array([0.1234567, -1.2345678, 2.3456789])
    force = np.array([3.4567891, -4.56789, 5.6789012])
    return ImuSample(_PROBE_T, rate, force, frame=key)


def _distinct(n: int, start: float) -> FloatArray:
    """``n`` probe numbers no other probe field shares (all exact in float32)."""
    out: FloatArray = start + 0.0078125 * np.arange(n, dtype=np.float64)
    return out


def _force_values(msg: ForceReading) -> Values:
    return [_stamp(msg.t), ("d", [float(msg.force)])]


def _force_probe(key: Any) -> ForceReading:
    return ForceReading(_PROBE_T, 7.6543219, attached=key)


def _wheels_values(msg: WheelOdometry | WheelCommand) -> Values:
    return [_stamp(msg.t), ("2d", [float(msg.left), float(msg.right)])]


def _landmark_values(msg: LandmarkFix) -> Values:
    return [_stamp(msg.t), ("3d", [msg.x, msg.y, msg.yaw]), ("I", [int(msg.landmark_id)])]


def _landmark_probe(key: Any) -> LandmarkFix:
    return LandmarkFix(_PROBE_T, 3.4567891, -4.5678912, 0.5678912, 0x2468ACE, frame=key)


def _velocity_values(msg: VelocityCommand) -> Values:
    angular = float(msg.angular) if msg.angular else 0.0  # to_ros: a zero vector for ±0
    return [_stamp(msg.t), ("d", [float(msg.linear)]), ("d", [angular])]


def _pose_values(msg: Pose2D) -> Values:
    half = msg.yaw / 2.0
    return [_stamp(msg.t), ("2d", [msg.x, msg.y]), ("2d", [math.sin(half), math.cos(half)])]


def _skeleton_key(msg: SkeletonFrame) -> Hashable:
    return (msg.frame, int(msg.user_id), tuple(msg.joints))


def _skeleton_values(msg: SkeletonFrame) -> Values:
    positions = [x for p in msg.joints.values() for x in p.tolist()]
    return [_stamp(msg.t), (f"{len(positions)}d", positions)]


def _skeleton_probe(key: Any) -> SkeletonFrame:
    frame, user_id, joints = key
    points = _distinct(3 * len(joints), 1.0625).reshape(-1, 3)
    return SkeletonFrame(_PROBE_T, dict(zip(joints, points, strict=True)), frame, user_id)


def _scan_values(msg: LaserScan) -> Values:
    n = msg.ranges.size
    header = [
        float(msg.angle_min),
        float(msg.angle_min + msg.angle_increment * (n - 1)),
        float(msg.angle_increment),
        float(msg.scan_time / max(n, 1)),
        float(msg.scan_time),
        float(msg.range_min),
        float(msg.range_max),
    ]
    return [_stamp(msg.t), ("7f", header), (_RAW, msg.ranges.astype("<f4").tobytes())]


def _scan_probe(key: Any) -> LaserScan:
    frame, n = key
    ranges = _distinct(n, 40.0625)
    return LaserScan(_PROBE_T, -1.1875, 0.0234375, 0.1171875, 37.5, ranges, 0.0390625, frame)


def _truth_values(msg: NamedValuesRecord) -> Values:
    values = np.asarray(list(msg.values.values()), np.float64).tolist()
    return [_stamp(msg.t), (f"{len(values)}d", values)]


def _truth_probe(key: Any) -> NamedValuesRecord:
    values = _distinct(len(key), 1.0625).tolist()
    return NamedValuesRecord(_PROBE_T, dict(zip(key, values, strict=True)))


def _output_key(msg: LeadOutput) -> Hashable:
    fresh = tuple(sorted(str(s) for s in msg.fresh))
    return (msg.frame, bool(msg.gate_open), str(msg.reason), str(msg.state), fresh)


def _output_values(msg: LeadOutput) -> Values:
    return [
        _stamp(msg.t),
        ("3d", [msg.user_distance, msg.speed_command, msg.turn_command]),
        (
            "7d",
            [
                msg.theta_v,
                msg.theta_h,
                msg.theta_e,
                msg.shoulder_wrist,
                msg.user_distance_std,
                msg.speed_command_std,
                msg.turn_command_std,
            ],
        ),
        ("d", [float(msg.latency)]),
    ]


def _output_probe(key: Any) -> LeadOutput:
    frame, gate_open, reason, state, fresh = key
    a, b, c, d, e, f, g, h, i, j, k = _distinct(11, 1.0625).tolist()
    return LeadOutput(
        _PROBE_T, a, b, c, gate_open, GateReason(reason), UserState(state),
        d, e, f, g, h, i, j, frozenset(Source(s) for s in fresh), k, frame,
    )  # fmt: skip


def _histogram_key(msg: HistogramRecord) -> Hashable:
    sizes = (msg.primary.size, msg.binary.size, msg.masked.size, msg.candidates.size)
    return (*sizes, msg.direction is not None)


def _histogram_values(msg: HistogramRecord) -> Values:
    direction = math.nan if msg.direction is None else float(msg.direction)
    return [
        _stamp(msg.t),
        ("d", [msg.sector_width]),
        (f"{msg.primary.size}d", np.asarray(msg.primary, np.float64).tolist()),
        (f"{msg.binary.size}B", np.asarray(msg.binary, np.uint8).tolist()),
        (f"{msg.masked.size}B", np.asarray(msg.masked, np.uint8).tolist()),
        (f"{msg.candidates.size}d", np.asarray(msg.candidates, np.float64).tolist()),
        ("2d", [direction, float(msg.speed_factor)]),
    ]


def _histogram_probe(key: Any) -> HistogramRecord:
    n_primary, n_binary, n_masked, n_candidates, has_direction = key
    # byte patterns: binary counts up from 1, masked down from 255 (distinct while < 128)
    binary = (1 + np.arange(n_binary) % 127).astype(np.uint8)
    masked = (255 - np.arange(n_masked) % 127).astype(np.uint8)
    return HistogramRecord(
        _PROBE_T, 0.0859375, _distinct(n_primary, 100.0625), binary, masked,
        _distinct(n_candidates, -50.0625), 2.0546875 if has_direction else None, 0.6796875,
    )  # fmt: skip


_BY_FRAME: Callable[[Any], Hashable] = lambda m: m.frame  # noqa: E731

_KINDS: dict[type, _Kind] = {
    EncoderReading: _Kind(
        key=lambda m: (m.frame, m.counts.size), values=_encoder_values, probe=_encoder_probe
    ),
    ImuSample: _Kind(key=_BY_FRAME, values=_imu_values, probe=_imu_probe),
    ForceReading: _Kind(key=lambda m: bool(m.attached), values=_force_values, probe=_force_probe),
    WheelOdometry: _Kind(
        key=_BY_FRAME,
        values=_wheels_values,
        probe=lambda key: WheelOdometry(_PROBE_T, 1.2345678, -2.3456789, key),
    ),
    WheelCommand: _Kind(
        key=_BY_FRAME,
        values=_wheels_values,
        probe=lambda key: WheelCommand(_PROBE_T, 1.2345678, -2.3456789, key),
    ),
    LandmarkFix: _Kind(key=_BY_FRAME, values=_landmark_values, probe=_landmark_probe),
    VelocityCommand: _Kind(
        key=_BY_FRAME,
        values=_velocity_values,
        probe=lambda key: VelocityCommand(_PROBE_T, 0.7654321, -0.3456789, key),
    ),
    Pose2D: _Kind(
        key=_BY_FRAME,
        values=_pose_values,
        probe=lambda key: Pose2D(_PROBE_T, 5.4321987, -6.5432198, 1.2345678, key),
    ),
    SkeletonFrame: _Kind(key=_skeleton_key, values=_skeleton_values, probe=_skeleton_probe),
    LaserScan: _Kind(
        key=lambda m: (m.frame, m.ranges.size), values=_scan_values, probe=_scan_probe
    ),
    NamedValuesRecord: _Kind(
        key=lambda m: tuple(m.values), values=_truth_values, probe=_truth_probe
    ),
    LeadOutput: _Kind(key=_output_key, values=_output_values, probe=_output_probe),
    HistogramRecord: _Kind(key=_histogram_key, values=_histogram_values, probe=_histogram_probe),
}
# The lead IMU's magnetic field is not part of sensor_msgs/Imu (see RosConverter.to_ros),
# so it does not change the bytes.


_UNBUILT: Any = object()
"""The layouts' placeholder for a (type, key) not seen yet (None: no layout)."""


class CdrLayouts:
    """The fixed layouts of one typestore, built on first use of each (type, key).

    Args:
        store: the rosbags typestore the log writes with.
        converter: the converter the log uses for every other message.
    """

    def __init__(self, store: Any, converter: RosConverter) -> None:
        self._store = store
        self._conv = converter
        self._layouts: dict[tuple[type, Hashable], _Layout | None] = {}
        self._little = sys.byteorder == "little"

    def _rosbags_bytes(self, msg: object) -> bytes:
        kind = type(msg)
        msgtype = (DEFAULT_TOPICS.get(kind) or RECORD_TOPICS[kind])[1]
        return bytes(self._store.serialize_cdr(self._conv.to_ros(msg), msgtype))

    def _build(self, kind: _Kind, msg: object) -> _Layout | None:
        probe = kind.probe(kind.key(msg))
        template = self._rosbags_bytes(probe)
        fields: list[tuple[int, struct.Struct | None]] = []
        for fmt, numbers in kind.values(probe):
            packer = None if fmt == _RAW else struct.Struct("<" + fmt)
            if packer is None:
                assert isinstance(numbers, bytes)
                pattern = numbers
            else:
                pattern = packer.pack(*numbers)
            if not pattern:  # an empty array: nothing to place
                fields.append((0, packer))
                continue
            offset = template.find(pattern)
            if offset < 0 or template.find(pattern, offset + 1) >= 0:
                return None  # not found, or not where one could tell
            fields.append((offset, packer))
        layout = _Layout(template, tuple(fields))
        # the self-check: this message's bytes must be rosbags' bytes
        return layout if layout.pack(kind.values(msg)) == self._rosbags_bytes(msg) else None

    def serialize(self, msg: object) -> bytes | None:
        """The CDR bytes of ``msg`` (rosbags' bytes exactly), or None without a layout."""
        kind = _KINDS.get(type(msg))
        if kind is None or not self._little:
            return None
        slot = (type(msg), kind.key(msg))
        layout = self._layouts.get(slot, _UNBUILT)
        if layout is _UNBUILT:
            layout = self._layouts[slot] = self._build(kind, msg)
        return None if layout is None else layout.pack(kind.values(msg))
