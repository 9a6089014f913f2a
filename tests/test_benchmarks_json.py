"""``python -m benchmarks --json``: every table row and target as JSON objects.

The harness is driven with hand-made rows (no timing), and the runner's command line is
checked for its bad-usage exits; the numbers are the ones fed in, not measured.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from benchmarks import __main__ as runner
from benchmarks import _harness

KEYS = {"benchmark", "measure", "ours", "peer", "ratio", "unit", "target", "status"}


@pytest.fixture(autouse=True)
def _fresh() -> Iterator[None]:
    tables, targets = list(_harness._TABLES), list(_harness._TARGETS)
    _harness._TABLES.clear()
    _harness._TARGETS.clear()
    yield
    _harness._TABLES[:] = tables
    _harness._TARGETS[:] = targets
    _harness.begin("")


def _record() -> None:
    _harness.begin("demo")
    _harness.print_table(
        "demo table",
        [
            _harness.Row("time per call", 2.0, 10.0, "µs", "peerlib 1.0"),
            _harness.Row("no peer here", 3.0, None, "ms"),
            _harness.Row("missing peer", 1.0, None, "µs", "gonelib"),
        ],
    )
    _harness.check_target("5× faster than peerlib", "5.00×", True, measure="time per call")
    _harness.check_target("beats gonelib", "gonelib missing", None, measure="missing peer")
    _harness.check_target("free-standing target", "42", False)
    _harness.begin("")


def test_rows_carry_targets_and_status(capsys: pytest.CaptureFixture[str]) -> None:
    _record()
    rows = _harness.json_rows()
    assert all(set(r) >= KEYS for r in rows)
    by = {(r["measure"]): r for r in rows}
    first = by["time per call"]
    assert first["benchmark"] == "demo"
    assert first["ours"] == 2.0
    assert first["peer"] == 10.0
    assert first["ratio"] == 5.0
    assert first["target"] == "5× faster than peerlib"
    assert first["status"] == "PASS"
    assert by["no peer here"]["target"] is None
    assert by["no peer here"]["status"] == "n/a"
    assert by["no peer here"]["peer"] is None
    assert by["no peer here"]["ratio"] is None
    assert by["missing peer"]["status"] == "n/a"
    assert by["missing peer"]["target"] == "beats gonelib"
    free = by["free-standing target"]
    assert free["status"] == "MISS"
    assert free["ours"] is None
    assert len(rows) == 4
    capsys.readouterr()


def test_write_is_valid_json_and_atomic(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    _record()
    out = tmp_path / "bench.json"
    out.write_text("old", encoding="utf-8")
    _harness.write_json(out)
    data = json.loads(out.read_text(encoding="utf-8"))
    assert isinstance(data, list)
    assert len(data) == 4
    assert [p.name for p in tmp_path.iterdir()] == ["bench.json"]  # no temporary left
    capsys.readouterr()


def test_nan_becomes_null(capsys: pytest.CaptureFixture[str]) -> None:
    _harness.begin("demo")
    _harness.print_table("t", [_harness.Row("nan row", float("nan"), float("inf"), "s", "p")])
    row = _harness.json_rows()[0]
    assert row["ours"] is None
    assert row["peer"] is None
    assert row["ratio"] is None
    json.dumps(_harness.json_rows(), allow_nan=False)
    capsys.readouterr()


@pytest.mark.parametrize(
    "argv",
    [["--json"], ["--json", "--quick"], ["--bogus"], ["no_such_benchmark_name"]],
)
def test_bad_usage_exits_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert runner.main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ")
    assert err.count("\n") == 1


def test_json_into_missing_folder_exits_2(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert runner.main(["--json", str(tmp_path / "nope" / "x.json"), "vfh"]) == 2
    assert capsys.readouterr().err.startswith("error: ")


def test_selection_by_name() -> None:
    names = runner.available()
    assert runner.select(names, ["lead_ekf", "ahrs", "sim"]) == [
        "lead_ekf",
        "ahrs",
        "sim",
    ]
    assert set(runner.select(names, ["sim_"])) == {"sim_world"}
