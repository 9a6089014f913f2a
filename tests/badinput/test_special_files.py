"""Paths that are not files: FIFOs, devices and links to them, as inputs and as outputs.

Before these checks a FIFO given as ``gps-ins``' CSV, ``navigate``'s map, a map's image, a
sweep spec or a log's ``.mcap`` blocked for ever; ``/dev/zero`` there read until the memory
ran out; and ``-o`` naming a device node (``-o /dev/null`` as root) replaced the node by a
regular file, because an atomic write renames its temporary file over the target.
"""

from __future__ import annotations

import os
import shutil
import stat
from collections.abc import Callable
from pathlib import Path

import pytest

from tests.badinput import fixtures
from tests.badinput.conftest import expect_bad_input
from tests.badinput.test_files import COMMANDS, _argv


def _fifo(path: Path) -> Path:
    os.mkfifo(path)
    return path


def _zero_link(path: Path) -> Path:
    os.symlink("/dev/zero", path)
    return path


SPECIAL: dict[str, Callable[[Path], Path]] = {"fifo": _fifo, "dev_zero": _zero_link}


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", sorted(SPECIAL))
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_special_file_as_input(
    command: str, kind: str, tmp_path: Path, good: dict[str, Path]
) -> None:
    bad = SPECIAL[kind](tmp_path / "input.csv")
    (tmp_path / "out").mkdir()
    argv = _argv(COMMANDS[command], {**good, "X": bad, "out": tmp_path / "out"})
    expect_bad_input(argv, list(good.values()), seconds=10, megabytes=50)


def _char_device(path: Path) -> Path:
    try:
        os.mknod(path, 0o644 | stat.S_IFCHR, os.makedev(1, 3))  # a copy of /dev/null
    except PermissionError:
        pytest.skip("creating a device node needs root")
    return path


OUTPUT_NODES: dict[str, Callable[[Path], Path]] = {"fifo": _fifo, "char_device": _char_device}
OUTPUT_COMMANDS = {
    "ahrs": ["ahrs", "{imu}", "-o", "{O}"],
    "gps-ins": ["gps-ins", "{imu}", "{gps}", "-o", "{O}"],
    "navigate": ["navigate", "{map}", "--start", "1,0.8,0", "--goal", "8,0.8", "--json", "{O}"],
    "ahrs-demo": ["ahrs", "--demo", "{O}", "-o", "{O}.csv"],
}


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", sorted(OUTPUT_NODES))
@pytest.mark.parametrize("command", sorted(OUTPUT_COMMANDS))
def test_special_file_as_output_is_left_alone(
    command: str, kind: str, tmp_path: Path, good: dict[str, Path]
) -> None:
    node = OUTPUT_NODES[kind](tmp_path / "node")
    mode = node.lstat().st_mode
    expect_bad_input(_argv(OUTPUT_COMMANDS[command], {**good, "O": node}), list(good.values()))
    assert node.lstat().st_mode == mode, "the node was replaced"


def _map_with_image(folder: Path, make: Callable[[Path], Path], name: str) -> Path:
    yaml = fixtures.map_yaml(folder)
    text = yaml.read_text(encoding="utf-8")
    image = next(line.split(":", 1)[1].strip() for line in text.splitlines() if "image" in line)
    yaml.write_text(text.replace(image, name), encoding="utf-8")
    make(folder / name)
    return yaml


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", sorted(SPECIAL))
def test_map_image_that_is_not_a_file(kind: str, tmp_path: Path) -> None:
    yaml = _map_with_image(tmp_path, SPECIAL[kind], "image.pgm")
    expect_bad_input(
        ["navigate", str(yaml), "--start", "1,0.8,0", "--goal", "8,0.8"],
        [yaml],
        names=["image.pgm", "not a regular file"],
    )


@pytest.mark.timeout(60)
@pytest.mark.parametrize("kind", sorted(SPECIAL))
def test_log_whose_mcap_is_not_a_file(kind: str, tmp_path: Path, good: dict[str, Path]) -> None:
    log = tmp_path / "log"
    log.mkdir()
    SPECIAL[kind](log / "log.mcap")
    for argv in (["log", "info", str(log)], ["replay", str(log), "-o", str(tmp_path / "rp")]):
        expect_bad_input(argv, names=["log.mcap", "not a regular file"])


@pytest.mark.timeout(60)
def test_log_whose_metadata_is_a_fifo(tmp_path: Path, good: dict[str, Path]) -> None:
    """The records are still readable; the summary says what is wrong with the metadata."""
    from tests.badinput.conftest import _invoke

    log = tmp_path / "log"
    log.mkdir()
    shutil.copy(next(good["log"].glob("*.mcap")), log / "log.mcap")
    _fifo(log / "metadata.yaml")
    result: object = _invoke(["log", "info", str(log)])
    assert getattr(result, "exit_code", None) == 0, getattr(result, "output", "")
    assert "metadata.yaml is a FIFO" in getattr(result, "output", "")


def _loop(path: Path) -> Path:
    os.symlink(path.with_name("loop_b"), path)
    os.symlink(path, path.with_name("loop_b"))
    return path


@pytest.mark.parametrize("below", [False, True], ids=["the_loop", "below_the_loop"])
@pytest.mark.parametrize("command", sorted(COMMANDS))
def test_symlink_loop_as_input(
    command: str, below: bool, tmp_path: Path, good: dict[str, Path]
) -> None:
    """``replay LOOP`` raised RuntimeError (a traceback) while resolving the output."""
    loop = _loop(tmp_path / "input.csv")
    bad = loop / "x.csv" if below else loop
    (tmp_path / "out").mkdir()
    argv = _argv(COMMANDS[command], {**good, "X": bad, "out": tmp_path / "out"})
    expect_bad_input(argv, list(good.values()), names=["loop of symbolic links"])


@pytest.mark.parametrize("command", sorted(OUTPUT_COMMANDS))
def test_symlink_loop_as_output(command: str, tmp_path: Path, good: dict[str, Path]) -> None:
    loop = _loop(tmp_path / "node")
    expect_bad_input(
        _argv(OUTPUT_COMMANDS[command], {**good, "O": loop}),
        list(good.values()),
        names=["loop of symbolic links"],
    )
    assert loop.is_symlink(), "the link was replaced"


@pytest.mark.parametrize("image", ["folder", "loop", "no_suffix"])
def test_map_image_of_no_image_type_is_named(image: str, tmp_path: Path) -> None:
    """A map image that was a folder or a link loop gave "unsupported map image type ''"
    without naming the image."""
    make = {"folder": _mkdir, "loop": _loop, "no_suffix": _text}[image]
    yaml = _map_with_image(tmp_path, make, "image")
    expect_bad_input(
        ["navigate", str(yaml), "--start", "1,0.8,0", "--goal", "8,0.8"],
        [yaml],
        names=[str(tmp_path / "image")],
    )


def _mkdir(path: Path) -> Path:
    path.mkdir()
    return path


def _text(path: Path) -> Path:
    path.write_text("P2\n1 1\n255\n0\n", encoding="ascii")
    return path
