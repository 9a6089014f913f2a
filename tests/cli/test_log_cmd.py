"""``ilead log info``: topics, rates, gaps, the stored run, and a log cut short."""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np
import typer
from typer.testing import CliRunner

from intelligent_lead.io.bag import LogWriter
from intelligent_lead.messages import DriveMode, EncoderReading, ImuSample
from intelligent_lead.runtime.replay import RunMetadata, write_run_metadata
from intelligent_lead.runtime.system import SystemConfig


def _write(path: Path, *, metadata: bool) -> None:
    with LogWriter(path, flush_interval=0.5) as writer:
        if metadata:
            config = SystemConfig(mode=DriveMode.MOBILE_JOYSTICK)
            write_run_metadata(writer, RunMetadata(config=config, source="live"))
        for i in range(1000):  # 4 s: encoders at 250 Hz, IMU at 100 Hz with a 0.5 s gap
            t = i * 0.004
            writer.write(EncoderReading(t=t, counts=np.full(8, i % 4096)), log_time=t + 0.01)
            if i % 10 == 0 and not (1.0 <= t < 1.5):
                writer.write(
                    ImuSample(t=t, angular_velocity=np.zeros(3), specific_force=np.ones(3)),
                    log_time=t + 0.01,
                )


def test_info_lists_topics_rates_and_gaps(app: typer.Typer, tmp_path: Path) -> None:
    _write(tmp_path / "log", metadata=True)
    res = CliRunner().invoke(app, ["log", "info", str(tmp_path / "log")])
    assert res.exit_code == 0, res.output
    lines = {line.split()[0]: line.split() for line in res.output.splitlines() if line}
    enc = lines["/lead/joint_states"]
    assert enc[1:4] == ["sensor_msgs/msg/JointState", "1000", "250.00"]
    assert enc[4] == "0.004"  # gap between stamps, not bag times
    imu = lines["/lead/imu"]
    assert imu[1:3] == ["sensor_msgs/msg/Imu", "87"]  # 100 minus 13 in [1.0, 1.5)
    assert imu[4] == "0.560"  # the largest gap: 0.96 s → 1.52 s
    assert "duration:  3.996 s" in res.output
    assert "run:       live, mode mobile_joystick, control 20 Hz" in res.output
    assert "complete:  yes" in res.output


def test_info_says_where_a_log_was_cut(app: typer.Typer, tmp_path: Path) -> None:
    _write(tmp_path / "log", metadata=False)
    cut = tmp_path / "cut"
    shutil.copytree(tmp_path / "log", cut)
    (cut / "metadata.yaml").unlink()
    mcap = next(cut.glob("*.mcap"))
    os.truncate(mcap, mcap.stat().st_size // 2)
    res = CliRunner().invoke(app, ["log", "info", str(cut)])
    assert res.exit_code == 0, res.output
    assert "CUT SHORT: cut inside a record" in res.output
    assert "readable up to t =" in res.output
    assert "no stored configuration" in res.output


def test_missing_or_invalid_log_exits_2(app: typer.Typer, tmp_path: Path) -> None:
    res = CliRunner().invoke(app, ["log", "info", str(tmp_path / "missing")])
    assert res.exit_code == 2
    assert "no log at" in res.output
    (tmp_path / "x.mcap").write_bytes(b"\x00" * 64)
    res = CliRunner().invoke(app, ["log", "info", str(tmp_path / "x.mcap")])
    assert res.exit_code == 2
    assert "bad magic" in res.output
    empty = tmp_path / "empty"
    empty.mkdir()
    res = CliRunner().invoke(app, ["log", "info", str(empty)])
    assert res.exit_code == 2
    assert "no .mcap file" in res.output
