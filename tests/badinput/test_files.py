"""Every input file of every command, replaced by generated garbage; every output file
pointed at an input or at a place that cannot be written."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from tests.badinput.conftest import expect_bad_input


def _write(data: bytes) -> Callable[[Path], Path]:
    def make(path: Path) -> Path:
        path.write_bytes(data)
        return path

    return make


def _directory(path: Path) -> Path:
    path.mkdir()
    return path


def _missing(path: Path) -> Path:
    return path


GARBAGE: dict[str, Callable[[Path], Path]] = {
    "binary": _write(np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8).tobytes()),
    "empty": _write(b""),
    "utf16": _write("t,gyr_x,acc_x\n1,2,3\n".encode("utf-16")),
    "nul": _write(b"\x00" * 2048),
    "text": _write(b"hello, world\n" * 20),
    "long_line": _write(b"a," * 300_000),
    "deep": _write(b"[" * 50_000 + b"\n"),
    "huge_numbers": _write(b"t,a,b\n1e400,1e400,1e400\n-1e400,nan,inf\n"),
    "latin1": _write("t,caf\xe9\n1,2\n".encode("latin-1")),
    "directory": _directory,
    "missing": _missing,
}

# Commands with an input slot "{X}" (the garbage) and, where needed, a valid other input.
COMMANDS: dict[str, list[str]] = {
    "ahrs": ["ahrs", "{X}", "-o", "{out}/o.csv"],
    "gps-ins-imu": ["gps-ins", "{X}", "{gps}", "-o", "{out}/o.csv"],
    "gps-ins-gps": ["gps-ins", "{imu}", "{X}", "-o", "{out}/o.csv"],
    "lead": ["lead", "{X}", "-o", "{out}/o.csv"],
    "navigate-map": ["navigate", "{X}", "--start", "1,0.8,0", "--goal", "8,0.8"],
    "navigate-robot": [
        "navigate",
        "{map}",
        "--start",
        "1,0.8,0",
        "--goal",
        "8,0.8",
        "--robot",
        "{X}",
    ],
    "run-scenario": ["run", "sensor-outputs", "--scenario", "{X}", "--out", "{out}/r", "--no-log"],
    "sweep-spec": ["sweep", "{X}", "--out", "{out}/s.sqlite", "--quiet"],
    "sweep-report": ["sweep", "report", "{X}", "--out", "{out}/rep"],
    "log-info": ["log", "info", "{X}"],
    "log-verify": ["log", "info", "--verify", "{X}"],
    "replay": ["replay", "{X}", "-o", "{out}/rp"],
    "replay-scenario": ["replay", "{log}", "--scenario", "{X}", "-o", "{out}/rp"],
    "live-scenario": ["live", "--scenario", "{X}"],
}


def _argv(template: list[str], values: dict[str, Path]) -> list[str]:
    return [a.format(**{k: str(v) for k, v in values.items()}) for a in template]


@pytest.mark.parametrize("kind", sorted(GARBAGE))
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_garbage_input(command: str, kind: str, tmp_path: Path, good: dict[str, Path]) -> None:
    suffix = {"navigate-map": ".yaml", "sweep-report": ".sqlite"}.get(command, ".toml")
    if command in ("ahrs", "lead") or command.startswith("gps-ins"):
        suffix = ".csv"
    bad = GARBAGE[kind](tmp_path / f"input{suffix}")
    (tmp_path / "out").mkdir()
    argv = _argv(COMMANDS[command], {**good, "X": bad, "out": tmp_path / "out"})
    inputs = [bad, *good.values()]
    expect_bad_input(argv, inputs)


OUTPUT_COMMANDS = {
    "ahrs": ["ahrs", "{imu}", "-o", "{O}"],
    "gps-ins": ["gps-ins", "{imu}", "{gps}", "-o", "{O}"],
    "navigate": ["navigate", "{map}", "--start", "1,0.8,0", "--goal", "8,0.8", "--json", "{O}"],
}


def _hard_link(src: Path, dst: Path) -> Path:
    os.link(src, dst)
    return dst


def _outputs(good: dict[str, Path], tmp: Path) -> dict[str, Path]:
    link = tmp / "link.csv"
    os.symlink(good["imu"], link)
    return {
        "same_as_input": good["imu"],
        "symlink_to_input": link,
        "dotted_input": good["imu"].parent / "." / good["imu"].name,
        "relative_input": Path(os.path.relpath(good["imu"])),
        "hard_link_to_input": _hard_link(good["imu"], tmp / "hard.csv"),
        "map_yaml": good["map"],
        "map_image": good["map"].with_suffix(".pgm"),
        "directory": tmp,
        "parent_is_file": good["imu"] / "no" / "o.csv",  # missing folders are created
        "proc": Path("/proc/ilead-no-such/o.csv"),
    }


@pytest.mark.parametrize(
    "where",
    ["same_as_input", "symlink_to_input", "dotted_input", "relative_input",
     "hard_link_to_input", "map_yaml", "map_image", "directory", "parent_is_file", "proc"],
)  # fmt: skip
@pytest.mark.parametrize("command", sorted(OUTPUT_COMMANDS))
def test_unusable_output(command: str, where: str, tmp_path: Path, good: dict[str, Path]) -> None:
    target = _outputs(good, tmp_path)[where]
    if command == "navigate" and where.endswith("input"):
        target = good["map"]
    if command != "navigate" and where in ("map_yaml", "map_image"):
        target = good["imu"]
    argv = _argv(OUTPUT_COMMANDS[command], {**good, "O": target})
    expect_bad_input(argv, list(good.values()))
