"""A sample of the corpus as real processes: the exit path of ``python -m intelligent_lead``
under an address-space limit (``RLIMIT_AS``), for the inputs that used to exhaust memory
or never end."""

from __future__ import annotations

import os
import resource
import struct
import subprocess
import sys
import zlib
from pathlib import Path

import pytest

LIMIT_BYTES = 3 * 2**30  # address space, not resident memory: numpy and BLAS reserve some
TIMEOUT_S = 120


def _limit() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (LIMIT_BYTES, LIMIT_BYTES))


def _run(argv: list[str], inputs: list[Path], code: int = 2) -> str:
    before = {p: p.read_bytes() for p in inputs}
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src")}
    proc = subprocess.run(
        [sys.executable, "-m", "intelligent_lead", *argv],
        capture_output=True,
        text=True,
        timeout=TIMEOUT_S,
        preexec_fn=_limit,
        env=env,
        check=False,
    )
    shown = f"{argv}\n{proc.stdout}\n{proc.stderr}"
    assert proc.returncode == code, shown
    assert "Traceback" not in proc.stderr, shown
    if code == 2:
        assert [ln for ln in proc.stderr.splitlines() if ln.startswith("error: ")], shown
    assert {p: p.read_bytes() for p in inputs} == before
    return proc.stderr


def _png_bomb(path: Path, side: int) -> Path:
    """A valid PNG header of side × side grey pixels whose data compresses to almost nothing."""

    def chunk(kind: bytes, data: bytes) -> bytes:
        return (
            struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))
        )

    row = b"\x00" + b"\xff" * side
    compressor = zlib.compressobj(9)
    data = b"".join(compressor.compress(row) for _ in range(64)) + compressor.flush()
    ihdr = struct.pack(">IIBBBBB", side, side, 8, 0, 0, 0, 0)
    path.write_bytes(b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", ihdr) + chunk(b"IDAT", data)
                     + chunk(b"IEND", b""))  # fmt: skip
    return path


def test_decompression_bomb_map(tmp_path: Path) -> None:
    image = _png_bomb(tmp_path / "bomb.png", 30_000)
    yaml = tmp_path / "map.yaml"
    yaml.write_text(
        "image: bomb.png\nresolution: 0.05\norigin: [0, 0, 0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n",
        encoding="utf-8",
    )
    err = _run(["navigate", str(yaml), "--start", "1,1,0", "--goal", "2,2"], [image, yaml])
    assert "30000" in err


def test_time_jump_in_lead_csv(tmp_path: Path) -> None:
    cols = ["t", *(f"enc_{k}" for k in range(1, 9)), "gyr_x", "gyr_y", "gyr_z", "acc_x",
            "acc_y", "acc_z", "torso_x", "torso_y", "torso_z"]  # fmt: skip
    rows = [[t, *["100"] * 8, "0", "0", "0", "0", "0", "9.8", "0", "-1", "1"] for t in ("0", "1e9")]
    src = tmp_path / "lead.csv"
    src.write_text("\n".join(",".join(r) for r in [cols, *rows]) + "\n", encoding="utf-8")
    # Partly bad: the good row is processed, the jump is counted as a bad row, in bounded
    # time and memory (it used to generate outputs across the 10⁹ s gap forever).
    err = _run(["lead", str(src), "-o", str(tmp_path / "o.csv")], [src], code=0)
    assert ":3: t = 1000000000.0 jumps" in err
    assert "1 bad rows" in err


@pytest.mark.parametrize(
    "argv",
    [
        ["replay", "LOG", "--rate", "1e6"],
        ["run", "sensor-outputs", "--max-duration", "1e308"],
        ["navigate", "MAP", "--start", "0,0,0", "--goal", "1,1", "--laser-step", "1e-5"],
        ["ahrs", "IN", "-o", "IN"],
        ["gps-ins", "IN", "IN", "-o", "IN"],
        ["monitor", "--seed", "-1"],
    ],
    ids=["replay-rate", "duration", "beams", "ahrs-same-file", "gps-ins-same-file", "seed"],
)
def test_bounded_options(argv: list[str], tmp_path: Path) -> None:
    src = tmp_path / "in.csv"
    src.write_text("t,gyr_x\n0,0\n", encoding="utf-8")
    subs = {"LOG": str(tmp_path / "log"), "MAP": str(tmp_path / "m.yaml"), "IN": str(src)}
    _run([subs.get(a, a) for a in argv], [src])
