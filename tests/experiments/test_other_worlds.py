"""Experiments on worlds the shipped scenarios do not cover: what a feasible variant must
do, and what an infeasible one must be told."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from intelligent_lead.errors import ScenarioError
from intelligent_lead.experiments.registry import run_experiment

_LANDMARKS = """
[landmarks]
x0 = 0.5
y0 = 0.5
nx = {nx}
ny = {ny}
spacing = 1.0
height = 2.5
"""

_USER = """
[user]
max_speed = 1.0
behaviour = "follower"
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / f"{name}.toml"
    path.write_text(f'name = "{name}"\nrobot = "guide_robot"\nmode = "guide_dog"\n' + text)
    return path


def _room(waypoints: str, start: str, rest: str = "", width: float = 6.0) -> str:
    return (
        f"duration = 90.0\nwaypoints = {waypoints}\n"
        f"[room]\nwidth = {width}\ndepth = 6.0\n[start]\n{start}\n{rest}"
    )


def test_a_pose_mode_without_landmarks_is_refused_before_the_run(tmp_path: Path) -> None:
    # the guide dog localises on the ceiling landmarks only: without any, the supervisor
    # would hold the robot for the whole run (SENSOR_STALE) and the report would only say
    # "did not finish"
    path = _write(tmp_path, "bare", _room("[[3.0, 4.0]]", "x = 3.0\ny = 1.5\nyaw = 1.5708", _USER))
    with pytest.raises(ScenarioError, match=r"guide_dog localises on ceiling landmarks"):
        run_experiment("guide-dog", tmp_path / "out", scenario_override=path, write_log=False)


def test_infeasible_worlds_exit_2_with_one_line(tmp_path: Path, app: typer.Typer) -> None:
    lm = _LANDMARKS.format(nx=6, ny=6)
    cases = {
        # 0.6 m from the wall behind it: the user (0.69 m behind the lead base, 0.25 m
        # body) would stand outside the room
        "no_room_for_the_user": (
            _room("[[3.0, 4.0]]", "x = 3.0\ny = 0.6\nyaw = 1.5708", _USER + lm),
            "no room for the user",
        ),
        "no_landmarks": (
            _room("[[3.0, 4.0]]", "x = 3.0\ny = 1.5\nyaw = 1.5708", _USER),
            "no [landmarks] grid",
        ),
    }
    runner = CliRunner()
    for name, (text, message) in cases.items():
        path = _write(tmp_path, name, text)
        out = tmp_path / f"out_{name}"
        res = runner.invoke(
            app, ["run", "guide-dog", "--scenario", str(path), "--out", str(out), "--no-log"]
        )
        assert res.exit_code == 2, res.output
        lines = [ln for ln in res.output.splitlines() if ln.startswith("error:")]
        assert len(lines) == 1, res.output
        assert message in lines[0]
        assert "Traceback" not in res.output


def _run(tmp_path: Path, path: Path, seed: int = 0) -> dict[str, object]:
    out = tmp_path / f"out_{path.stem}_{seed}"
    run_experiment("guide-dog", out, seed=seed, scenario_override=path, write_log=False)
    doc: dict[str, object] = json.loads((out / "metrics.json").read_text())
    return doc


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_guide_dog_round_an_l_shaped_corridor(tmp_path: Path) -> None:
    """A 1.8 m corridor turning 90° left: the robot overshoots the corner and ends its
    turn 0.5 m from the outer wall, inside its stop zone beside it. It must creep on
    along the wall instead of standing there for ever."""
    block = "[[boxes]]\nx = 2.6\ny = 3.9\nsize_x = 5.2\nsize_y = 4.2\nheight = 2.0\n"
    text = _room(
        "[[6.1, 0.9], [6.1, 5.0]]",
        "x = 1.8\ny = 0.9\nyaw = 0.0",
        block + _LANDMARKS.format(nx=7, ny=6) + _USER,
        width=7.0,
    )
    doc = _run(tmp_path, _write(tmp_path, "corridor_l", text))
    assert doc["collisions"] == {"robot": 0, "user": 0}
    assert doc["finished"] is True
    assert doc["stop_reason"] == "goal"


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_guide_dog_passes_a_cylinder_on_its_east_side(tmp_path: Path) -> None:
    """The shipped guide-dog route with O1 moved west, so the leg to (2, 5.5) passes it on
    the east. Arriving slowly at (1, 2.5) beside O1, the robot must turn right toward the
    next point (on the spot if need be), not the long way round to the left, which led
    the user into O1."""
    cylinders = (
        "[[cylinders]]\nx = 0.95\ny = 3.5\nradius = 0.25\n"
        "[[cylinders]]\nx = 3.2\ny = 2.2\nradius = 0.25\n"
    )
    text = (
        "duration = 90.0\nwaypoints = [[1.0, 2.5], [2.0, 5.5], [4.0, 4.0]]\n"
        "[room]\nwidth = 6.0\ndepth = 7.0\nx0 = -0.75\ny0 = -0.5\n"
        "[start]\nx = 1.5\ny = 1.3\nyaw = 1.5707963267948966\n"
        + cylinders
        + _LANDMARKS.format(nx=6, ny=7)
        + _USER
    )
    doc = _run(tmp_path, _write(tmp_path, "o1_east", text))
    assert doc["collisions"] == {"robot": 0, "user": 0}
    assert doc["finished"] is True
    assert doc["stop_reason"] == "goal"
    waypoints = doc["waypoints"]
    assert isinstance(waypoints, list)
    assert all(w["reached"] for w in waypoints)


def test_notes_on_the_shipped_layout_only_for_the_shipped_scenario(tmp_path: Path) -> None:
    from intelligent_lead.experiments.definitions import DEFINITIONS
    from intelligent_lead.experiments.single import _layout_notes
    from intelligent_lead.sim.scenario import _scenario_dir, load_scenario

    definition = DEFINITIONS["guide-dog"]
    shipped = _layout_notes(definition, load_scenario("guide_dog"))
    assert shipped == definition.layout_notes
    assert any("O2" in note for note in shipped)
    # the same file by path is the shipped layout; a copy elsewhere is another world
    by_path = load_scenario(_scenario_dir() / "guide_dog.toml")
    assert _layout_notes(definition, by_path) == definition.layout_notes
    copy = tmp_path / "other.toml"
    copy.write_text((_scenario_dir() / "guide_dog.toml").read_text())
    (note,) = _layout_notes(definition, load_scenario(copy))
    assert "replaces the shipped 'guide_dog'" in note
