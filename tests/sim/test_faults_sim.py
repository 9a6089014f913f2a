"""Faults through the real simulator's message filter and user events."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from intelligent_lead.messages import EncoderReading, SkeletonFrame
from intelligent_lead.sim.faults import FaultInjector, FaultKind, FaultSpec
from intelligent_lead.sim.scenario import load_scenario
from intelligent_lead.sim.simulation import Simulation, SimulationConfig


def _sim(faults: list[FaultSpec]) -> tuple[Simulation, FaultInjector]:
    inj = FaultInjector(faults, seed=1)
    sim = Simulation(
        SimulationConfig(
            scenario=load_scenario("guide_dog"),
            seed=1,
            events=inj.events(),
            message_filter=inj.filter,
        )
    )
    return sim, inj


def test_stalled_encoders_send_nothing_in_the_window() -> None:
    sim, inj = _sim([FaultSpec(FaultKind.STREAM_STALL, 0.2, 0.2, {"source": "encoders"})])
    msgs = sim.advance(0.6)
    enc = [m.t for m in msgs if isinstance(m, EncoderReading)]
    assert not any(0.2 <= t < 0.4 for t in enc)
    assert any(t >= 0.4 for t in enc)
    assert any(t < 0.2 for t in enc)
    assert sim.stats.dropped_by_filter["encoders"] == inj.activity()[0].affected == 50  # 250 Hz


def test_stuck_joint_through_the_simulator_and_out_of_view() -> None:
    sim, _ = _sim(
        [
            FaultSpec(FaultKind.ENCODER_STUCK, 0.1, 0.3, {"joint": 0}),
            FaultSpec(FaultKind.USER_OUT_OF_VIEW, 0.1, 0.3),
        ]
    )
    msgs = sim.advance(0.5)
    stuck = {int(m.counts[0]) for m in msgs if isinstance(m, EncoderReading) and 0.1 <= m.t < 0.4}
    assert len(stuck) == 1
    frames = [m for m in msgs if isinstance(m, SkeletonFrame) and 0.1 <= m.t < 0.4]
    assert frames
    assert all(len(f.joints) == 0 for f in frames)


def test_lead_released_lets_go_of_the_handle() -> None:
    sim, _ = _sim([FaultSpec(FaultKind.LEAD_RELEASED, 0.2, 0.3)])
    sim.advance(0.1)
    assert sim.truth().user_holding
    sim.advance(0.3)
    assert not sim.truth().user_holding
    assert np.isfinite(sim.truth().user_distance)


def test_a_scenario_user_slower_than_the_default_pace_is_accepted() -> None:
    """A scenario's [user] max_speed below the default comfortable pace (0.8 m/s) used to be
    refused (comfortable_speed > max_speed); the user now keeps to its own top speed."""
    scenario = load_scenario("guide_dog")
    assert scenario.user is not None
    slow = replace(scenario, user=replace(scenario.user, max_speed=0.7))
    sim = Simulation(SimulationConfig(scenario=slow, seed=1))
    assert sim.user is not None
    cfg = sim.user._config
    assert cfg.max_speed == 0.7
    assert cfg.comfortable_speed == 0.7
    # the thesis's user (1 m/s) keeps the default pace
    fast = Simulation(SimulationConfig(scenario=scenario, seed=1))
    assert fast.user is not None
    assert fast.user._config.comfortable_speed == 0.8
