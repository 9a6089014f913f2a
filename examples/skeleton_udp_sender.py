"""Send skeleton frames to ``ilead live --device skeleton=udp://:9870`` (docs/hardware.md).

A template for connecting any body tracker: replace :func:`read_tracker` with your SDK's
call (Azure Kinect / Orbbec body tracking, ZED, a pose estimator on an RGB-D camera) and
set ``FRAME`` to the axes your SDK reports. As shipped it sends a synthetic user standing
1.4 m in front of the camera, swaying slowly, who leaves the view for 2 s every 10 s.

    python examples/skeleton_udp_sender.py --host ROBOT --port 9870
"""

from __future__ import annotations

import argparse
import json
import math
import socket
import time

FRAME = "optical"  # x right, y down, z forward (the camera's optical frame)


def read_tracker(t: float) -> list[dict[str, object]]:
    """The users in view now: [{"id": ..., "joints": {name: {"position", "confidence"}}}]."""
    if t % 10.0 > 8.0:
        return []  # nobody in view
    sway = 0.1 * math.sin(0.5 * t)
    joints = {
        "head": (sway, -0.55, 1.4),
        "left_shoulder": (sway - 0.2, -0.3, 1.4),
        "right_shoulder": (sway + 0.2, -0.3, 1.4),
        "torso": (sway, -0.05, 1.4),
        "right_wrist": (sway + 0.25, 0.2, 1.15),
    }
    user_id = 1 + int(t // 10.0)  # a tracker gives a re-acquired user a new id
    return [
        {
            "id": user_id,
            "joints": {
                name: {"position": list(p), "confidence": 1.0} for name, p in joints.items()
            },
        }
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=9870)
    parser.add_argument("--rate", type=float, default=30.0, help="frames per second")
    args = parser.parse_args()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    seq = 0
    start = time.monotonic()
    while True:
        now = time.monotonic()
        seq += 1
        message = {
            "version": 1,
            "stamp": now,  # the tracker's own clock: the receiver maps it onto its own
            "frame": FRAME,
            "seq": seq,
            "users": read_tracker(now - start),
        }
        sock.sendto(json.dumps(message).encode("utf-8"), (args.host, args.port))
        time.sleep(max(0.0, start + seq / args.rate - time.monotonic()))


if __name__ == "__main__":
    main()
