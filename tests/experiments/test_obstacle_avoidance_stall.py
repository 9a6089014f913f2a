"""Experiment 5.2 runs without dithering: no stretch over 5 s without progress (a study:
two closed-loop laps of ~90 s each, minutes of CPU)."""

from __future__ import annotations

from pathlib import Path

import pytest

from intelligent_lead.experiments.registry import run_experiment


@pytest.mark.study
@pytest.mark.parametrize("seed", [0, 2])
def test_obstacle_avoidance_has_no_five_second_stall(seed: int, tmp_path: Path) -> None:
    result = run_experiment("obstacle-avoidance", tmp_path / "oa", seed=seed, write_log=False)
    runs = result.document["runs"]
    assert isinstance(runs, list)
    assert len(runs) == 2
    for run in runs:
        assert run["finished"] is True
        assert run["collisions"] == {"robot": 0, "user": 0}
        assert run["longest_stall"] <= 5.0
