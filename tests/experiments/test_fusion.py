"""``ilead run fusion``: the file it writes and what the rule reads from it."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.experiments.fusion import CONDITIONS, condition_config
from intelligent_lead.experiments.fusion_study import ESTIMATORS, run_estimators
from intelligent_lead.experiments.registry import run_experiment
from intelligent_lead.sim.lead_ride import simulate_ride


def test_fusion_json_schema(tmp_path: Path) -> None:
    """The issue's schema, every condition × estimator, and the report and figures."""
    out = tmp_path / "fusion"
    result = run_experiment("fusion", out, seed=3, max_duration=2.5)
    doc = json.loads((out / "fusion.json").read_text())
    assert set(doc["conditions"]) == set(CONDITIONS)
    for cond in CONDITIONS:
        assert set(doc["conditions"][cond]) == set(ESTIMATORS)
        for entry in doc["conditions"][cond].values():
            assert isinstance(entry["wrist_world_rms"], float)
            assert entry["wrist_world_rms"] > 0
            assert isinstance(entry["wrist_velocity_rms"], float)
            assert isinstance(entry["diverged"], bool)
    assert (out / "report.md").is_file()
    assert (out / "fig_fusion_rms.png").is_file()
    assert (out / "fig_fusion_errors.png").is_file()
    assert result.safe


def test_fk_only_error_on_a_smooth_floor_is_the_quantisation() -> None:
    """Independent reference: FK of 4096-count encoders on a flat floor errs by the
    quantisation only — uniform ±step/2 per joint (σ = step/√12) mapped through the lever,
    well under 1 mm — so the world transform and truth of the ride agree."""
    cfg = condition_config("smooth", 2.5)
    ride = simulate_ride(cfg, np.random.default_rng(0))
    fk = run_estimators(ride, cfg, names=("fk_only",))["fk_only"]
    assert fk.position_rms() < 1e-3
    assert not fk.diverged


@pytest.mark.slow
def test_the_rule_on_a_full_run(tmp_path: Path) -> None:
    """fused ≤ 1.05 × fk_only everywhere, ≤ 0.8 × in rough or encoder_dropout (20 s rides)."""
    run_experiment("fusion", tmp_path / "f", seed=0)
    rule = json.loads((tmp_path / "f" / "fusion.json").read_text())["rule"]
    assert rule["never_more_than_5_percent_worse"]
    assert rule["at_least_20_percent_better_in"]
