"""Trace round trip, metrics.json layout, figures and report.md from a synthetic run."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import InvalidInputError, LogFormatError
from intelligent_lead.report.markdown import experiment_markdown, fmt, markdown_table
from intelligent_lead.report.metrics import SCHEMA_VERSION
from intelligent_lead.report.plots import (
    Panel,
    TrackSet,
    plot_comparison,
    plot_distance,
    plot_sensor_outputs,
    plot_series_panels,
    plot_tracks,
)
from intelligent_lead.report.reference import THESIS
from intelligent_lead.report.summary import RunContext, check_targets, run_document, run_metrics
from intelligent_lead.report.trace import RunTrace
from intelligent_lead.sim.world import Cylinder, Wall, World

PNG = b"\x89PNG\r\n\x1a\n"


def synthetic_trace(n: int = 200, distance: float = 0.8) -> RunTrace:
    """A robot driving along x at 0.5 m/s, a user 0.8 m behind, a gate closing midway."""
    t = np.arange(1, n + 1) * 0.05
    x = 0.5 + 0.5 * t
    z = np.zeros(n)
    gate = (t < t[n // 2]).astype(np.int8)
    speed = np.where(gate == 1, 0.05, 0.0)
    return RunTrace(
        t=t,
        robot_x=x,
        robot_y=z + 1.0,
        robot_yaw=z,
        robot_v=z + 0.5,
        robot_omega=z,
        est_x=x + 0.01,
        est_y=z + 1.0,
        est_yaw=z,
        user_x=x - distance,
        user_y=z + 1.0,
        user_distance=z + distance,
        user_distance_estimated=z + distance + 0.01,
        speed_command=speed,
        turn_command=speed * 0,
        gate_open=gate,
        gate_reason=np.where(gate == 1, "open", "bent_over"),
        user_state=np.full(n, "tracking"),
        theta_v=z + 0.5,
        theta_h=z + 1.5,
        theta_e=z + 2.0,
        shoulder_wrist=z + 0.4,
        wrist_true=np.zeros((n, 3)),
        wrist_fused=np.full((n, 3), 0.003),
        command_v=z + 0.5,
        command_omega=z,
        stopped=np.zeros(n, np.int8),
        waypoint_index=np.zeros(n, np.int64),
        robot_clearance=z + 1.0,
        user_clearance=z + 1.0,
    )


def context(**changes: object) -> RunContext:
    base: dict[str, object] = {
        "experiment": "guide-dog",
        "scenario": "test",
        "mode": "guide_dog",
        "seed": 3,
        "waypoints": ((3.0, 1.0), (7.0, 1.0)),
        "uses_pose": True,
        "reach_radius": 0.15,
        "robot_collisions": 0,
        "user_collisions": 0,
        "min_robot_clearance": 0.5,
        "min_user_clearance": 0.4,
        "duration": 10.0,
        "wall_time": 2.0,
        "stop_reason": "goal",
        "finished": True,
    }
    base.update(changes)
    return RunContext(**base)  # type: ignore[arg-type]


def test_trace_round_trip(tmp_path: Path) -> None:
    trace = synthetic_trace(20)
    trace.save(tmp_path / "trace.npz")
    back = RunTrace.load(tmp_path / "trace.npz")
    np.testing.assert_array_equal(back.robot_x, trace.robot_x)
    np.testing.assert_array_equal(back.gate_reason, trace.gate_reason)
    assert len(back) == 20
    with pytest.raises(LogFormatError):
        RunTrace.load(tmp_path / "missing.npz")


def test_trace_rejects_ragged_columns() -> None:
    trace = synthetic_trace(10)
    with pytest.raises(InvalidInputError, match="samples"):
        RunTrace(**{**{f: getattr(trace, f) for f in trace.__slots__}, "robot_x": np.zeros(3)})


def test_run_document_has_the_stable_keys() -> None:
    m = run_metrics(synthetic_trace(), context())
    doc = run_document(m, check_targets(m, THESIS["guide-dog"]))
    for key in (
        "schema_version",
        "user_distance",
        "user_distance_estimated",
        "collisions",
        "waypoints",
        "duration",
        "wall_time",
    ):
        assert key in doc
    assert doc["schema_version"] == SCHEMA_VERSION
    ud = doc["user_distance"]
    assert isinstance(ud, dict)
    assert set(ud) >= {"mean", "max", "min", "std"}
    assert ud["mean"] == pytest.approx(0.8)
    assert doc["collisions"] == {"robot": 0, "user": 0}
    wps = doc["waypoints"]
    assert isinstance(wps, list)
    assert set(wps[0]) >= {"reached", "time", "error"}
    # the robot is at x = 0.5 + 0.5 t: within 0.15 m of (3, 1) from x = 2.85, t = 4.7 s (the
    # boundary sample may round either way: one 0.05 s tick of tolerance); (7, 1) is beyond
    assert wps[0]["reached"]
    assert wps[0]["time"] == pytest.approx(4.7, abs=0.05 + 1e-9)
    assert not wps[1]["reached"]
    json.dumps(doc, allow_nan=False)
    # distance within 0.02 of 0.8 with zero spread passes; the missed waypoint fails
    result = {c["name"]: c["passed"] for c in doc["targets"]}  # type: ignore[union-attr]
    assert result == {
        "no_robot_collision": True,
        "no_user_collision": True,
        "distance_mean": True,
        "distance_spread": True,
        "waypoints_reached": False,
    }


def test_collision_fails_its_target() -> None:
    m = run_metrics(synthetic_trace(), context(user_collisions=2))
    checks = {c.name: c.passed for c in check_targets(m, None)}
    assert checks == {"no_robot_collision": True, "no_user_collision": False}


def test_figures_and_report_are_written(tmp_path: Path) -> None:
    trace = synthetic_trace()
    world = World(
        walls=(Wall(0, 0, 6, 0), Wall(6, 0, 6, 6), Wall(6, 6, 0, 6), Wall(0, 6, 0, 0)),
        cylinders=(Cylinder(2.0, 2.5, 0.25),),
    )
    m = run_metrics(trace, context())
    files = [
        plot_sensor_outputs(trace, tmp_path / "a.png"),
        plot_tracks(
            world,
            [TrackSet(trace.robot_x, trace.robot_y, "robot")],
            [(3.0, 1.0)],
            tmp_path / "b.png",
            start=(0.5, 1.0),
            labels={"C1": (2.0, 2.5)},
        ),
        plot_distance(trace, m.user_distance, tmp_path / "c.png", desired=0.8, thesis_mean=0.7969),
        plot_comparison(
            {"guide-dog": {"VFH+": True, "O_D": True}},
            [("guide-dog", world, [TrackSet(trace.robot_x, trace.robot_y, "robot")], [(3.0, 1.0)])],
            tmp_path / "d.png",
        ),
        plot_series_panels(
            [0.0, 1.0],
            "roughness",
            [Panel("p", "m", {"a": [1.0, 2.0]}, log_y=True)],
            tmp_path / "e.png",
        ),
        plot_series_panels(
            ["x", "y"], "variant", [Panel("p", "m", {"a": [1.0, math.nan]})], tmp_path / "f.png"
        ),
    ]
    for f in files:
        assert f.read_bytes()[:8] == PNG
    doc = run_document(m, check_targets(m, THESIS["guide-dog"]))
    text = experiment_markdown(
        "Guide dog",
        doc,
        THESIS["guide-dog"],
        [("track", files[1])],
        ["a set-up note"],
        base=tmp_path,
    )
    assert "0.7969" in text
    assert "0.8904" in text
    assert "0.7451" in text
    assert "## What differs from the thesis and why" in text
    assert "- a set-up note" in text
    assert "![track](b.png)" in text


def test_markdown_helpers() -> None:
    assert fmt(None) == "–"
    assert fmt(math.nan) == "–"
    assert fmt(True) == "yes"
    assert fmt(0.123456) == "0.1235"
    assert fmt(3) == "3"
    assert markdown_table(["a", "b"], [[1, 0.5]]) == "| a | b |\n|---|---|\n| 1 | 0.5000 |"


def test_markdown_table_escapes_pipes() -> None:
    assert markdown_table(["∫|O_S| dt"], [["|x|"]]) == "| ∫\\|O_S\\| dt |\n|---|\n| \\|x\\| |"


def _target(name: str, value: float, limit: float) -> dict[str, object]:
    return {
        "name": name,
        "description": name,
        "value": value,
        "limit": limit,
        "passed": value <= limit,
    }


def test_report_of_two_runs_judges_the_second_run_too(tmp_path: Path) -> None:
    """5.2 runs twice (seeds s and s + 1): a target the second run misses must show in the
    report's targets and notes, though the document's top level is the first run's."""
    first = {
        "experiment": "obstacle-avoidance",
        "seed": 4,
        "finished": True,
        "targets": [_target("waypoints_reached", 0.08, 0.15), _target("no_stall", 3.5, 5.0)],
    }
    second = {
        "experiment": "obstacle-avoidance",
        "seed": 5,
        "finished": True,
        "targets": [_target("waypoints_reached", 0.09, 0.15), _target("no_stall", 9.25, 5.0)],
    }
    doc = {**first, "runs": [first, second]}
    text = experiment_markdown("Obstacle avoidance", doc, None, [], [], base=tmp_path)
    targets = text.split("## Targets", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in targets.splitlines() if line.startswith("| run ") and "seed" in line]
    assert len(rows) == 4
    failed = [row for row in rows if row.rstrip().endswith("| FAIL |")]
    assert len(failed) == 1
    assert "run 2 (seed 5)" in failed[0]
    assert "no_stall" in failed[0]
    assert "9.2500" in failed[0]
    assert "Targets not met: no_stall (run 2)." in text
    # a single run keeps the plain table
    single = experiment_markdown("One run", first, None, [], [], base=tmp_path)
    assert "| target | criterion | value | limit | result |" in single
    assert "FAIL" not in single
