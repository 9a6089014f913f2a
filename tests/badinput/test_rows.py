"""Partly bad inputs: one bad cell in an otherwise good file is a counted bad row.

Generated over every column of the ``ilead lead`` sensor form × kinds of bad number
(non-finite, overflowing, huge, not a number; for encoders also a count of 10²³): the run
exits 0, writes its output, and reports exactly one bad row naming its line.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from intelligent_lead.kinematics.encoder import angles_to_counts
from tests.badinput.conftest import _invoke

SKELETON = ("left_shoulder", "right_shoulder", "torso")
HEADER = (
    ["t"]
    + [f"{j}_{a}" for j in SKELETON for a in "xyz"]
    + [f"enc_{k}" for k in range(1, 9)]
    + ["gyr_x", "gyr_y", "gyr_z", "acc_x", "acc_y", "acc_z"]
)
BAD_NUMBERS = {"nan": "nan", "inf": "inf", "overflow": "-1e400", "huge": "1e300", "text": "abc"}
BAD_ROW = 5  # index into the data rows; the file line is BAD_ROW + 2


def _sensor_rows() -> list[list[str]]:
    q = np.array([0.2, -0.6, 0.1, 0.9, 0.2, 0.4, 0.0, 0.0])
    counts = [str(c) for c in angles_to_counts(q)]
    skeleton = ["-0.2", "-1.0", "1.45", "0.2", "-1.0", "1.45", "0.0", "-1.0", "1.1"]
    imu = ["0.01", "0", "0", "0", "0", "9.81"]
    return [[f"{k / 100:.2f}", *skeleton, *counts, *imu] for k in range(20)]


def _cases() -> list[object]:
    cases = [
        pytest.param(column, value, id=f"{column}={label}")
        for column in HEADER
        for label, value in BAD_NUMBERS.items()
    ]
    cases += [pytest.param(f"enc_{k}", "1" + "0" * 23, id=f"enc_{k}=1e23") for k in range(1, 9)]
    return cases


@pytest.mark.parametrize(("column", "value"), _cases())
def test_one_bad_cell_is_one_counted_bad_row(column: str, value: str, tmp_path: Path) -> None:
    rows = _sensor_rows()
    rows[BAD_ROW][HEADER.index(column)] = value
    src, out = tmp_path / "s.csv", tmp_path / "o.csv"
    with src.open("w", newline="") as fh:
        csv.writer(fh).writerows([HEADER, *rows])
    before = src.read_bytes()
    res: Any = _invoke(["lead", str(src), "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "Traceback" not in res.output
    assert f":{BAD_ROW + 2}:" in res.stderr, res.stderr
    assert "1 bad row" in res.stderr, res.stderr
    assert out.is_file()
    assert src.read_bytes() == before
