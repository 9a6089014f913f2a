"""``ilead navigate`` on BARN worlds: the shared development worlds and the generated family.

CI runs a sample (one hard development world, one world of each band of the family);
the whole sets are ``slow`` (the family takes about an hour of CPU on two cores; the
command ``ilead navigate-benchmark`` runs it, docs/navigate.md has the table).
Success must be reached on at least 95 % of the worlds with no collision.
"""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from typer.testing import CliRunner

from intelligent_lead.cli.main import app
from intelligent_lead.experiments.navigate_bench import (
    FAMILY_SIZE,
    dev_cases,
    family_cases,
    family_manifest_path,
    run_benchmark,
    write_family_manifest,
)
from intelligent_lead.navigation.barn_worlds import barn_world
from intelligent_lead.navigation.maps import write_map_server

DEV = Path(__file__).resolve().parents[2] / ".." / "shared" / "data" / "barn-dev"
needs_dev = pytest.mark.skipif(not DEV.is_dir(), reason="shared BARN development worlds absent")
runner = CliRunner()
BARN_ARGS = ["--robot-radius", "0.2", "--max-speed", "1.0", "--timeout", "100"]


def _navigate(map_yaml: Path, start: str, goal: str, out: Path, *extra: str) -> dict[str, object]:
    args = ["navigate", str(map_yaml), "--start", start, "--goal", goal, *BARN_ARGS, *extra]
    result = runner.invoke(app, [*args, "--json", str(out)])
    data: dict[str, object] = json.loads(out.read_text())
    assert result.exit_code == (0 if data["success"] else 1), result.output
    return data


def test_shipped_family_manifest_is_the_generator_output(tmp_path: Path) -> None:
    fresh = write_family_manifest(tmp_path / "family.toml")
    assert fresh.read_text() == family_manifest_path().read_text()
    assert len(family_cases()) == FAMILY_SIZE >= 100


@needs_dev
def test_hard_development_world(tmp_path: Path) -> None:
    meta = json.loads((DEV / "world_251.json").read_text())
    start = ",".join(str(v) for v in meta["start_pose"])
    goal = ",".join(str(v) for v in meta["goal"])
    length = str(meta["path_length_m"])
    data = _navigate(
        DEV / "world_251.yaml", start, goal, tmp_path / "r.json", "--reference-length", length
    )
    assert data["success"] is True
    assert data["collisions"] == 0
    # BARN's score with T_opt = path length / 1 m/s: at most 0.5, above 0 on success
    assert isinstance(data["barn_score"], float)
    assert 0 < data["barn_score"] <= 0.5
    assert isinstance(data["optimal_time"], float)
    assert data["optimal_time"] == pytest.approx(meta["path_length_m"])


@pytest.mark.parametrize("name", ["family_010", "family_060", "family_110"])
def test_family_sample(name: str, tmp_path: Path) -> None:
    case = next(c for c in family_cases() if c.name == name)
    assert case.spec is not None
    world = barn_world(case.spec)
    path = write_map_server(world.grid, tmp_path / f"{name}.yaml").with_suffix(".yaml")
    start = ",".join(str(v) for v in world.start)
    goal = ",".join(str(v) for v in world.goal)
    data = _navigate(path, start, goal, tmp_path / "r.json")
    assert data["success"] is True
    assert data["collisions"] == 0


@pytest.mark.study
@needs_dev
def test_every_development_world() -> None:
    rows = run_benchmark(dev_cases(DEV), workers=2)
    assert sum(r.collisions for r in rows) == 0
    assert sum(r.success for r in rows) >= 0.95 * len(rows)


@pytest.mark.study
def test_whole_family() -> None:
    rows = run_benchmark(family_cases(), workers=2)
    assert sum(r.collisions for r in rows) == 0
    assert sum(r.success for r in rows) >= 0.95 * len(rows)
