"""Fixed-layout CDR bytes for the log's high-rate sensor messages (a fast path).

A run logs every encoder reading (250 Hz) and lead IMU sample (100 Hz). rosbags'
serialiser builds a ROS message object for each and walks its fields (a ``JointState``
with its eight joint names costs tens of microseconds), yet for one message type, frame
and array length the bytes differ only in the stamp and the numbers. A :class:`_Layout`
is the bytes rosbags writes for one *probe* message with distinctive values, plus where
each of those values sits in them; a message then costs a copy of the bytes and a
``struct.pack_into`` per field.

rosbags stays the reference: a layout is built from its output, and each layout checks
itself on its first real message against rosbags' own bytes for that message. A type
without a layout, a probe whose values cannot be located unambiguously, or a failed
check sends that kind of message through rosbags as before (:meth:`CdrLayouts.serialize`
returns None).
"""

from __future__ import annotations

import struct
import sys
from collections.abc import Callable, Hashable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from intelligent_lead.io.ros_convert import DEFAULT_TOPICS, RosConverter, stamp_parts
from intelligent_lead.messages import EncoderReading, ImuSample

__all__ = ["CdrLayouts"]

_PROBE_T = 1234.567891234
"""Probe stamp: 1234 s and 567891234 ns, a byte pattern no other field of a probe has."""

Values = list[tuple[str, Sequence[float | int]]]
"""A message's numbers by field: (struct format, values) in the order the fields are packed."""


@dataclass(frozen=True, slots=True)
class _Kind:
    """How one message class maps onto a fixed layout."""

    key: Callable[[Any], Hashable]
    values: Callable[[Any], Values]
    probe: Callable[[Any], object]  # a message with the key's shape and distinctive values


@dataclass(frozen=True, slots=True)
class _Layout:
    template: bytes
    fields: tuple[tuple[int, struct.Struct], ...]  # (offset, packer), in the values' order

    def pack(self, values: Values) -> bytes:
        buf = bytearray(self.template)
        for (offset, packer), (_, numbers) in zip(self.fields, values, strict=True):
            packer.pack_into(buf, offset, *numbers)
        return bytes(buf)


def _stamp(t: float) -> tuple[str, Sequence[int]]:
    return ("iI", stamp_parts(t))


def _encoder_values(msg: EncoderReading) -> Values:
    positions = RosConverter.joint_positions(msg.counts).tolist()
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


_KINDS: dict[type, _Kind] = {
    EncoderReading: _Kind(
        key=lambda m: (m.frame, m.counts.size), values=_encoder_values, probe=_encoder_probe
    ),
    ImuSample: _Kind(key=lambda m: m.frame, values=_imu_values, probe=_imu_probe),
}
# The lead IMU's magnetic field is not part of sensor_msgs/Imu (see RosConverter.to_ros),
# so it does not change the bytes.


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
        msgtype = DEFAULT_TOPICS[type(msg)][1]
        return bytes(self._store.serialize_cdr(self._conv.to_ros(msg), msgtype))

    def _build(self, kind: _Kind, msg: object) -> _Layout | None:
        probe = kind.probe(kind.key(msg))
        template = self._rosbags_bytes(probe)
        fields = []
        for fmt, numbers in kind.values(probe):
            packer = struct.Struct("<" + fmt)
            pattern = packer.pack(*numbers)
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
        if slot not in self._layouts:
            self._layouts[slot] = self._build(kind, msg)
        layout = self._layouts[slot]
        return None if layout is None else layout.pack(kind.values(msg))
