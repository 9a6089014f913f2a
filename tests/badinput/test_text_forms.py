"""CSV inputs as spreadsheets and loggers write them, and clocks in the wrong unit.

The same rows saved with CRLF or CR line endings, a UTF-8 byte-order mark (Excel's "CSV
UTF-8"), as UTF-16 with or without its mark, with quoted cells, ``#`` comment lines before the
header or a trailing comma on every line are the same recording: each command must give
byte for byte the output it gives for the plain file (before, a byte-order mark read as
part of the first column's name, ``ahrs`` read quoted numbers as NaN and a comment line
as its header, ``lead`` refused a trailing comma's unnamed column). A compressed file
with a ``.csv`` name is named as such. A time column in milliseconds (a median step of
10 "s" for a 100 Hz IMU) is refused instead of being integrated as seconds (``lead``'s
sensor form generated 300 outputs per row from it).
"""

from __future__ import annotations

import csv
import gzip
import io
import re
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from tests.badinput import fixtures
from tests.badinput.conftest import _invoke, expect_bad_input
from tests.badinput.test_rows import HEADER, _sensor_rows


def _lines(text: str) -> list[str]:
    return text.splitlines()


def _quote_cells(line: str) -> str:
    return ",".join(f'"{c}"' for c in line.split(","))


FORMS: dict[str, Callable[[str], bytes]] = {
    "crlf": lambda s: s.replace("\n", "\r\n").encode(),
    "cr": lambda s: s.replace("\n", "\r").encode(),
    "utf8_bom": lambda s: b"\xef\xbb\xbf" + s.encode(),
    "utf8_bom_crlf": lambda s: b"\xef\xbb\xbf" + s.replace("\n", "\r\n").encode(),
    "utf16": lambda s: s.encode("utf-16"),
    "utf16_be_crlf": lambda s: b"\xfe\xff" + s.replace("\n", "\r\n").encode("utf-16-be"),
    "utf16_le_no_mark": lambda s: s.encode("utf-16-le"),
    "utf16_be_no_mark": lambda s: s.encode("utf-16-be"),
    "quoted_cells": lambda s: ("\n".join(_quote_cells(ln) for ln in _lines(s)) + "\n").encode(),
    "comments_first": lambda s: ("# logger v2\n# rate 100 Hz\n" + s).encode(),
    "trailing_comma": lambda s: ("\n".join(ln + "," for ln in _lines(s)) + "\n").encode(),
    "blank_lines": lambda s: ("\n\n".join(_lines(s)) + "\n\n").encode(),
}


def _argv(command: str, src: Path, gps: Path, out: Path) -> list[str]:
    if command == "gps-ins":
        return ["gps-ins", str(src), str(gps), "-o", str(out)]
    return [command, str(src), "-o", str(out)]


def _plain(command: str, folder: Path) -> Path:
    if command == "lead":
        return fixtures.lead_csv(folder / "plain.csv")
    return fixtures.imu_csv(folder / "plain.csv", rows=120)


@pytest.mark.parametrize("form", sorted(FORMS))
@pytest.mark.parametrize("command", ["ahrs", "gps-ins", "lead"])
def test_same_rows_in_another_text_form_give_the_same_output(
    command: str, form: str, tmp_path: Path
) -> None:
    plain = _plain(command, tmp_path)
    gps = fixtures.gps_csv(tmp_path / "gps.csv")
    variant = tmp_path / "variant.csv"
    variant.write_bytes(FORMS[form](plain.read_text(encoding="utf-8")))
    before = variant.read_bytes()
    expected: Any = _invoke(_argv(command, plain, gps, tmp_path / "expected.csv"))
    assert expected.exit_code == 0, expected.output
    got: Any = _invoke(_argv(command, variant, gps, tmp_path / "got.csv"))
    assert got.exit_code == 0, got.output
    assert (tmp_path / "got.csv").read_bytes() == (tmp_path / "expected.csv").read_bytes()
    assert variant.read_bytes() == before


def _zip(data: bytes) -> bytes:
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w") as archive:
        archive.writestr("imu.csv", data)
    return buffer.getvalue()


PACKED: dict[str, tuple[Callable[[bytes], bytes], str]] = {
    "gzip": (gzip.compress, "gzip-compressed"),
    "zip": (_zip, "ZIP archive"),
}


@pytest.mark.parametrize("packing", sorted(PACKED))
@pytest.mark.parametrize("command", ["ahrs", "gps-ins", "lead"])
def test_compressed_csv_is_named_as_such(command: str, packing: str, tmp_path: Path) -> None:
    pack, named = PACKED[packing]
    src = tmp_path / "packed.csv"
    src.write_bytes(pack(_plain(command, tmp_path).read_bytes()))
    gps = fixtures.gps_csv(tmp_path / "gps.csv")
    argv = _argv(command, src, gps, tmp_path / "o.csv")
    expect_bad_input(argv, [src, gps], names=["packed.csv", named])
    assert not (tmp_path / "o.csv").exists()


def _imu_in(unit: float, path: Path) -> Path:
    rows = [f"{k * 0.01 * unit:.6g},0.01,0,0,0,0,-9.81" for k in range(120)]
    path.write_text("t,gyr_x,gyr_y,gyr_z,acc_x,acc_y,acc_z\n" + "\n".join(rows) + "\n")
    return path


def _sensor_csv_in(unit: float, path: Path) -> Path:
    rows = _sensor_rows()
    for k, row in enumerate(rows):
        row[0] = f"{k * 0.01 * unit:.6g}"
    with path.open("w", newline="") as fh:
        csv.writer(fh).writerows([HEADER, *rows])
    return path


@pytest.mark.timeout(60)
@pytest.mark.parametrize("unit", [1e3, 1e6, 1e9], ids=["ms", "us", "ns"])
@pytest.mark.parametrize("command", ["ahrs", "gps-ins", "lead"])
def test_time_in_milliseconds_is_refused(command: str, unit: float, tmp_path: Path) -> None:
    make = _sensor_csv_in if command == "lead" else _imu_in
    src = make(unit, tmp_path / "clock.csv")
    gps = tmp_path / "gps.csv"
    rows = [f"{k * 0.1 * unit:.6g},37.45,126.95,40" for k in range(5)]
    gps.write_text("t,lat,lon,height\n" + "\n".join(rows) + "\n", encoding="utf-8")
    argv = _argv(command, src, gps, tmp_path / "o.csv")
    expect_bad_input(argv, [src, gps], names=["clock.csv", "milliseconds"], seconds=10)
    assert not (tmp_path / "o.csv").exists()


@pytest.mark.parametrize("command", ["ahrs", "gps-ins", "lead"])
def test_the_same_recording_in_seconds_is_read(command: str, tmp_path: Path) -> None:
    """The refusal above is the unit, not the file: the seconds version runs."""
    make = _sensor_csv_in if command == "lead" else _imu_in
    src = make(1.0, tmp_path / "clock.csv")
    gps = fixtures.gps_csv(tmp_path / "gps.csv")
    res: Any = _invoke(_argv(command, src, gps, tmp_path / "o.csv"))
    assert res.exit_code == 0, res.output
    assert (tmp_path / "o.csv").is_file()


@pytest.mark.parametrize(
    ("loader", "shipped"),
    [
        ("scenario", "src/intelligent_lead/sim/scenarios/guide_dog.toml"),
        ("robot", "src/intelligent_lead/sim/scenarios/robots/guide_robot.toml"),
        ("spec", "src/intelligent_lead/studies/specs/smoke.toml"),
    ],
)
def test_toml_files_with_a_byte_order_mark_read_as_without(
    loader: str, shipped: str, tmp_path: Path
) -> None:
    """Windows editors save TOML with a UTF-8 byte-order mark; the scenario, robot and
    sweep-spec loaders read it as the same file (before: "invalid TOML … line 1")."""
    from intelligent_lead.sim.robot import load_robot_config
    from intelligent_lead.sim.scenario import load_scenario
    from intelligent_lead.studies.spec import load_spec

    load: dict[str, Callable[[Path], Any]] = {
        "scenario": load_scenario,
        "robot": load_robot_config,
        "spec": load_spec,
    }
    source = Path(__file__).parents[2] / shipped
    marked = tmp_path / source.name
    marked.write_bytes(b"\xef\xbb\xbf" + source.read_bytes().replace(b"\n", b"\r\n"))

    def described(path: Path) -> str:  # the values, without the path and object addresses
        return re.sub(r" at 0x[0-9a-f]+", "", repr(load[loader](path)).replace(str(path), "P"))

    assert described(marked) == described(source)
