"""``ilead navigate`` where most beams see no echo: open halls, a corridor into a hall.

A scanner in a hall legitimately returns no echo on most beams; the supervisor must not
call it blind (it did: the robot stopped 5.6 m along with SENSOR_STALE).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from intelligent_lead.cli.main import app
from intelligent_lead.navigation.maps import write_map_server
from intelligent_lead.navigation.occupancy import OccupancyGrid

runner = CliRunner()
RES = 0.05


def _cell(v: float) -> int:
    return round(v / RES)


def _hall(path: Path, corridor_length: float = 6.0) -> Path:
    """40 m × 40 m, walls around; a 2 m wide corridor (y 4–6 m) from x = 1 m, around the
    start (4, 5), ``corridor_length`` m long and open at its east end."""
    n = _cell(40.0)
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    x1 = _cell(1.0 + corridor_length)
    occ[_cell(4.0) - 1 : _cell(4.0) + 1, _cell(1.0) : x1] = True
    occ[_cell(6.0) - 1 : _cell(6.0) + 1, _cell(1.0) : x1] = True
    occ[_cell(4.0) : _cell(6.0), _cell(1.0) - 1 : _cell(1.0) + 1] = True
    write_map_server(OccupancyGrid(occ, RES), path)
    return path


def _run(args: list[str], out: Path) -> dict[str, object]:
    result = runner.invoke(app, [*args, "--json", str(out)])
    data: dict[str, object] = json.loads(out.read_text())
    assert result.exit_code == (0 if data["success"] else 1), result.output
    return data


def test_open_hall_from_a_corridor_succeeds(tmp_path: Path) -> None:
    # the command of the report: it used to end "failure (stuck)" 5.6 m along
    hall = _hall(tmp_path / "hall.yaml")
    args = ["navigate", str(hall), "--start", "4,5,0", "--goal", "30,20"]
    data = _run([*args, "--max-speed", "1.0", "--timeout", "120"], tmp_path / "r.json")
    assert data["success"] is True
    assert data["collisions"] == 0
    assert isinstance(data["barn_score"], float)
    assert data["barn_score"] > 0
    assert isinstance(data["stall_time"], float)


@pytest.mark.slow
def test_long_corridor_opening_into_a_hall(tmp_path: Path) -> None:
    hall = _hall(tmp_path / "hall.yaml", corridor_length=15.0)
    args = ["navigate", str(hall), "--start", "2,5,0", "--goal", "30,30"]
    data = _run([*args, "--max-speed", "1.0", "--timeout", "120"], tmp_path / "r.json")
    assert data["success"] is True
    assert data["collisions"] == 0


@pytest.mark.slow
def test_goal_30_m_away_in_the_open(tmp_path: Path) -> None:
    n = _cell(40.0)
    occ = np.zeros((n, n), dtype=bool)
    occ[0, :] = occ[-1, :] = occ[:, 0] = occ[:, -1] = True
    path = tmp_path / "open.yaml"
    write_map_server(OccupancyGrid(occ, RES), path)
    args = ["navigate", str(path), "--start", "5,20,0", "--goal", "35,20"]
    data = _run([*args, "--max-speed", "1.0", "--timeout", "100"], tmp_path / "r.json")
    assert data["success"] is True
    # nothing in the way: no stall, and a time near 30 m at 1 m/s
    assert data["stall_time"] == 0.0
    assert isinstance(data["time"], float)
    assert data["time"] < 40.0
