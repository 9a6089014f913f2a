"""A body tracker on another computer: one JSON datagram per 30 Hz frame over UDP.

Writes the documented message with :mod:`json` directly (not the library's encoder), in
the optical axes (x right, y down, z forward) a modern tracker reports, with its own clock
(an offset from the host's). The user can leave (frames with no users) and come back
under a new id, as a tracker re-acquires them.
"""

from __future__ import annotations

import json
import socket
import threading
import time
from collections.abc import Mapping

import numpy as np


class SkeletonEmulator:
    """Streams a fixed skeleton (camera-frame joints) to ``port`` on localhost.

    Args:
        port: the receiver's UDP port.
        joints: joint name → position in the robot file's camera frame (x toward the
            user, y left, z up), m.
        clock_offset: tracker clock − host clock, s.
        period: frame period, s.
    """

    def __init__(
        self,
        port: int,
        joints: Mapping[str, np.ndarray],
        clock_offset: float = 1000.0,
        period: float = 1 / 30,
    ) -> None:
        self.address = ("127.0.0.1", port)
        self.joints = {n: np.asarray(p, dtype=float) for n, p in joints.items()}
        self.offset = clock_offset
        self.period = period
        self.user_present = True
        self.user_id = 1
        self.frames = 0
        self._was_present = True
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> SkeletonEmulator:
        """Start streaming; returns self."""
        self._thread.start()
        return self

    def stop(self) -> None:
        """Stop streaming and close the socket."""
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._sock.close()

    def message(self) -> bytes:
        """The next frame's datagram."""
        users = []
        if self.user_present:
            if not self._was_present:
                self.user_id += 1  # re-acquired under a new id
            joints = {
                name: {"position": [-p[1], -p[2], p[0]], "confidence": 1.0}  # → optical axes
                for name, p in self.joints.items()
            }
            users.append({"id": self.user_id, "joints": joints})
        self._was_present = self.user_present
        self.frames += 1
        doc = {
            "version": 1,
            "stamp": time.monotonic() + self.offset,
            "frame": "optical",
            "seq": self.frames,
            "users": users,
        }
        return json.dumps(doc).encode()

    def _run(self) -> None:
        next_t = time.monotonic()
        while not self._stop.is_set():
            self._sock.sendto(self.message(), self.address)
            next_t += self.period
            self._stop.wait(max(0.0, next_t - time.monotonic()))
