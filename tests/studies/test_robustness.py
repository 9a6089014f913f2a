"""The robustness study (experiments.robustness): cases, scoring and the written report."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from intelligent_lead.experiments import robustness
from intelligent_lead.experiments.robustness import (
    FaultOutcome,
    GuideDogRunConfig,
    GuideDogRunResult,
    RobustnessCase,
    robustness_cases,
    run_guide_dog,
    run_robustness,
)
from intelligent_lead.sim.faults import STOPPING_FAULTS, FaultKind, FaultSpec


def test_cases_cover_every_fault_kind_and_every_stalled_stream() -> None:
    cases = robustness_cases(2.0, 1.0)
    kinds = {f.kind for _, faults in cases for f in faults}
    assert kinds == set(FaultKind)
    stalls = [label for label, _ in cases if label.startswith("stream_stall")]
    assert len(stalls) == 6
    assert cases[0] == ("baseline", ())


@pytest.mark.slow
def test_lead_released_stops_the_moving_robot() -> None:
    res = run_guide_dog(
        GuideDogRunConfig(
            duration=2.5, seed=0, faults=(FaultSpec(FaultKind.LEAD_RELEASED, 1.0, 1.0),)
        )
    )
    (out,) = res.faults
    assert out.reached
    assert out.must_stop
    assert out.speed_at_onset is not None
    assert out.speed_at_onset > 0.1  # the robot was walking the user when the lead was let go
    assert out.stop_latency is not None
    # braking from ≤ 0.5 m/s at 1.5 m/s² takes ≤ 0.33 s; allow detection and the servo lag
    assert 0.0 < out.stop_latency < 1.5
    assert res.ticks == res.expected_ticks == 50


def _fake(config: GuideDogRunConfig) -> GuideDogRunResult:
    outcomes = tuple(
        FaultOutcome(
            f.kind.value,
            f.start,
            f.end,
            True,
            3,
            f.kind in STOPPING_FAULTS,
            0.3,
            0.9 if f.kind is FaultKind.LEAD_RELEASED else 0.2,
            0.1,
        )
        for f in config.faults
    )
    return GuideDogRunResult(
        sim_time=config.duration,
        wall_time=0.0,
        ticks=10,
        expected_ticks=10,
        finished=False,
        waypoints_reached=0,
        path_length=1.0,
        robot_collisions=1 if any(f.kind is FaultKind.LASER_MISSING for f in config.faults) else 0,
        user_collisions=0,
        min_robot_clearance=0.5,
        min_user_clearance=0.5,
        distance_mean=0.8,
        distance_min=0.7,
        distance_max=0.9,
        distance_std=0.05,
        od_error_mean=0.01,
        od_error_max=0.02,
        od_valid_fraction=1.0,
        stopped_fraction=0.0,
        messages=100,
        dropped=3,
        faults=outcomes,
        cylinders=(),
    )


@pytest.mark.slow
def test_report_judges_the_targets(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(robustness, "run_guide_dog", _fake)
    summary = run_robustness(tmp_path, duration=3.0, onset=1.0, fault_duration=0.5)
    assert summary.targets == {
        "no_collisions": False,
        "stop_latency_below_target": False,
        "slow_latency_below_target": True,
        "no_errors": True,
        "no_lost_data": True,
    }
    assert any("laser_missing" in f and "collisions" in f for f in summary.failures)
    assert any("lead_released" in f and "0.90" in f for f in summary.failures)
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert len(data["runs"]) == len(robustness_cases(1.0, 0.5))
    assert "| lead_released | 0 | ok |" in (tmp_path / "report.md").read_text()
    assert (tmp_path / "robustness.png").stat().st_size > 0
    assert not math.isnan(data["runs"][1]["distance_mean"])


@pytest.mark.slow
def test_cli_robustness(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from typer.testing import CliRunner

    from intelligent_lead.cli.main import app

    monkeypatch.setattr(robustness, "run_guide_dog", _fake)
    args = ["sweep", "robustness", "--out", str(tmp_path), "--workers", "1", "--duration", "2"]
    result = CliRunner().invoke(app, [*args, "--onset", "1", "--fault-duration", "0.5"])
    assert result.exit_code == 0, result.output
    assert "no_collisions: MISSED" in result.output
    assert (tmp_path / "report.md").is_file()
    bad = CliRunner().invoke(
        app, ["sweep", "robustness", "--out", str(tmp_path / "b"), "--onset", "9"]
    )
    assert bad.exit_code == 2
    assert "onset" in bad.output


def test_long_out_of_view_case_only_when_it_outlasts_skeleton_lost() -> None:
    labels = [label for label, _ in robustness_cases(2.0, 3.0, 7.0)]
    assert labels[-1] == "user_out_of_view[long]"
    assert "user_out_of_view[long]" not in [label for label, _ in robustness_cases(2.0, 3.0)]
    assert robustness._long_case(9.0, 2.0, "guide_dog") == 7.0
    assert robustness._long_case(5.0, 2.0, "guide_dog") is None


def _row(fault: dict[str, Any]) -> RobustnessCase:
    values: dict[str, Any] = {
        "must_stop": False,
        "reached": True,
        "stop_latency": None,
        "response": "slow",
        "slow_latency": 0.3,
        "timeout": None,
        "timeout_stop_latency": None,
    }
    values.update(fault)
    outcome = FaultOutcome(
        kind="user_out_of_view",
        start=1.0,
        end=2.0,
        affected=0,
        speed_at_onset=0.3,
        recovery_time=None,
        **values,
    )
    nan = math.nan
    result = GuideDogRunResult(
        sim_time=1.0,
        wall_time=0.1,
        ticks=10,
        expected_ticks=10,
        finished=False,
        waypoints_reached=0,
        path_length=0.0,
        robot_collisions=0,
        user_collisions=0,
        min_robot_clearance=1.0,
        min_user_clearance=1.0,
        distance_mean=nan,
        distance_min=nan,
        distance_max=nan,
        distance_std=nan,
        od_error_mean=nan,
        od_error_max=nan,
        od_valid_fraction=1.0,
        stopped_fraction=0.0,
        messages=0,
        dropped=0,
        faults=(outcome,),
        cylinders=(),
    )
    return RobustnessCase("c", 0, result=result)


def test_judge_slow_faults() -> None:
    targets, failures = robustness._judge([_row({})], 0.5)
    assert targets["slow_latency_below_target"]
    assert not failures
    targets, failures = robustness._judge([_row({"slow_latency": 0.55})], 0.5)
    assert not targets["slow_latency_below_target"]
    assert "slow latency 0.55 s" in failures[0]
    # outlasting the timeout without a stop is a miss
    targets, failures = robustness._judge([_row({"timeout": 5.0})], 0.5)
    assert not targets["slow_latency_below_target"]
    assert "never stopped after the 5.0 s timeout" in failures[0]
    targets, _ = robustness._judge([_row({"timeout": 5.0, "timeout_stop_latency": 0.3})], 0.5)
    assert targets["slow_latency_below_target"]


@pytest.mark.slow
def test_blind_laser_stops_the_robot_in_time() -> None:
    res = run_guide_dog(
        GuideDogRunConfig(
            duration=2.5, seed=0, faults=(FaultSpec(FaultKind.LASER_MISSING, 1.2, 1.3),)
        )
    )
    (out,) = res.faults
    assert out.response == "stop"
    assert out.speed_at_onset is not None
    assert out.speed_at_onset > 0.1
    assert out.stop_latency is not None
    assert out.stop_latency < 0.5
    assert res.robot_collisions == 0
