"""Bad values inside otherwise good inputs: command-line joint angles and CSV rows.

``ilead kinematics --joints``: every joint × non-finite, huge or non-numeric values is
refused naming the option. ``ilead gps-ins``: one bad cell in any column of either file is
a skipped, counted row (exit 0, input unchanged); the same cell in every row is an error.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

import pytest

from tests.badinput.conftest import _invoke, expect_bad_input

JOINT_VALUES = {"nan": "nan", "inf": "inf", "1e308": "1e308", "-1e20": "-1e20",
                "13rad": "13", "text": "x"}  # fmt: skip


@pytest.mark.parametrize("label", sorted(JOINT_VALUES))
@pytest.mark.parametrize("joint", range(8))
def test_kinematics_joint_refused(joint: int, label: str) -> None:
    q = ["0.1"] * 8
    q[joint] = JOINT_VALUES[label]
    expect_bad_input(["kinematics", "--joints", ",".join(q)], names=["joints"])


IMU_HEADER = ["t", "gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"]
GPS_HEADER = ["t", "lat", "lon", "height"]
BAD_CELLS = {"overflow": "1e400", "text": "abc"}


def _imu_rows() -> list[list[str]]:
    return [[f"{k / 100:.2f}", "0", "0", "0", "0", "0", "-9.81"] for k in range(150)]


def _gps_rows() -> list[list[str]]:
    return [[f"{k / 5:.1f}", "37.45", "126.95", "40"] for k in range(8)]


def _write(path: Path, header: list[str], rows: list[list[str]]) -> Path:
    path.write_text("\n".join(",".join(r) for r in [header, *rows]) + "\n", encoding="utf-8")
    return path


def _files(tmp: Path, which: str, column: str, value: str, every: bool) -> tuple[Path, Path]:
    imu, gps = _imu_rows(), _gps_rows()
    rows, header = (imu, IMU_HEADER) if which == "imu" else (gps, GPS_HEADER)
    for r in rows if every else rows[3:4]:
        r[header.index(column)] = value
    return _write(tmp / "imu.csv", IMU_HEADER, imu), _write(tmp / "gps.csv", GPS_HEADER, gps)


CELLS = [("imu", c) for c in IMU_HEADER] + [("gps", c) for c in GPS_HEADER]


@pytest.mark.parametrize("label", sorted(BAD_CELLS))
@pytest.mark.parametrize(("which", "column"), CELLS)
def test_gps_ins_one_bad_row_is_counted(
    which: str, column: str, label: str, tmp_path: Path
) -> None:
    imu, gps = _files(tmp_path, which, column, BAD_CELLS[label], every=False)
    digest = {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (imu, gps)}
    res: Any = _invoke(["gps-ins", str(imu), str(gps), "-o", str(tmp_path / "o.csv")])
    assert res.exit_code == 0, res.output
    assert f"{which}.csv:5:" in res.stderr, res.stderr
    assert "1 bad row(s) skipped" in res.stdout, res.stdout
    assert {p: hashlib.sha256(p.read_bytes()).hexdigest() for p in (imu, gps)} == digest


@pytest.mark.parametrize(("which", "column"), CELLS)
def test_gps_ins_all_bad_rows_refused(which: str, column: str, tmp_path: Path) -> None:
    imu, gps = _files(tmp_path, which, column, "nan", every=True)
    expect_bad_input(
        ["gps-ins", str(imu), str(gps), "-o", str(tmp_path / "o.csv")],
        [imu, gps],
        names=[f"{which}.csv:2:", "every one"],
    )
