"""``ilead replay``: a recorded run replays with zero difference; bad input exits 2."""

from __future__ import annotations

import csv
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from intelligent_lead.io.bag import LogReader, LogWriter
from intelligent_lead.messages import WheelCommand
from intelligent_lead.runtime.loop import ControlClock, run_closed_loop
from intelligent_lead.runtime.replay import (
    RunMetadata,
    RunRecorder,
    scenario_system_config,
    write_run_metadata,
)
from intelligent_lead.runtime.system import GuideRobotSystem
from intelligent_lead.sim.scenario import load_scenario
from intelligent_lead.sim.simulation import Simulation, SimulationConfig


@pytest.fixture(scope="module")
def recorded(tmp_path_factory: pytest.TempPathFactory) -> Path:
    scenario = load_scenario("guide_dog")
    config = scenario_system_config(scenario)
    clock = ControlClock(20.0)
    log = tmp_path_factory.mktemp("rec") / "log"
    with LogWriter(log) as writer:
        write_run_metadata(writer, RunMetadata(config=config, scenario="guide_dog", seed=5))
        recorder = RunRecorder(writer, clock)
        sim = Simulation(SimulationConfig(scenario=scenario, seed=5))
        run_closed_loop(sim, GuideRobotSystem(config, recorder.sink), 2.0, clock, recorder.hooks())
    return log


def test_replay_writes_bag_and_csv_with_zero_difference(
    app: typer.Typer, recorded: Path, tmp_path: Path
) -> None:
    out = tmp_path / "out"
    res = CliRunner().invoke(app, ["replay", str(recorded), "-o", str(out), "--tolerance", "0"])
    assert res.exit_code == 0, res.output
    assert "max difference: 0\n" in res.output
    assert "user_distance" in res.output
    assert "wheel_left" in res.output
    with (out / "outputs.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 40
    assert list(rows[0])[:5] == [
        "t",
        "recorded_user_distance",
        "replayed_user_distance",
        "recorded_speed_command",
        "replayed_speed_command",
    ]
    assert all(r["recorded_wheel_right"] == r["replayed_wheel_right"] for r in rows)
    reader = LogReader(out / "log")
    replayed = list(reader.messages(["/replay/wheel_cmd"]))
    assert [r.msgtype for r in replayed] == ["intelligent_lead_msgs/msg/WheelSpeeds"] * 40
    commands = [r.value for r in reader.messages(["/wheel_cmd"])]
    for a, b in zip(commands, replayed, strict=True):
        assert isinstance(a, WheelCommand)
        assert (a.left, a.right) == (b.value.left, b.value.right)  # type: ignore[attr-defined]


def test_default_output_is_beside_the_log(app: typer.Typer, recorded: Path, tmp_path: Path) -> None:
    import shutil

    log = tmp_path / "mine"
    shutil.copytree(recorded, log)
    res = CliRunner().invoke(app, ["replay", str(log)])
    assert res.exit_code == 0, res.output
    assert (tmp_path / "mine_replay" / "outputs.csv").is_file()
    again = CliRunner().invoke(app, ["replay", str(log)])
    assert again.exit_code == 2
    assert "exists already" in again.output


def test_mode_override_and_tolerance(app: typer.Typer, recorded: Path, tmp_path: Path) -> None:
    res = CliRunner().invoke(
        app,
        [
            "replay",
            str(recorded),
            "-o",
            str(tmp_path / "o"),
            "--mode",
            "mobile_joystick",
            "--tolerance",
            "1e-12",
        ],
    )
    assert "mode mobile_joystick" in res.output
    assert res.exit_code in (0, 1)  # another mode may or may not drive differently


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["nowhere"], "no log at"),
        (["{log}", "--remap", "nothing"], "--remap expects"),
        (["{log}", "--mode", "flying"], "unknown mode"),
        (["{log}", "--scenario", "no_such_scenario"], "no_such_scenario"),
    ],
)
def test_bad_input_exits_2(
    app: typer.Typer, recorded: Path, tmp_path: Path, args: list[str], message: str
) -> None:
    argv = ["replay", *(a.format(log=recorded) for a in args), "-o", str(tmp_path / "x")]
    res = CliRunner().invoke(app, argv)
    assert res.exit_code == 2, res.output
    assert message in res.output


def test_not_a_log_exits_2(app: typer.Typer, tmp_path: Path) -> None:
    bad = tmp_path / "bad"
    bad.mkdir()
    (bad / "x.mcap").write_bytes(b"hello")
    res = CliRunner().invoke(app, ["replay", str(bad), "-o", str(tmp_path / "o")])
    assert res.exit_code == 2
    assert "bad magic" in res.output


def test_bag_without_configuration_needs_a_scenario(app: typer.Typer, tmp_path: Path) -> None:
    from intelligent_lead.messages import WheelOdometry

    log = tmp_path / "plain"
    with LogWriter(log) as writer:
        for i in range(20):
            writer.write(WheelOdometry(t=i * 0.02, left=0.1, right=0.1))
    res = CliRunner().invoke(app, ["replay", str(log), "-o", str(tmp_path / "o1")])
    assert res.exit_code == 2
    assert "stores no system configuration" in res.output
    res = CliRunner().invoke(
        app,
        ["replay", str(log), "-o", str(tmp_path / "o2"), "--scenario", "joystick"],
    )
    assert res.exit_code == 0, res.output
    assert "records no outputs" in res.output
