"""The streaming replay (``ilead replay``): same files as the kept one, memory flat in the log."""

from __future__ import annotations

import math
import shutil
import tracemalloc
from collections.abc import Iterator
from pathlib import Path

import pytest

from intelligent_lead.errors import LogFormatError
from intelligent_lead.io.bag import LogReader
from intelligent_lead.messages import (
    GateReason,
    InputMessage,
    LeadOutput,
    UserState,
    WheelCommand,
    WheelOdometry,
)
from intelligent_lead.runtime.loop import ControlClock, LoopHooks, run_closed_loop
from intelligent_lead.runtime.replay import (
    LogPlant,
    replay_log,
    replay_to,
    scenario_system_config,
    write_replay,
)
from intelligent_lead.runtime.replay_files import (
    COMPARED_NAMES,
    ROW_WINDOW,
    Differences,
    Row,
    TickRows,
    gap,
)
from intelligent_lead.runtime.system import GuideRobotSystem
from intelligent_lead.sim.scenario import load_scenario
from tests.runtime.test_replay import _record


def _lead(t: float, distance: float) -> LeadOutput:
    return LeadOutput(
        t=t,
        user_distance=distance,
        speed_command=0.0,
        turn_command=0.0,
        gate_open=True,
        reason=GateReason.OPEN,
        state=UserState.TRACKING,
        theta_v=0.0,
        theta_h=0.0,
    )


@pytest.mark.parametrize(
    ("recorded", "replayed", "want"),
    [
        (1.0, 1.0, 0.0),
        (1.0, 0.25, 0.75),
        (-2.0, 1.0, 3.0),
        (math.nan, math.nan, 0.0),
        (math.nan, 1.0, math.inf),
        (1.0, math.nan, math.inf),
    ],
)
def test_gap_counts_nan_in_both_as_equal(recorded: float, replayed: float, want: float) -> None:
    assert gap(recorded, replayed) == want


def test_differences_compare_only_what_the_recording_has() -> None:
    diffs = Differences()
    assert diffs.compared == ()
    assert diffs.max_difference == 0.0
    diffs.add((0.05, {"wheel_left": 0.5}, {"wheel_left": 0.25, "linear": 9.0}))
    diffs.add((0.10, {"wheel_left": 0.5, "user_distance": 1.0}, {"user_distance": 1.0}))
    assert diffs.compared == ("user_distance", "wheel_left")  # in COMPARED_FIELDS order
    assert diffs.difference("user_distance") == 0.0
    assert diffs.difference("wheel_left") == math.inf  # the replay lacks it at 0.10
    assert diffs.difference("linear") == 0.0  # never recorded: not compared
    assert set(diffs.compared) <= set(COMPARED_NAMES)


def test_tick_rows_file_values_by_stamp_and_hand_rows_on_in_order() -> None:
    rows: list[Row] = []
    lined = TickRows(rows.append)
    lined.recorded(_lead(0.05, 1.0))
    lined.recorded(_lead(0.07, 5.0))  # stamped between ticks: matches none
    lined.replayed(_lead(0.05, 1.5))
    lined.tick(0.05)
    lined.replayed(WheelCommand(t=0.1, left=0.2, right=0.3))
    lined.tick(0.1)
    lined.recorded(_lead(0.1, 2.0))  # arrives after its tick ran, within the window
    assert rows == []  # rows stay open for ROW_WINDOW ticks
    lined.close()
    assert [r[0] for r in rows] == [0.05, 0.1]
    assert rows[0][1]["user_distance"] == 1.0
    assert rows[0][2]["user_distance"] == 1.5
    assert rows[1][1] == {
        "user_distance": 2.0,
        "speed_command": 0.0,
        "turn_command": 0.0,
        "theta_v": 0.0,
        "theta_h": 0.0,
    }
    assert rows[1][2] == {"wheel_left": 0.2, "wheel_right": 0.3}
    assert lined.ticks == 2


def test_tick_rows_keep_a_bounded_window() -> None:
    rows: list[Row] = []
    lined = TickRows(rows.append)
    n = 3 * ROW_WINDOW
    for k in range(1, n + 1):
        t = k / 20.0
        lined.recorded(_lead(t, float(k)))
        lined.replayed(_lead(t, float(k)))
        lined.tick(t)
        assert k - len(rows) <= ROW_WINDOW  # open rows
    assert len(rows) == n - ROW_WINDOW
    late = _lead(1 / 20.0, 99.0)  # its row was handed on long ago: not compared
    lined.recorded(late)
    lined.close()
    assert len(rows) == n
    assert [r[1]["user_distance"] for r in rows] == [float(k) for k in range(1, n + 1)]


def test_log_plant_reads_its_inputs_as_the_loop_goes() -> None:
    read: list[float] = []

    def inputs() -> Iterator[tuple[float, InputMessage]]:
        for k in range(1, 1000):
            read.append(k / 100)
            yield k / 100, WheelOdometry(t=k / 100, left=0.0, right=0.0)

    plant = LogPlant(inputs(), keep_commands=False)
    assert len(plant.advance(0.05)) == 5
    assert read[-1] == 0.06  # one ahead, no more
    plant.apply(WheelCommand(t=0.05, left=0.0, right=0.0))
    assert plant.commands == []
    assert plant.last_time == 0.05


def test_the_loop_can_hand_its_records_to_on_step_only() -> None:
    config = scenario_system_config(load_scenario("guide_dog"))
    seen: list[float] = []
    plant = LogPlant([])
    hooks = LoopHooks(on_step=lambda record: seen.append(record.t))
    kept = run_closed_loop(plant, GuideRobotSystem(config), 0.5, ControlClock(20.0))
    dropped = run_closed_loop(
        plant, GuideRobotSystem(config), 0.5, ControlClock(20.0), hooks, keep_records=False
    )
    assert dropped == []
    assert seen == [r.t for r in kept]
    assert len(seen) == 10


@pytest.fixture(scope="module")
def log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return _record("guide_dog", 5, 3.0, tmp_path_factory.mktemp("run") / "log").log


@pytest.mark.slow
def test_replay_to_writes_what_the_kept_replay_writes(log: Path, tmp_path: Path) -> None:
    kept = replay_log(log)
    bag, table = write_replay(kept, tmp_path / "kept")
    summary = replay_to(log, tmp_path / "streamed")
    assert summary.ticks == len(kept.steps)
    assert summary.inputs == kept.inputs
    assert summary.differences.compared == kept.compared != ()
    for name in kept.compared:
        assert summary.differences.difference(name) == kept.difference(name) == 0.0
    assert summary.table.read_bytes() == table.read_bytes()
    assert list(LogReader(summary.bag).raw()) == list(LogReader(bag).raw())
    assert LogReader(summary.bag).metadata() == LogReader(log).metadata()


@pytest.mark.slow
def test_a_failed_replay_leaves_nothing(log: Path, tmp_path: Path) -> None:
    damaged = tmp_path / "damaged"
    shutil.copytree(log, damaged)
    mcap = next(damaged.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    data[len(data) // 2 : len(data) // 2 + 64] = bytes(64)
    mcap.write_bytes(bytes(data))
    with pytest.raises(LogFormatError, match="corrupt"):
        replay_to(damaged, tmp_path / "made" / "out")
    assert not (tmp_path / "made").exists()  # the folders it made are gone too
    kept = tmp_path / "given"
    kept.mkdir()
    with pytest.raises(LogFormatError, match="corrupt"):
        replay_to(damaged, kept)
    assert kept.is_dir()  # the caller's folder stays, empty
    assert list(kept.iterdir()) == []


def _peak_bytes(fn: object, *args: object) -> int:
    tracemalloc.start()
    try:
        fn(*args)  # type: ignore[operator]
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.slow
def test_replay_to_memory_does_not_grow_with_the_log(tmp_path: Path) -> None:
    short = _record("guide_dog", 2, 2.0, tmp_path / "short").log
    long = _record("guide_dog", 2, 12.0, tmp_path / "long").log
    replay_to(short, tmp_path / "warm")  # compiled kernels and caches out of the figures
    streamed = [
        _peak_bytes(replay_to, log, tmp_path / f"s{i}") for i, log in enumerate((short, long))
    ]
    kept = [_peak_bytes(replay_log, log) for log in (short, long)]
    # the kept replay holds every input and output (≈ 0.3 MB per s of this log); the
    # streamed one varies by its writer's chunk buffer only
    assert kept[1] - kept[0] > 2_500_000
    assert streamed[1] - streamed[0] < 1_000_000


def test_a_foreign_type_on_a_remapped_topic_is_neither_replayed_nor_copied(
    tmp_path: Path,
) -> None:
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    string = store.types["std_msgs/msg/String"]
    path = tmp_path / "their_bag"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/their/imu", "std_msgs/msg/String", typestore=store)
        for k in range(3):
            data = store.serialize_cdr(string(data=f"sample {k}"), "std_msgs/msg/String")
            writer.write(conn, 10_000_000 * (k + 1), data)
    config = scenario_system_config(load_scenario("guide_dog"))
    summary = replay_to(path, tmp_path / "out", config, {"/their/imu": "/lead/imu"})
    assert summary.inputs == 0
    assert summary.ticks == 1  # up to the first tick: no input to wait for
    topics = {s.topic for s in LogReader(summary.bag).info().topics}
    assert "/lead/imu" not in topics
    assert "/replay/wheel_cmd" in topics
