"""A simulated guide-dog run → bag → replay reproduces the live outputs bit for bit."""

from __future__ import annotations

import csv
import math
import os
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from intelligent_lead.errors import LogFormatError
from intelligent_lead.io.bag import LogReader, LogWriter
from intelligent_lead.io.ros_convert import HistogramRecord
from intelligent_lead.messages import (
    DriveMode,
    InputMessage,
    LeadOutput,
    VelocityCommand,
    WheelCommand,
)
from intelligent_lead.runtime.loop import ControlClock, LoopHooks, replay, run_closed_loop
from intelligent_lead.runtime.replay import (
    INPUT_TOPICS,
    REPLAY_PREFIX,
    ReplayResult,
    RunMetadata,
    RunRecorder,
    config_to_json,
    read_run_metadata,
    replay_log,
    scenario_system_config,
    write_replay,
    write_run_metadata,
)
from intelligent_lead.runtime.system import GuideRobotSystem, StepRecord
from intelligent_lead.sim.scenario import load_scenario
from intelligent_lead.sim.simulation import Simulation, SimulationConfig

DURATION = 5.0


@dataclass(frozen=True)
class LiveRun:
    log: Path
    steps: list[StepRecord]
    inputs: list[InputMessage]
    outputs: list[object]


def _record(
    name: str, seed: int, duration: float, log: Path, skip: frozenset[int] = frozenset()
) -> LiveRun:
    """Run scenario ``name`` in simulation, logging as ``ilead run`` should; the ticks in
    ``skip`` are left out, as a live loop that fell behind leaves them."""
    scenario = load_scenario(name)
    sim = Simulation(SimulationConfig(scenario=scenario, seed=seed))
    config = scenario_system_config(scenario)
    clock = ControlClock(20.0)
    inputs: list[InputMessage] = []
    outputs: list[object] = []
    with LogWriter(log) as writer:
        write_run_metadata(writer, RunMetadata(config=config, scenario=name, seed=seed))
        recorder = RunRecorder(writer, clock)

        def sink(msg: object) -> None:
            outputs.append(msg)
            recorder.sink(msg)

        system = GuideRobotSystem(config, sink)
        ticks = [t for k, t in enumerate(clock.ticks(duration), 1) if k not in skip]
        steps = run_closed_loop(
            sim,
            system,
            duration,
            clock,
            hooks=recorder.hooks(LoopHooks(on_message=inputs.append)),
            ticks=ticks,
        )
    return LiveRun(log, steps, inputs, outputs)


@pytest.fixture(scope="module")
def live_run(tmp_path_factory: pytest.TempPathFactory) -> LiveRun:
    return _record("guide_dog", 3, DURATION, tmp_path_factory.mktemp("run") / "log")


@pytest.fixture(scope="module")
def replayed(live_run: LiveRun) -> ReplayResult:
    return replay_log(live_run.log)


def _same(a: object, b: object) -> bool:
    """Field-by-field bitwise equality (NaN equals NaN), arrays included."""
    if type(a) is not type(b):
        return False
    for name in a.__dataclass_fields__:  # type: ignore[attr-defined]
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(x, np.ndarray):
            if not np.array_equal(x, y, equal_nan=True):
                return False
        elif isinstance(x, float):
            if not (x == y or (math.isnan(x) and math.isnan(y))):
                return False
        elif x != y:
            return False
    return True


@pytest.mark.slow
def test_replay_reproduces_the_live_run_bitwise(live_run: LiveRun, replayed: ReplayResult) -> None:
    result = replayed
    assert result.inputs == len(live_run.inputs)
    assert [s.t for s in result.steps] == [s.t for s in live_run.steps]
    leads = [(a.lead, b.lead) for a, b in zip(live_run.steps, result.steps, strict=True)]
    assert sum(a is not None for a, _ in leads) == len(leads)  # guide dog uses O_D each tick
    for live, again in leads:
        assert _same(live, again), (live, again)
    for a, b in zip(live_run.steps, result.steps, strict=True):
        assert _same(a.control.wheels, b.control.wheels)
        assert _same(a.control.velocity, b.control.velocity)
        assert a.safety.reasons == b.safety.reasons
        assert a.pose == b.pose
    # every emitted output, VFH+ histograms and safety events included, in the same order
    emitted = [m for _, m in result.replayed]
    assert len(emitted) == len(live_run.outputs)
    assert all(_same(a, b) for a, b in zip(live_run.outputs, emitted, strict=True))
    # and against what the log says was recorded
    assert set(result.compared) >= {"user_distance", "wheel_left", "wheel_right", "linear"}
    assert result.max_difference == 0.0
    recorded_leads = [r.value for r in result.recorded if isinstance(r.value, LeadOutput)]
    assert all(
        _same(a, b) for a, b in zip(recorded_leads, [s.lead for s in live_run.steps], strict=True)
    )
    kinds = {type(r.value) for r in result.recorded}
    assert {LeadOutput, WheelCommand, VelocityCommand, HistogramRecord} <= kinds
    assert not result.truncated


@pytest.mark.slow
@pytest.mark.parametrize(
    ("name", "seed"), [("collaboration", 4), ("obstacle_avoidance", 5), ("joystick", 6)]
)
def test_every_mode_replays_bitwise(name: str, seed: int, tmp_path: Path) -> None:
    run = _record(name, seed, 3.0, tmp_path / "log")
    result = replay_log(run.log)
    assert all(s.control.mode is result.config.mode for s in run.steps)
    emitted = [m for _, m in result.replayed]
    assert len(emitted) == len(run.outputs)
    assert all(_same(a, b) for a, b in zip(run.outputs, emitted, strict=True))
    assert result.max_difference == 0.0


@pytest.mark.slow
def test_a_run_that_skipped_ticks_replays_at_the_ticks_it_ran(tmp_path: Path) -> None:
    skip = frozenset(range(10, 20)) | {31, 45}
    run = _record("guide_dog", 1, 3.0, tmp_path / "log", skip)
    assert len(run.steps) == 60 - len(skip)
    result = replay_log(run.log)
    assert [s.t for s in result.steps] == [s.t for s in run.steps]
    emitted = [m for _, m in result.replayed]
    assert len(emitted) == len(run.outputs)
    assert all(_same(a, b) for a, b in zip(run.outputs, emitted, strict=True))
    assert result.max_difference == 0.0


@pytest.mark.slow
def test_late_inputs_keep_their_hand_over_tick(live_run: LiveRun) -> None:
    """Why the bag time is the hand-over tick: the IMU model delivers one sample late.

    A sample stamped exactly at a tick reaches the live loop in the *next* tick's batch;
    delivering it by its own stamp would hand it over one tick early. The IMU is stamped at
    the physics step it samples (steps 8 and 12 ms apart), so about a quarter of its
    samples fall exactly on a control tick; each of those is checked.
    """
    records = list(LogReader(live_run.log).messages(["/lead/imu"]))
    assert records
    ticks = {round(ControlClock(20.0).tick(k) * 1e9) for k in range(1, 200)}
    late = 0
    for rec in records:
        stamp = rec.value.t  # type: ignore[attr-defined]
        assert round(rec.t * 1e9) in ticks  # bag time = a control tick
        assert rec.t >= stamp
        if round(stamp * 1e9) in ticks:
            assert rec.t == pytest.approx(stamp + 0.05)
            late += 1
    assert late >= 40


@pytest.mark.slow
def test_configuration_is_stored_with_the_log(live_run: LiveRun) -> None:
    stored = read_run_metadata(LogReader(live_run.log))
    assert stored is not None
    want = scenario_system_config(load_scenario("guide_dog"))
    assert config_to_json(stored.config) == config_to_json(want)
    assert stored.control_rate_hz == 20.0
    assert (stored.scenario, stored.seed, stored.source) == ("guide_dog", 3, "simulation")


@pytest.mark.slow
def test_cut_short_log_replays_up_to_the_cut(live_run: LiveRun, tmp_path: Path) -> None:
    cut = tmp_path / "cut"
    shutil.copytree(live_run.log, cut)
    (cut / "metadata.yaml").unlink()
    mcap = next(cut.glob("*.mcap"))
    os.truncate(mcap, int(mcap.stat().st_size * 0.6))
    result = replay_log(cut)  # the configuration survives in the /metadata message
    assert result.truncated
    assert "cut" in result.problem
    n = len(result.steps)
    assert 0 < n < len(live_run.steps)
    for a, b in zip(live_run.steps[:n], result.steps, strict=True):
        assert _same(a.lead, b.lead)
        assert _same(a.control.wheels, b.control.wheels)
    assert result.max_difference == 0.0


@pytest.mark.slow
def test_write_replay_puts_both_side_by_side(
    live_run: LiveRun, replayed: ReplayResult, tmp_path: Path
) -> None:
    result = replayed
    bag, table = write_replay(result, tmp_path / "out")
    with table.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == len(result.steps)
    for name in ("user_distance", "speed_command", "wheel_left", "linear"):
        assert f"recorded_{name}" in rows[0]
        assert f"replayed_{name}" in rows[0]
    for row, step in zip(rows, live_run.steps, strict=True):
        assert float(row["t"]) == step.t
        assert float(row["replayed_wheel_left"]) == step.control.wheels.left
        assert row["recorded_wheel_left"] == row["replayed_wheel_left"]
    reader = LogReader(bag)
    counts = {s.topic: s.count for s in reader.info().topics}
    assert counts[REPLAY_PREFIX + "/lead/output"] == counts["/lead/output"] == len(result.steps)
    assert counts[REPLAY_PREFIX + "/wheel_cmd"] == len(result.steps)
    assert read_run_metadata(reader) is not None
    # the written bag replays to the same outputs again
    again = replay_log(bag)
    assert again.max_difference == 0.0
    with pytest.raises(LogFormatError, match="exists"):
        write_replay(result, tmp_path / "out")


@pytest.mark.slow
def test_user_bag_with_other_topic_names_via_remap(live_run: LiveRun, tmp_path: Path) -> None:
    """A stranger's bag: standard types, own topic names, stamps as bag times, no config."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    from intelligent_lead.io.ros_convert import DEFAULT_TOPICS, RosConverter, custom_typestore

    store = custom_typestore()
    conv = RosConverter(store)
    names = {topic: f"/robot1{topic.replace('/lead', '/arm')}" for topic in INPUT_TOPICS}
    messages = sorted(live_run.inputs, key=lambda m: m.t)
    path = tmp_path / "user_bag"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conns = {}
        for msg in messages:
            topic, msgtype = DEFAULT_TOPICS[type(msg)]
            if topic not in conns:
                conns[topic] = writer.add_connection(names[topic], msgtype, typestore=store)
            writer.write(
                conns[topic], round(msg.t * 1e9), store.serialize_cdr(conv.to_ros(msg), msgtype)
            )
    config = scenario_system_config(load_scenario("guide_dog"))
    with pytest.raises(LogFormatError, match="stores no system configuration"):
        replay_log(path)
    remap = {v: k for k, v in names.items()}
    result = replay_log(path, config, remap=remap)
    assert result.inputs == len(messages)
    assert result.compared == ()  # nothing recorded to compare with
    # delivered by stamp: the same as the loop's replay over the stamp-ordered messages
    ref = replay(messages, GuideRobotSystem(config), result.steps[-1].t, ControlClock(20.0))
    assert len(ref) == len(result.steps)
    for a, b in zip(ref, result.steps, strict=True):
        assert _same(a.lead, b.lead)
        assert _same(a.control.wheels, b.control.wheels)
    # without the remap none of its topics is an input
    assert replay_log(path, config).inputs == 0


@pytest.mark.slow
def test_mode_override_replays_in_another_mode(live_run: LiveRun) -> None:
    result = replay_log(live_run.log, mode=DriveMode.MOBILE_JOYSTICK)
    assert result.config.mode is DriveMode.MOBILE_JOYSTICK
    assert all(s.pose is None for s in result.steps)  # this mode uses no pose
    assert len(result.steps) == len(live_run.steps)


def test_missing_or_invalid_log_is_a_typed_error(tmp_path: Path) -> None:
    with pytest.raises(LogFormatError, match="no log"):
        replay_log(tmp_path / "nothing")
    (tmp_path / "x.mcap").write_bytes(b"garbage")
    with pytest.raises(LogFormatError, match="bad magic"):
        replay_log(tmp_path / "x.mcap")


def test_log_plant_hands_over_by_bag_time_in_order() -> None:
    from intelligent_lead.messages import WheelOdometry
    from intelligent_lead.runtime.replay import LogPlant

    def odo(t: float) -> WheelOdometry:
        return WheelOdometry(t=t, left=t, right=0.0)

    # (bag time, stamp): the second arrives late, stamped before the first
    plant = LogPlant([(0.05, odo(0.04)), (0.1, odo(0.03)), (0.1, odo(0.09)), (0.2, odo(0.2))])
    assert [m.t for m in plant.advance(0.05)] == [0.04]
    assert [m.t for m in plant.advance(0.1)] == [0.03, 0.09]
    assert plant.advance(0.15) == []
    assert [m.t for m in plant.advance(1.0)] == [0.2]
    assert plant.last_time == 0.2
    plant.apply(WheelCommand(t=0.05, left=0.1, right=0.1))
    assert len(plant.commands) == 1
