"""A chapter-5 experiment on the link-angle lead: ``ilead run guide-dog --scenario`` with
the shipped ``guide_dog_link_angle`` scenario (robot file ``lead = "link_angle"``)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner

from intelligent_lead.cli import run_cmd
from intelligent_lead.messages import EncoderReading, ImuSample, LeadKind, LinkImuSample
from intelligent_lead.runtime.configure import scenario_system_config
from intelligent_lead.sim.scenario import _scenario_dir, load_scenario
from intelligent_lead.sim.simulation import Simulation, SimulationConfig


@pytest.fixture
def app() -> typer.Typer:
    a = typer.Typer()
    run_cmd.register(a)

    @a.callback()
    def _root() -> None:
        """Test root."""

    return a


def test_the_scenario_selects_the_link_angle_lead() -> None:
    scenario = load_scenario("guide_dog_link_angle")
    assert scenario.robot.lead is LeadKind.LINK_ANGLE
    assert load_scenario("guide_dog").robot.lead is LeadKind.SERIAL_ENCODER
    config = scenario_system_config(scenario, plan_routes=False)
    assert config.lead.kind is LeadKind.LINK_ANGLE
    sim = Simulation(SimulationConfig(scenario=scenario, seed=0))
    msgs = sim.advance(0.1)
    assert not any(isinstance(m, EncoderReading | ImuSample) for m in msgs)
    units = {m.link for m in msgs if isinstance(m, LinkImuSample)}
    assert units == {0, 1, 2, 3, 4}


@pytest.mark.timeout(300)
def test_guide_dog_runs_on_the_link_angle_lead(tmp_path: Path, app: typer.Typer) -> None:
    scenario = _scenario_dir() / "guide_dog_link_angle.toml"
    out = tmp_path / "la"
    res = CliRunner().invoke(
        app,
        [
            *("run", "guide-dog", "--scenario", str(scenario), "--out", str(out)),
            *("--max-duration", "4", "--no-log"),
        ],
    )
    # a 4 s run does not reach the goal: exit 1 (targets missed), never an error
    assert res.exit_code in (0, 1), res.output
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["collisions"] == {"robot": 0, "user": 0}
    # the hand from (2.16) against the simulated truth, and O_D (4.9) from it
    assert doc["wrist_error"]["n"] >= 40
    assert doc["wrist_error"]["rms"] < 0.02
    assert doc["user_distance_error"]["rms"] < 0.05
    assert abs(doc["user_distance"]["mean"] - 0.8) < 0.1
