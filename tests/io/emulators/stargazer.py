"""StarGazer emulator: CalcStop/CalcStart/parameters, 20 Hz fixes with DeadZone gaps."""

from __future__ import annotations

from intelligent_lead.io.drivers import ManualClock
from tests.io.emulators.base import PtyEmulator


def pose_frame(marker: int, angle: float, x: float, y: float, z: float) -> bytes:
    """A fix frame as the StarGazer prints it."""
    return f"~^I{marker}|{angle:+.2f}|{x:+.2f}|{y:+.2f}|{z:.2f}`".encode()


class StarGazerEmulator(PtyEmulator):
    """Hagisonic StarGazer; every ``dead_every``-th frame is ``~*DeadZone```.

    Args:
        poses: (id, angle deg, x cm, y cm, z cm) cycled through.
        dead_every: period of DeadZone frames (0: never).
    """

    def __init__(
        self,
        poses: list[tuple[int, float, float, float, float]],
        dead_every: int = 0,
        seed: int = 0,
        clock: ManualClock | None = None,
    ) -> None:
        super().__init__(period=0.05, seed=seed, clock=clock)
        self.poses = poses
        self.dead_every = dead_every
        self.parameters: dict[str, str] = {"MarkType": "HLD1S", "MarkMode": "Alone"}
        self.index = 0
        self.sent: list[tuple[int, float, float, float, float] | None] = []

    def on_bytes(self, data: bytearray) -> None:
        while b"`" in data:
            end = data.index(b"`")
            start = data.rfind(b"~", 0, end)
            body = bytes(data[start + 1 : end]).decode() if start >= 0 else ""
            del data[: end + 1]
            self._command(body)

    def _command(self, body: str) -> None:
        if body == "#CalcStop":
            self.streaming = False
            self.send(b"~!CalcStop`")
        elif body == "#CalcStart":
            self.streaming = True
            self.send(b"~!CalcStart`")
        elif body == "#SetEnd":
            self.send(b"~!ParameterUpdate`")
        elif body.startswith("#") and "|" in body:
            name, value = body[1:].split("|", 1)
            self.parameters[name] = value
            self.send(f"~!{name}|{value}`".encode())
        elif body.startswith("@"):
            name = body[1:]
            self.send(f"~${name}|{self.parameters.get(name, '')}`".encode())

    def next_frame(self) -> bytes:
        self.index += 1
        if self.dead_every and self.index % self.dead_every == 0:
            self.sent.append(None)
            return b"~*DeadZone`"
        pose = self.poses[self.index % len(self.poses)]
        self.sent.append(pose)
        return pose_frame(*pose)

    def corrupt(self, frame: bytes) -> bytes:
        # the protocol has no checksum: a damaged field makes the frame unparseable
        if b"|" not in frame:
            return frame.replace(b"DeadZone", b"DeadZ0ne")
        return frame.replace(b"|", b"|x", 1)
