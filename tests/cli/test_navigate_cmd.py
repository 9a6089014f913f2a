"""``ilead navigate``: exit codes, JSON output and input errors."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from intelligent_lead.cli.main import app
from intelligent_lead.experiments.navigate import maps_dir
from intelligent_lead.navigation import maps

runner = CliRunner()
KEYS = {"success", "time", "path_length", "min_clearance", "collisions", "reason"}


@pytest.fixture(scope="module")
def corridor(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path = tmp_path_factory.mktemp("maps") / "corridor.yaml"
    maps.write_map_server(maps.corridor_map(length=3.0, width=1.0), path)
    return path


def test_success_exits_0_and_writes_json(corridor: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    args = ["navigate", str(corridor), "--start", "0.6,0.55,0", "--goal", "2.4,0.55"]
    result = runner.invoke(
        app, [*args, "--robot", "small_robot", "--laser-step", "1", "--json", str(out)]
    )
    assert result.exit_code == 0, result.output
    assert "success (reached)" in result.output
    data = json.loads(out.read_text())
    assert set(data) >= KEYS
    assert data["success"] is True
    assert data["reason"] == "reached"
    assert data["collisions"] == 0


def test_timeout_exits_1(corridor: Path, tmp_path: Path) -> None:
    out = tmp_path / "r.json"
    args = ["navigate", str(corridor), "--start", "0.6,0.55,0", "--goal", "2.4,0.55"]
    result = runner.invoke(
        app, [*args, "--robot", "small_robot", "--timeout", "1", "--json", str(out)]
    )
    assert result.exit_code == 1, result.output
    data = json.loads(out.read_text())
    assert data["success"] is False
    assert data["reason"] == "timeout"


def test_no_path_exits_1() -> None:
    path = maps_dir() / "door_narrow.yaml"
    args = ["navigate", str(path), "--start", "1.5,3,0", "--goal", "4.5,3"]
    result = runner.invoke(app, [*args, "--robot", "small_robot"])
    assert result.exit_code == 1
    assert "no path" in result.output


def test_overrides_are_applied(corridor: Path, tmp_path: Path) -> None:
    # A 0.45 m radius cannot start at the centre of a 1.0 m corridor ...
    args = ["navigate", str(corridor), "--start", "0.6,0.55,0", "--goal", "2.4,0.55"]
    result = runner.invoke(app, [*args, "--robot", "small_robot", "--robot-radius", "0.6"])
    assert result.exit_code == 2
    assert "radius 0.6 m" in result.output
    # ... and a slower top speed takes longer (lower bound distance / speed).
    out = tmp_path / "slow.json"
    slow = [*args, "--robot", "small_robot", "--max-speed", "0.25", "--laser-step", "1"]
    slow += ["--json", str(out)]
    result = runner.invoke(app, slow)
    assert result.exit_code == 0, result.output
    assert json.loads(out.read_text())["time"] >= (1.8 - 0.3) / 0.25


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--start", "1,1", "--goal", "2,0.55"], "--start must be 3"),
        (["--start", "0.6,0.55,0", "--goal", "x,1"], "--goal must be 2"),
        (["--start", "0.6,0.55,0", "--goal", "9,0.55"], "outside the map"),
        (["--start", "0.0,0.0,0", "--goal", "2,0.55"], "inside an obstacle"),
        (["--start", "0.6,0.55,0", "--goal", "2,0.55", "--timeout", "0"], "--timeout"),
        (["--start", "0.6,0.55,0", "--goal", "2,0.55", "--laser-step", "0"], "--laser-step"),
        (["--start", "0.6,0.55,0", "--goal", "2,0.55", "--max-speed", "-1"], "speed"),
        (["--start", "0.6,0.55,0", "--goal", "2,0.55", "--robot", "nope"], "no robot"),
    ],
)
def test_bad_input_exits_2(corridor: Path, extra: list[str], message: str) -> None:
    result = runner.invoke(app, ["navigate", str(corridor), *extra])
    assert result.exit_code == 2
    assert message in result.output


def test_invalid_map_exits_2(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text("image: missing.pgm\nresolution: 0.05\n")
    result = runner.invoke(app, ["navigate", str(bad), "--start", "1,1,0", "--goal", "2,2"])
    assert result.exit_code == 2
    assert "missing keys" in result.output
    result = runner.invoke(
        app, ["navigate", str(tmp_path / "no.yaml"), "--start", "1,1,0", "--goal", "2,2"]
    )
    assert result.exit_code == 2
    assert "cannot read map file" in result.output
