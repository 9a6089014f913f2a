"""Lead board: frame layout, decoder fuzzing, sequence faults, stuck encoder, live on a pty."""

from __future__ import annotations

import random
from collections.abc import Iterator

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from intelligent_lead.errors import DeviceError
from intelligent_lead.io.drivers import LeadBoardConfig, ManualClock, open_device
from intelligent_lead.io.drivers.leadboard import (
    FRAME_SIZE,
    LeadBoardDecoder,
    LeadBoardDriver,
    LeadBoardFrame,
    count_step,
    encode_lead_frame,
)
from intelligent_lead.messages import EncoderReading, ForceReading, InputMessage, TrimPressed
from tests.io.emulators.base import Fault, poll_for, poll_repeatedly
from tests.io.emulators.leadboard import LeadBoardEmulator, lead_frame

COUNTS = (0, 1, 4095, 2048, 100, 200, 300, 0x8ABC)


def test_frame_layout_matches_the_documented_bytes() -> None:
    frame = LeadBoardFrame(seq=0x0102, time_us=0x03040506, counts=COUNTS, force=-2, flags=1)
    wire = encode_lead_frame(frame)
    assert FRAME_SIZE == len(wire) == 30
    assert wire[:3] == bytes.fromhex("A55A01")
    assert wire[3:5] == bytes.fromhex("0102")
    assert wire[5:9] == bytes.fromhex("03040506")
    assert wire[9:11] == bytes.fromhex("0000")
    assert wire[13:15] == bytes.fromhex("0FFF")
    assert wire[23:25] == bytes.fromhex("8ABC")
    assert wire[25:27] == bytes.fromhex("FFFE")
    assert wire[27] == 1
    assert wire == lead_frame(0x0102, 0x03040506, COUNTS, -2, 1)  # independent encoder
    assert LeadBoardDecoder().feed(wire) == [frame]
    with pytest.raises(DeviceError):
        encode_lead_frame(LeadBoardFrame(0, 0, (1, 2), 0, 0))
    with pytest.raises(DeviceError):
        encode_lead_frame(LeadBoardFrame(70000, 0, COUNTS, 0, 0))


def test_count_step_is_the_short_way_round() -> None:
    assert count_step(4095, 0) == 1
    assert count_step(0, 4095) == -1
    assert count_step(10, 20) == 10
    assert count_step(0, 2048) == -2048


def _frames(n: int, seed: int) -> list[LeadBoardFrame]:
    rng = random.Random(seed)
    return [
        LeadBoardFrame(
            seq=k,
            time_us=4000 * k,
            counts=tuple(rng.randrange(4096) for _ in range(8)),
            force=rng.randrange(-32768, 32768),
            flags=rng.randrange(4),
        )
        for k in range(n)
    ]


def test_decoder_counts_corrupt_and_cut_frames() -> None:
    a, b, c = (encode_lead_frame(f) for f in _frames(3, 1))
    bad = bytearray(b)
    bad[12] ^= 0x40
    d = LeadBoardDecoder()
    out = d.feed(b"\x00\x11junk" + a + bytes(bad) + c[:11] + c)
    assert [f.seq for f in out] == [0, 2]
    s = d.stats
    assert (s.frames_ok, s.checksum_errors, s.truncated) == (2, 1, 1)


@settings(max_examples=60, deadline=None)
@given(st.binary(max_size=400))
def test_decoder_never_raises_on_arbitrary_bytes(data: bytes) -> None:
    d = LeadBoardDecoder()
    for frame in d.feed(data):
        assert len(frame.counts) == 8  # anything decoded passed the CRC
    assert d.stats.bytes_discarded <= len(data)


@pytest.mark.parametrize("seed", range(5))
def test_every_valid_frame_survives_garbage_between_frames(seed: int) -> None:
    rng = random.Random(seed)
    frames = _frames(60, seed)
    stream = bytearray()
    for f in frames:
        # garbage that may hold sync bytes and frame-type bytes
        noise = bytes(rng.choice([0xA5, 0x5A, 0x01, rng.randrange(256)]) for _ in range(20))
        stream += noise[: rng.randrange(21)] + encode_lead_frame(f)
    d = LeadBoardDecoder()
    out: list[LeadBoardFrame] = []
    pos = 0
    while pos < len(stream):  # arbitrary read boundaries
        n = rng.randrange(1, 50)
        out += d.feed(bytes(stream[pos : pos + n]))
        pos += n
    assert out == frames


# ----------------------------------------------------------------- driver on a fake port
class FakePort:
    """A SerialPort that returns queued bytes."""

    def __init__(self) -> None:
        self.rx = bytearray()
        self.closed = False
        self.read_timeout = 0.0

    @property
    def in_waiting(self) -> int:
        return len(self.rx)

    def read(self, size: int) -> bytes:
        out = bytes(self.rx[:size])
        del self.rx[:size]
        return out

    def write(self, data: bytes) -> int:
        return len(data)

    def close(self) -> None:
        self.closed = True


def _board(
    frames: list[bytes], config: LeadBoardConfig | None = None
) -> tuple[LeadBoardDriver, FakePort, ManualClock]:
    port = FakePort()
    port.rx += frames[0]
    clock = ManualClock(100.0)
    driver = LeadBoardDriver(port, config, clock)  # type: ignore[arg-type]
    for f in frames[1:]:
        port.rx += f
    return driver, port, clock


def _drain(driver: LeadBoardDriver) -> list[InputMessage]:
    out: list[InputMessage] = []
    for _ in range(50):
        got = driver.poll(0.0)
        if not got and driver._port.in_waiting == 0:  # type: ignore[attr-defined]
            break
        out += got
    return out


def _f(seq: int, counts: tuple[int, ...] = (1,) * 8, force: int = 500, flags: int = 0) -> bytes:
    return lead_frame(seq, 4000 * seq, counts, force, flags)


def test_sequence_gaps_duplicates_reorder_and_wrap() -> None:
    seqs = [65533, 65534, 65535, 0, 0, 3, 2, 4, 5]  # wrap, duplicate, 1-2 lost, 2 late
    driver, _, _ = _board([_f(s) for s in seqs])
    msgs = _drain(driver)
    encoders = [m for m in msgs if isinstance(m, EncoderReading)]
    assert len(encoders) == 7  # 65533 65534 65535 0 3 4 5
    b = driver.board_stats
    assert (b.duplicates, b.out_of_order, b.lost, b.resets) == (1, 1, 2, 0)
    times = [m.t for m in encoders]
    assert times == sorted(times)


def test_board_reset_reanchors_without_counting_loss() -> None:
    frames = [_f(s) for s in range(100, 105)] + [_f(0, flags=2), _f(1)]
    driver, _, _ = _board(frames)
    msgs = _drain(driver)
    assert sum(isinstance(m, EncoderReading) for m in msgs) == 7
    b = driver.board_stats
    assert (b.resets, b.lost, b.out_of_order) == (1, 0, 0)


def test_force_schmitt_trigger_and_trim_edge() -> None:
    forces = [500, 150, 50, 150, 300]  # 5 N, 1.5 N, 0.5 N, 1.5 N, 3 N at 0.01 N/unit
    flags = [0, 1, 1, 0, 1]
    frames = [_f(k, force=f, flags=g) for k, (f, g) in enumerate(zip(forces, flags, strict=True))]
    driver, _, _ = _board(frames)
    msgs = _drain(driver)
    force = [m for m in msgs if isinstance(m, ForceReading)]
    assert [m.force for m in force] == pytest.approx([5.0, 1.5, 0.5, 1.5, 3.0])
    assert [m.attached for m in force] == [True, True, False, False, True]
    assert sum(isinstance(m, TrimPressed) for m in msgs) == 2  # rising edges at 1 and 4


def test_stuck_encoder_withholds_readings_until_it_moves() -> None:
    config = LeadBoardConfig(stuck_time=0.1, stuck_motion=40)
    frames = []
    for k in range(60):  # 0.24 s at 4 ms; joint 2 frozen for the first 40 frames
        counts = [(4090 + k) % 4096] * 8  # the others move through the wrap
        counts[2] = 7 if k < 40 else k
        frames.append(_f(k, tuple(counts)))
    driver, _, _ = _board(frames, config)
    msgs = _drain(driver)
    readings = [m for m in msgs if isinstance(m, EncoderReading)]
    withheld = driver.board_stats.stuck_frames
    # stuck once 0.1 s (25 frames) passed with the others moving 1 count per frame each
    assert 10 <= withheld <= 16
    assert len(readings) + withheld == 60
    assert driver.stuck_joints == ()
    assert int(readings[-1].counts[0]) == (4090 + 59) % 4096  # wrapped counts pass


def test_still_lead_is_not_stuck_and_invalid_count_withheld() -> None:
    config = LeadBoardConfig(stuck_time=0.05, stuck_motion=10)
    frames = [_f(k) for k in range(40)]  # nothing moves: a lead held still is fine
    frames.append(_f(40, (1, 1, 1, 0x8001, 1, 1, 1, 1)))
    driver, _, _ = _board(frames, config)
    msgs = _drain(driver)
    assert sum(isinstance(m, EncoderReading) for m in msgs) == 40
    b = driver.board_stats
    assert (b.stuck_frames, b.invalid_counts) == (0, 1)
    assert sum(isinstance(m, ForceReading) for m in msgs) == 41


def test_silent_port_is_refused_at_open() -> None:
    class Silent(FakePort):
        def __init__(self, clock: ManualClock) -> None:
            super().__init__()
            self.clock = clock

        def read(self, size: int) -> bytes:
            self.clock.advance(0.01)
            return b""

    clock = ManualClock()
    port = Silent(clock)
    with pytest.raises(DeviceError, match="no valid frame"):
        LeadBoardDriver(port, None, clock)  # type: ignore[arg-type]
    assert port.closed


@pytest.mark.parametrize(
    "kwargs",
    [{"force_scale": 0.0}, {"attach_threshold": 0.5}, {"stuck_time": 0.0}, {"reorder_window": 0}],
)
def test_bad_config_is_refused(kwargs: dict[str, float]) -> None:
    with pytest.raises(DeviceError):
        LeadBoardConfig(**kwargs)  # type: ignore[arg-type]


# ----------------------------------------------------------------- live on a pseudo-terminal
@pytest.fixture
def board() -> Iterator[LeadBoardEmulator]:
    pytest.importorskip("serial")
    emu = LeadBoardEmulator(start_seq=65400, start_us=2**32 - 300_000).start()
    try:
        yield emu
    finally:
        emu.stop()


def test_board_counts_force_and_faults() -> None:
    clock = ManualClock(100.0)
    board = LeadBoardEmulator(start_seq=65400, start_us=2**32 - 300_000, clock=clock)
    config = LeadBoardConfig(timeout=1.0)
    driver = open_device("lead", board.port(config.read_timeout), config, clock)
    assert isinstance(driver, LeadBoardDriver)
    try:
        msgs = poll_for(driver, clock, 0.4)  # crosses the seq and µs wraps
        board.skip(5)
        msgs += poll_for(driver, clock, 0.1)
        board.duplicate(3)
        board.swap(2)
        msgs += poll_for(driver, clock, 0.1)
        board.set_fault(Fault.GARBAGE, 10)
        msgs += poll_for(driver, clock, 0.1)
        board.set_fault(Fault.CORRUPT, 4)
        msgs += poll_for(driver, clock, 0.2)
    finally:
        driver.close()
    enc = [m for m in msgs if isinstance(m, EncoderReading)]
    # every frame the board put on the wire is one reading, except the 4 corrupted, the
    # 2 swapped ones that came late (dropped), and the last, still in flight (the driver's
    # one-byte read at the window's end took only its first byte); the copies are dropped
    assert len(enc) == len(board.sent) - 4 - 2 - 1
    sent = {seq: counts for seq, _, counts in board.sent}
    # every reading is exactly one frame the board sent (matched by its counts)
    sent_counts = set(sent.values())
    assert all(tuple(int(c) for c in m.counts) in sent_counts for m in enc)
    b = driver.board_stats
    assert b.lost == 5 + 2 + 4  # seq gaps: skipped, swapped (late), corrupted
    assert b.duplicates == 3
    assert b.out_of_order == 2
    assert driver.stats.checksum_errors == 4
    assert driver.stats.resyncs >= 1
    times = np.array([m.t for m in enc])
    assert np.all(np.diff(times) > 0)
    force = [m for m in msgs if isinstance(m, ForceReading)]
    assert force
    assert all(m.force == pytest.approx(8.0) and m.attached for m in force)


def test_live_board_streams_over_the_pty(board: LeadBoardEmulator) -> None:
    driver = open_device("lead", board.path, LeadBoardConfig(timeout=1.0))
    assert isinstance(driver, LeadBoardDriver)
    enc: list[EncoderReading] = []
    try:
        while len(enc) < 50:  # a stall raises after the driver's timeout
            enc += [m for m in driver.poll(0.1) if isinstance(m, EncoderReading)]
    finally:
        driver.close()
    with board.frames_lock:
        sent_counts = {counts for _, _, counts in board.sent}
    assert all(tuple(int(c) for c in m.counts) in sent_counts for m in enc)
    assert np.all(np.diff([m.t for m in enc]) > 0)


def test_stalled_and_unplugged_board_raise(board: LeadBoardEmulator) -> None:
    driver = open_device("lead", board.path, LeadBoardConfig(timeout=0.3))
    board.set_fault(Fault.STALL)
    with pytest.raises(DeviceError, match="no valid data"):
        poll_repeatedly(driver)
    driver.close()
