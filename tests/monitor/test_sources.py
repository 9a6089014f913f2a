"""Live and replay sources: the frames carry exactly the pipeline's values at each tick."""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import InvalidInputError
from intelligent_lead.experiments.definitions import system_config_for_scenario
from intelligent_lead.io.bag import LogReader, LogWriter
from intelligent_lead.kinematics.dh import forward_kinematics
from intelligent_lead.kinematics.encoder import MAE2_A2
from intelligent_lead.kinematics.lead_arm import THESIS_LEAD
from intelligent_lead.lead.pipeline import LeadPipeline
from intelligent_lead.messages import (
    LeadOutput,
    SafetyEvent,
    StopReason,
    VelocityCommand,
)
from intelligent_lead.monitor.sources import (
    Action,
    LiveConfig,
    LiveSource,
    ReplayConfig,
    ReplaySource,
    SourceKind,
)
from intelligent_lead.runtime.loop import run_closed_loop
from intelligent_lead.runtime.replay import INPUT_TOPICS, read_run_metadata
from intelligent_lead.runtime.system import GuideRobotSystem
from intelligent_lead.sim.scenario import load_scenario
from intelligent_lead.sim.simulation import Simulation, SimulationConfig
from tests.monitor.conftest import RecordedRun

LEAD_FIELDS = (
    "user_distance",
    "speed_command",
    "turn_command",
    "theta_v",
    "theta_h",
    "theta_e",
    "shoulder_wrist",
    "gate_open",
    "reason",
    "state",
)


def _same_lead(a: LeadOutput | None, b: LeadOutput | None) -> bool:
    if a is None or b is None:
        return a is b
    for name in LEAD_FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, float) and math.isnan(x):
            if not math.isnan(y):
                return False
        elif x != y:
            return False
    return True


class FakeClock:
    def __init__(self) -> None:
        self.now = 50.0

    def __call__(self) -> float:
        return self.now


def test_live_frames_hold_the_closed_loop_values() -> None:
    duration = 1.0
    source = LiveSource(LiveConfig("guide_dog", seed=5, duration=duration))
    frames = []
    while (frame := source.step_once()) is not None:
        frames.append(frame)
    assert source.step_once() is None
    # the same run through the library's loop, configured the one documented way
    scenario = load_scenario("guide_dog")
    config = system_config_for_scenario(scenario)
    sim = Simulation(SimulationConfig(scenario=scenario, seed=5))
    records = run_closed_loop(sim, GuideRobotSystem(config), duration)
    assert [f.t for f in frames] == [r.t for r in records]
    for f, r in zip(frames, records, strict=True):
        assert _same_lead(f.lead, r.lead), (f.t, f.lead, r.lead)
        assert f.velocity == r.control.velocity
        assert f.safety_reasons == r.safety.reasons
    # the drawn link is the forward kinematics of the measured encoders: within the
    # quantisation of 8 joints (½ count each) times the 0.61 m reach of the true handle
    true_q = sim.truth().joint_angles
    assert true_q is not None
    handle = forward_kinematics(THESIS_LEAD, true_q)[:3, 3]
    last = frames[-1].link_lead
    assert last is not None
    bound = 8 * 0.61 * math.pi / MAE2_A2.counts_per_rev
    assert np.linalg.norm(last[-1] - handle) <= bound
    assert frames[-1].truth["robot_x"] == sim.truth().robot.x


def test_live_controls_and_thread() -> None:
    source = LiveSource(LiveConfig("guide_dog", seed=1, duration=0.5, speed=100.0))
    with pytest.raises(InvalidInputError, match="replays only"):
        source.control(Action.SEEK, 1.0)
    with pytest.raises(InvalidInputError, match="speed"):
        source.control(Action.SPEED, 0.0)
    assert source.control(Action.SPEED, 50.0).speed == 50.0
    source.start()
    try:
        deadline = time.monotonic() + 20.0
        while not source.status().finished and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        source.stop()
    status = source.status()
    assert status.finished
    assert status.kind is SourceKind.LIVE
    assert not status.can_seek
    assert source.error is None
    assert len(source.buffer) == 10  # 0.5 s at 20 Hz
    assert status.t == pytest.approx(0.5)


def test_replay_serves_the_recorded_outputs(recorded_run: RecordedRun) -> None:
    source = ReplaySource(ReplayConfig(path=recorded_run.log))
    assert source.scene.walls  # the log's metadata names guide_dog: its map is drawn
    for step in recorded_run.steps:
        frame = source.at(step.t)
        assert frame is not None
        assert frame.t == step.t
        assert _same_lead(frame.lead, step.lead), (step.t, frame.lead, step.lead)
        assert frame.velocity == step.control.velocity
        if step.pose is not None:
            # PoseStamped keeps x, y as float64; the yaw goes through a quaternion
            assert frame.estimate is not None
            assert (frame.estimate.x, frame.estimate.y) == (step.pose.x, step.pose.y)
            assert frame.estimate.yaw == pytest.approx(step.pose.yaw, abs=1e-12)
        if step.vfh is not None:
            assert frame.histogram is not None
            assert frame.histogram.direction == step.vfh.chosen


def test_replay_values_match_a_pipeline_run_on_the_log(recorded_run: RecordedRun) -> None:
    """A LeadOutput computed here from the log's own input messages equals the served one."""
    source = ReplaySource(ReplayConfig(path=recorded_run.log))
    reader = LogReader(recorded_run.log)
    meta = read_run_metadata(reader)
    assert meta is not None  # the system configuration the run used, lead pipeline included
    inputs = [(rec.t, rec.value) for rec in reader.messages(INPUT_TOPICS)]
    pipeline = LeadPipeline(meta.config.lead)
    k = 0
    checked = 0
    for i, step in enumerate(recorded_run.steps):
        while k < len(inputs) and inputs[k][0] <= step.t:
            pipeline.handle(inputs[k][1])  # type: ignore[arg-type]
            k += 1
        expected = pipeline.output(step.t)  # asked every tick, as the robot's system does
        if i % 7:
            continue
        frame = source.at(step.t)
        assert frame is not None
        assert frame.lead is not None
        for name in ("user_distance", "speed_command", "turn_command", "theta_v", "theta_h"):
            a, b = getattr(frame.lead, name), getattr(expected, name)
            assert (math.isnan(a) and math.isnan(b)) or a == pytest.approx(b, abs=1e-12)
        checked += 1
    assert checked >= 5


def test_replay_playback_controls(recorded_run: RecordedRun) -> None:
    clock = FakeClock()
    source = ReplaySource(ReplayConfig(path=recorded_run.log, speed=2.0), clock)
    st = source.status()
    assert st.kind is SourceKind.REPLAY
    assert st.playing
    assert st.can_seek
    t0 = st.t_min
    clock.now += 0.5
    assert source.status().t == pytest.approx(t0 + 1.0)
    assert all(f.t <= t0 + 1.0 + 1e-9 for f in source.window(-math.inf, math.inf))
    paused = source.control(Action.PAUSE)
    clock.now += 5.0
    assert not paused.playing
    assert source.status().t == pytest.approx(t0 + 1.0)
    assert source.control(Action.SEEK, 2.0).t == pytest.approx(2.0)
    current = source.current()
    assert current is not None
    assert current.t == pytest.approx(2.0)
    end = source.control(Action.SEEK, 1e6)
    assert end.t == end.t_max
    played = source.control(Action.PLAY)  # at the end: plays again from the start
    assert played.t == pytest.approx(t0)
    source.control(Action.SPEED, 4.0)
    clock.now += 0.25
    assert source.status().t == pytest.approx(t0 + 1.0)
    with pytest.raises(InvalidInputError, match="seek needs"):
        source.control(Action.SEEK, None)
    with pytest.raises(InvalidInputError, match="speed"):
        source.control(Action.SPEED, -1.0)


def test_replay_rebuilds_the_safety_state_from_events(tmp_path: Path) -> None:
    log = tmp_path / "events"
    with LogWriter(log) as writer:
        for k in range(1, 21):
            t = k * 0.05
            writer.write(VelocityCommand(t=t, linear=0.1 * k, angular=0.0))
            if k == 4:
                writer.write(SafetyEvent(t=t, reason=StopReason.USER_LOST, active=True))
            if k == 6:
                writer.write(SafetyEvent(t=t, reason=StopReason.OPERATOR, active=True))
            if k == 10:
                writer.write(SafetyEvent(t=t, reason=StopReason.USER_LOST, active=False))
    source = ReplaySource(ReplayConfig(path=log))
    assert not source.scene.walls  # no scenario: no map

    def reasons(t: float) -> frozenset[StopReason]:
        frame = source.at(t)
        assert frame is not None
        return frame.safety_reasons

    assert reasons(0.15) == frozenset()
    assert reasons(0.2) == {StopReason.USER_LOST}
    assert reasons(0.4) == {StopReason.USER_LOST, StopReason.OPERATOR}
    assert reasons(0.5) == {StopReason.OPERATOR}
    last = source.at(1.0)
    assert last is not None
    assert last.safety_stop
    assert last.velocity is not None
    assert last.velocity.linear == pytest.approx(2.0)
    assert last.lead is None  # no lead output recorded


def test_replay_of_an_empty_log_is_refused(tmp_path: Path) -> None:
    log = tmp_path / "empty"
    with LogWriter(log):
        pass
    with pytest.raises(InvalidInputError, match="no messages"):
        ReplaySource(ReplayConfig(path=log))


def test_replay_skips_long_gaps(tmp_path: Path) -> None:
    log = tmp_path / "gap"
    with LogWriter(log) as writer:
        for k in range(1, 11):
            writer.write(VelocityCommand(t=k * 0.05, linear=0.1, angular=0.0))
        writer.write(VelocityCommand(t=100.0, linear=0.2, angular=0.0))
    source = ReplaySource(ReplayConfig(path=log))
    assert len(source.buffer) < 40  # not the 2000 empty ticks of the gap
    last = source.at(100.0)
    assert last is not None
    assert last.t == pytest.approx(100.0)
    assert last.velocity is not None
    assert last.velocity.linear == 0.2
    before = source.at(99.0)  # the newest frame before the gap: its last message
    assert before is not None
    assert before.t == pytest.approx(0.5)
