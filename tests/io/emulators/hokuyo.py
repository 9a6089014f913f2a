"""UTM-30LX emulator: SCIP 2.0 replies to QT/VV/PP/II/BM/MD, 40 Hz MD scans.

Encoding and checksums are written out here independently of the driver.
"""

from __future__ import annotations

import re

import numpy as np

from intelligent_lead.io.drivers import ManualClock
from tests.io.emulators.base import PtyEmulator

PP = {
    "MODL": "UTM-30LX",
    "DMIN": "23",
    "DMAX": "60000",
    "ARES": "1440",
    "AMIN": "0",
    "AMAX": "1080",
    "AFRT": "540",
    "SCAN": "2400",
}
VV = {
    "VEND": "Hokuyo Automatic Co.,Ltd.",
    "PROD": "SOKUIKI Sensor TOP-URG UTM-30LX",
    "FIRM": "1.18.03(16/Nov./2009)",
    "PROT": "SCIP 2.0",
    "SERI": "00000000",
}


def checksum(data: bytes) -> bytes:
    """SCIP checksum character."""
    return bytes(((sum(data) & 0x3F) + 0x30,))


def encode(value: int, n: int) -> bytes:
    """``n``-character SCIP number."""
    return bytes(((value >> (6 * (n - 1 - i))) & 0x3F) + 0x30 for i in range(n))


def encode_ranges(ranges: list[int]) -> bytes:
    """Three-character SCIP numbers, one per range (the scan's data block)."""
    r = np.asarray(ranges, dtype=np.int64)
    chars = np.stack(((r >> 12) & 0x3F, (r >> 6) & 0x3F, r & 0x3F), axis=1) + 0x30
    return chars.astype(np.uint8).tobytes()


def range_pattern(step: int, scan_index: int) -> int:
    """The distance (mm) the emulator reports for ``step``; some steps are error codes."""
    if step % 97 == 0:
        return 1  # error code (no echo)
    return 500 + (step * 37 + scan_index * 11) % 29000


class HokuyoEmulator(PtyEmulator):
    """Hokuyo UTM-30LX speaking SCIP 2.0.

    Args:
        start_ms: initial value of the 24-bit timestamp (near 2^24 to test wrapping).
        seed: garbage seed.
    """

    def __init__(self, start_ms: int = 0, seed: int = 0, clock: ManualClock | None = None) -> None:
        super().__init__(period=0.025, seed=seed, clock=clock)
        self.start_ms = start_ms
        self.laser_on = False
        self.md: tuple[bytes, int, int, int] | None = None
        self.scan_index = 0
        self.sent_scans: list[tuple[int, list[int]]] = []

    def _reply(self, echo: bytes, status: bytes, lines: list[bytes] | None = None) -> None:
        out = echo + b"\n" + status + checksum(status) + b"\n"
        for line in lines or []:
            out += line + b"\n"
        self.send(out + b"\n")

    def on_bytes(self, data: bytearray) -> None:
        while b"\n" in data:
            end = data.index(b"\n")
            line = bytes(data[:end]).rstrip(b"\r")
            del data[: end + 1]
            self._command(line)

    def _command(self, line: bytes) -> None:
        if line == b"QT":
            self.streaming = False
            self.laser_on = False
            self._reply(line, b"00")
        elif line in (b"VV", b"PP"):
            table = VV if line == b"VV" else PP
            lines = []
            for key, value in table.items():
                body = f"{key}:{value}".encode()
                lines.append(body + b";" + checksum(body))
            self._reply(line, b"00", lines)
        elif line == b"BM":
            self._reply(line, b"02" if self.laser_on else b"00")
            self.laser_on = True
        elif m := re.fullmatch(rb"MD(\d{4})(\d{4})(\d{2})(\d)(\d{2})", line):
            first, last, cluster = int(m.group(1)), int(m.group(2)), max(1, int(m.group(3)))
            if last > 1080 or first > last:
                self._reply(line, b"04")
                return
            self.md = (line, first, last, cluster)
            self._reply(line, b"00")
            self.streaming = True
        else:
            self._reply(line, b"0E")

    def scan_ranges(self, scan_index: int) -> list[int]:
        """The distances (mm) of scan ``scan_index`` for the current MD window."""
        assert self.md is not None
        _, first, last, cluster = self.md
        out = []
        for s in range(first, last + 1, cluster):
            out.append(
                min(range_pattern(k, scan_index) for k in range(s, min(s + cluster, last + 1)))
            )
        return out

    def next_frame(self) -> bytes:
        assert self.md is not None
        echo = self.md[0]
        ranges = self.scan_ranges(self.scan_index)
        stamp = (self.start_ms + int(self.now() * 1000)) % (1 << 24)
        self.sent_scans.append((stamp, ranges))
        self.scan_index += 1
        data = encode_ranges(ranges)
        out = echo + b"\n99b\n" + encode(stamp, 4) + checksum(encode(stamp, 4)) + b"\n"
        for i in range(0, len(data), 64):
            block = data[i : i + 64]
            out += block + checksum(block) + b"\n"
        return out + b"\n"

    def corrupt(self, frame: bytes) -> bytes:
        # change one distance character (stays a valid character: only the checksum fails)
        i = frame.index(b"\n", frame.index(b"99b\n") + 4) + 10
        return frame[:i] + bytes((frame[i] ^ 0x01,)) + frame[i + 1 :]
