"""The experiment registry, a short run's files, the CLI's exit status, and the main job."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.experiments.definitions import DEFINITIONS, gesture_windows
from intelligent_lead.experiments.registry import EXPERIMENTS, run_experiment
from intelligent_lead.io.bag import LogReader
from intelligent_lead.report.reference import THESIS
from intelligent_lead.runtime.system import MODE_INPUTS
from intelligent_lead.sim.scenario import _scenario_dir, load_scenario
from intelligent_lead.sim.user import experiment_5_1_script


def test_registry_names_and_scenarios() -> None:
    assert set(EXPERIMENTS) >= {
        "sensor-outputs",
        "obstacle-avoidance",
        "joystick",
        "collaboration",
        "guide-dog",
        "all",
    }
    for name, d in DEFINITIONS.items():
        scenario = load_scenario(d.scenario)
        mode = d.mode or scenario.mode
        assert mode is not None
        if MODE_INPUTS[mode].pose:
            assert scenario.waypoints, name
        assert name in THESIS
    assert DEFINITIONS["obstacle-avoidance"].runs == 2


def test_gesture_windows_cut_the_ramps() -> None:
    script = experiment_5_1_script(start=2.0, hold=4.0)
    windows = gesture_windows(script, margin=0.25)
    assert windows[0] == ("speed_up", 3.0, 5.0, "speed+")
    assert [w[3] for w in windows] == ["speed+", "speed-", "turn+", "turn-", "gated", "gated"]


def test_unknown_names_are_configuration_errors(tmp_path: Path) -> None:
    with pytest.raises(ConfigurationError, match="unknown experiment"):
        run_experiment("nope", tmp_path / "a")
    with pytest.raises(ConfigurationError, match="unknown ablation"):
        run_experiment("guide-dog", tmp_path / "b", ablation="nope")
    with pytest.raises(ConfigurationError, match="needs an experiment with a user"):
        run_experiment("obstacle-avoidance", tmp_path / "c", ablation="roughness")


def test_short_guide_dog_run_writes_every_file(tmp_path: Path) -> None:
    out = tmp_path / "run"
    result = run_experiment("guide-dog", out, seed=1, max_duration=1.5)
    names = {p.name for p in out.iterdir()}
    assert {
        "metrics.json",
        "report.md",
        "trace.npz",
        "log",
        "fig_5_11_track.png",
        "fig_5_12_distance.png",
    } <= names
    doc = json.loads((out / "metrics.json").read_text())
    for key in (
        "schema_version",
        "user_distance",
        "user_distance_estimated",
        "collisions",
        "waypoints",
        "duration",
        "wall_time",
        "stop_time_fraction",
        "route_fraction_covered",
        "longest_stall",
    ):
        assert key in doc
    assert 0.0 <= doc["route_fraction_covered"] < 0.5  # 1.5 s of a 7 m route
    assert doc["duration"] == pytest.approx(1.5)
    assert doc["stop_reason"] == "duration"
    assert len(doc["waypoints"]) == 3
    assert result.safe
    reader = LogReader(out / "log")
    topics = {s.topic for s in reader.info().topics}
    assert {
        "/truth",
        "/lead/joint_states",
        "/skeleton",
        "/scan",
        "/lead/output",
        "/wheel_cmd",
    } <= topics
    report = (out / "report.md").read_text()
    assert "0.7969" in report
    assert "What differs" in report
    with pytest.raises(ConfigurationError, match="not empty"):
        run_experiment("guide-dog", out, max_duration=0.5)


def test_user_steered_runs_and_5_1_carry_the_thesis_figure_numbers(tmp_path: Path) -> None:
    run_experiment("joystick", tmp_path / "j", max_duration=1.0, write_log=False)
    names = {p.name for p in (tmp_path / "j").iterdir()}
    assert {"fig_5_6_track.png", "fig_5_7_distance.png"} <= names
    doc = json.loads((tmp_path / "j" / "metrics.json").read_text())
    checks = {c["name"]: c for c in doc["targets"]}
    assert not checks["finished"]["passed"]  # a 1 s cap is not the laps' natural end
    run_experiment("sensor-outputs", tmp_path / "s", max_duration=1.5, write_log=False)
    assert (tmp_path / "s" / "fig_5_1_joints_3d.png").is_file()


def _scenario_with_a_low_step(tmp_path: Path) -> Path:
    """guide_dog with a 0.15 m high step 3 cm ahead of the robot's front: below the
    laser's 0.35 m scan plane, so neither VFH+ nor the stop zone sees it, and the robot
    drives into it within the first second (a robot collision). A cylinder where the user
    stands is no longer a way to collide: the scenario loader refuses that start."""
    scenario = load_scenario("guide_dog")
    front = scenario.start.y + scenario.robot.footprint_radius + 0.03
    text = (_scenario_dir() / "guide_dog.toml").read_text()
    text += (
        f"\n[[boxes]]\nx = {scenario.start.x - 0.05}\ny = {front + 0.1}\n"
        "size_x = 0.2\nsize_y = 0.2\nheight = 0.15\n"
    )
    path = tmp_path / "collide.toml"
    path.write_text(text)
    return path


def test_cli_exit_status_on_collision_and_bad_input(tmp_path: Path, app: typer.Typer) -> None:
    runner = CliRunner()
    scenario = _scenario_with_a_low_step(tmp_path)
    res = runner.invoke(
        app,
        [
            "run",
            "guide-dog",
            "--out",
            str(tmp_path / "o"),
            "--scenario",
            str(scenario),
            "--max-duration",
            "1.5",
            "--no-log",
        ],
    )
    assert res.exit_code == 1, res.output
    doc = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert doc["collisions"]["robot"] >= 1
    res = runner.invoke(app, ["run", "no-such-experiment"])
    assert res.exit_code == 2
    assert "unknown experiment" in res.output
    res = runner.invoke(app, ["run", "guide-dog", "--scenario", str(tmp_path / "none.toml")])
    assert res.exit_code == 2


@pytest.mark.slow
@pytest.mark.timeout(600)
def test_main_job_guide_dog_meets_the_targets(tmp_path: Path, app: typer.Typer) -> None:
    """``ilead run guide-dog`` end to end: no collision, distance mean within 0.02 m of
    0.8 m, spread no wider than the thesis's (0.8904 − 0.7451 m), every waypoint within
    0.15 m."""
    res = CliRunner().invoke(app, ["run", "guide-dog", "--out", str(tmp_path / "gd")])
    assert res.exit_code == 0, res.output
    doc = json.loads((tmp_path / "gd" / "metrics.json").read_text())
    assert doc["collisions"] == {"robot": 0, "user": 0}
    d = doc["user_distance"]
    assert abs(d["mean"] - 0.8) <= 0.02
    assert d["max"] - d["min"] <= 0.890403 - 0.74513
    assert all(w["reached"] and w["error"] <= 0.15 for w in doc["waypoints"])


@pytest.mark.parametrize(
    ("ablation", "variants"),
    [
        ("manipulability", 8),
        pytest.param("roughness", 5, marks=pytest.mark.slow),
        pytest.param("dropout", 4, marks=pytest.mark.slow),
    ],
)
def test_ablation_writes_its_figure_and_variants(
    tmp_path: Path, ablation: str, variants: int
) -> None:
    out = tmp_path / ablation
    result = run_experiment("guide-dog", out, ablation=ablation, max_duration=0.5, write_log=False)
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["ablation"] == ablation
    assert len(doc["variants"]) == variants
    assert (out / f"fig_ablation_{ablation}.png").read_bytes()[:4] == b"\x89PNG"
    assert f"fig_ablation_{ablation}.png" in (out / "report.md").read_text()
    assert result.safe


def test_the_main_jobs_log_replays_bit_identically(tmp_path: Path) -> None:
    """`ilead run guide-dog` → MCAP log → `ilead replay`: the same pipeline, the same outputs."""
    from intelligent_lead.runtime.replay import replay_log

    out = tmp_path / "run"
    run_experiment("guide-dog", out, seed=2, max_duration=3.0)
    result = replay_log(out / "log")
    assert "user_distance" in result.compared
    assert result.max_difference == 0.0
