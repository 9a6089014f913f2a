"""MCAP integrity: the CRCs our logs carry, written after rosbags and checked on read.

rosbags writes every CRC field of an MCAP file as 0 ("not recorded"). The MCAP
specification defines three: each chunk's (CRC-32 of its uncompressed records), the data
section's (in the Data End record) and the summary section's (in the Footer). The writer
side patches them in; the reader side checks each one and reports a damaged record with
its byte offset (:class:`CorruptRegion`).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

__all__ = ["MAX_CHUNK_BYTES", "CorruptRegion", "VerifyReport"]

MAX_CHUNK_BYTES = 256 * 2**20
"""Largest chunk (compressed or not) a reader accepts; our writer's are about 1 MiB."""

_MAGIC = b"\x89MCAP0\r\n"


def _record_chunk_crcs(storage: Any) -> None:
    """Make rosbags' MCAP writer store each chunk's CRC-32 (it writes 0, "not recorded").

    The MCAP specification defines the chunk CRC as the CRC-32 of the uncompressed
    records; its field sits at a fixed offset (opcode 1 + length 8 + start 8 + end 8 +
    size 8 bytes) of the chunk record, so it is patched in after rosbags writes the chunk.
    """
    if storage is None or not hasattr(storage, "close_chunk"):
        return
    original = storage.close_chunk

    def close_chunk() -> None:
        crc = zlib.crc32(storage.chunk.bio.getbuffer())
        start = storage.bio.tell()
        original()
        end = storage.bio.tell()
        storage.bio.seek(start + 1 + 8 + 24)
        storage.bio.write(struct.pack("<I", crc))
        storage.bio.seek(end)

    storage.close_chunk = close_chunk


_FOOTER_TAIL = 1 + 8 + 8 + 8 + 4 + 8  # opcode, length, two offsets, CRC, magic


def _summary_crc_span(f: Any, size: int) -> tuple[int, int, int] | None:
    """(summary start, CRC'd end, stored CRC) from an MCAP footer; None without a summary."""
    if size < 8 + _FOOTER_TAIL:
        return None
    f.seek(size - _FOOTER_TAIL)
    tail = f.read(_FOOTER_TAIL)
    if tail[0] != 0x02 or tail[-8:] != _MAGIC:
        return None
    summary_start, _offset_start, crc = struct.unpack_from("<QQI", tail, 9)
    end = size - 8 - 4
    if summary_start == 0 or not 8 < summary_start < end:
        return None
    return summary_start, end, crc


def _record_summary_crc(mcap: Path) -> None:
    """Store the footer's summary CRC-32 (MCAP: the summary and summary-offset sections
    and the footer up to the CRC field), which rosbags leaves 0."""
    with mcap.open("r+b") as f:
        size = f.seek(0, 2)
        span = _summary_crc_span(f, size)
        if span is None:
            return
        start, end, _ = span
        f.seek(start)
        crc = 0
        remaining = end - start
        while remaining:
            block = f.read(min(remaining, 2**20))
            crc = zlib.crc32(block, crc)
            remaining -= len(block)
        f.seek(end)
        f.write(struct.pack("<I", crc))


def _crc_of_range(f: Any, start: int, end: int) -> int:
    f.seek(start)
    crc = 0
    remaining = end - start
    while remaining > 0:
        block = f.read(min(remaining, 2**20))
        if not block:
            break
        crc = zlib.crc32(block, crc)
        remaining -= len(block)
    return crc


_DATA_END_SIZE = 1 + 8 + 4  # opcode, length, data_section_crc


def _record_data_crc(mcap: Path) -> None:
    """Store the Data End record's CRC-32 of the data section (MCAP: every byte from the
    leading magic up to the Data End record), which rosbags leaves 0."""
    with mcap.open("r+b") as f:
        size = f.seek(0, 2)
        span = _summary_crc_span(f, size)
        if span is None:
            return
        data_end = span[0] - _DATA_END_SIZE
        f.seek(data_end)
        if f.read(9) != b"\x0f" + struct.pack("<Q", 4):
            return
        crc = _crc_of_range(f, 0, data_end)
        f.seek(data_end + 9)
        f.write(struct.pack("<I", crc))


def _check_data_crc(mcap: Path, data_end: int, stored: int) -> CorruptRegion | None:
    if stored == 0:
        return None
    with mcap.open("rb") as f:
        actual = _crc_of_range(f, 0, data_end)
    if actual != stored:
        return CorruptRegion(
            data_end,
            f"data section CRC-32 mismatch (stored 0x{stored:08x}, computed 0x{actual:08x}); "
            "a byte outside the chunks (header, message indexes) is damaged",
        )
    return None


def _check_data_section(mcap: Path) -> CorruptRegion | None:
    """The data-section CRC check of a complete file (None: intact or not recorded)."""
    with mcap.open("rb") as f:
        size = f.seek(0, 2)
        span = _summary_crc_span(f, size)
        if span is None:
            return None
        data_end = span[0] - _DATA_END_SIZE
        f.seek(data_end)
        head = f.read(_DATA_END_SIZE)
    if len(head) != _DATA_END_SIZE or head[:9] != b"\x0f" + struct.pack("<Q", 4):
        return None
    return _check_data_crc(mcap, data_end, struct.unpack_from("<I", head, 9)[0])


def _check_summary_crc(mcap: Path) -> CorruptRegion | None:
    """None when the footer's summary CRC matches (or is 0: not recorded), else where."""
    with mcap.open("rb") as f:
        size = f.seek(0, 2)
        span = _summary_crc_span(f, size)
        if span is None or span[2] == 0:
            return None
        start, end, stored = span
        if end - start > MAX_CHUNK_BYTES:
            return None
        f.seek(start)
        actual = zlib.crc32(f.read(end - start))
    if actual != stored:
        return CorruptRegion(
            start,
            f"summary section CRC-32 mismatch (stored 0x{stored:08x}, computed 0x{actual:08x})",
        )
    return None


@dataclass(frozen=True)
class CorruptRegion:
    """A damaged part of a log: the byte offset of its record and what is wrong."""

    offset: int
    message: str


@dataclass(frozen=True)
class VerifyReport:
    """Result of :meth:`LogReader.verify` (``ilead log info --verify``)."""

    path: Path
    size: int
    chunks: int
    chunks_with_crc: int
    messages: int
    problems: tuple[CorruptRegion, ...]
    end_problem: str = ""

    @property
    def ok(self) -> bool:
        """True when every record and every recorded CRC is intact."""
        return not self.problems
