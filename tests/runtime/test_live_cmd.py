"""``ilead live``: refuses bad set-ups with exit 2; runs, records and replays on emulators."""

from __future__ import annotations

import re
from collections.abc import Iterator
from pathlib import Path

import pytest
import typer
from typer.testing import CliRunner


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--device", "hokuyo"], "NAME=PORT"),
        (["--device", "lidar=/dev/x"], "unknown device 'lidar'"),
        (["--device", "servo=/a", "--device", "servo=/b", "--mode", "x"], "given twice"),
        (["--device", "servo=/dev/null"], "give --mode"),
        (["--device", "servo=/dev/null", "--mode", "flying"], "unknown mode 'flying'"),
        (["--mode", "guide_dog"], "waypoint"),
        (
            ["--device", "hokuyo=/x", "--scenario", "obstacle_avoidance"],
            "cannot run live without: the wheel servo",
        ),
        (
            ["--device", "servo=/x", "--device", "hokuyo=/y", "--scenario", "guide_dog"],
            "encoders (--device lead=PORT)",
        ),
        (
            ["--device", "servo=/nonexistent/port", "--mode", "mobile_joystick"],
            "cannot run live without",
        ),
        (
            ["--device", "servo=/x", "--scenario", "no_such_place", "--mode", "autonomous"],
            "no_such",
        ),
    ],
)
def test_bad_set_up_exits_2_before_anything_moves(
    app: typer.Typer, args: list[str], message: str
) -> None:
    res = CliRunner().invoke(app, ["live", *args])
    assert res.exit_code == 2, res.output
    assert message in res.output


def test_unopenable_port_exits_2(app: typer.Typer) -> None:
    pytest.importorskip("serial")
    res = CliRunner().invoke(
        app,
        [
            "live",
            "--scenario",
            "obstacle_avoidance",
            "--device",
            "servo=/nonexistent/ttyX",
            "--device",
            "hokuyo=/nonexistent/ttyY",
            "--device",
            "stargazer=/nonexistent/ttyZ",
        ],
    )
    assert res.exit_code == 2, res.output
    assert "cannot open serial port" in res.output


@pytest.fixture
def emulators() -> Iterator[dict[str, object]]:
    pytest.importorskip("serial")
    from tests.io.emulators.hokuyo import HokuyoEmulator
    from tests.io.emulators.servo import ServoEmulator
    from tests.io.emulators.stargazer import StarGazerEmulator

    emus: dict[str, object] = {
        "hokuyo": HokuyoEmulator().start(),
        "stargazer": StarGazerEmulator([(1, 90.0, 50.0, 20.0, 250.0)]).start(),
        "servo": ServoEmulator().start(),
    }
    try:
        yield emus
    finally:
        for emu in emus.values():
            emu.stop()  # type: ignore[attr-defined]


@pytest.mark.slow
def test_live_run_records_a_log_that_replays_exactly(
    app: typer.Typer, emulators: dict[str, object], tmp_path: Path
) -> None:
    from intelligent_lead.io.bag import LogReader
    from intelligent_lead.runtime.replay import read_run_metadata, replay_log

    devices = [f"--device={name}={emu.path}" for name, emu in emulators.items()]  # type: ignore[attr-defined]
    argv = ["live", *devices, "--scenario", "obstacle_avoidance", "--duration", "1.0"]
    res = CliRunner().invoke(app, [*argv, "--log", str(tmp_path / "run")])
    assert res.exit_code == 0, res.output
    ran = re.search(r"(\d+) control ticks", res.output)
    skipped = re.search(r"(\d+) skipped ticks", res.output)
    assert ran is not None, res.output
    assert skipped is not None, res.output
    # a tick the loop fell a whole tick behind on (the first plans the route) is skipped
    assert int(ran.group(1)) + int(skipped.group(1)) == 20
    log = tmp_path / "run" / "log"
    meta = read_run_metadata(LogReader(log))
    assert meta is not None
    assert meta.source == "live"
    assert meta.scenario == "obstacle_avoidance"
    result = replay_log(log)
    assert len(result.steps) == int(ran.group(1))
    assert result.max_difference == 0.0
    assert emulators["servo"].trips == 0  # type: ignore[attr-defined]
    again = CliRunner().invoke(app, [*argv, "--log", str(tmp_path / "run")])
    assert again.exit_code == 2
    assert "exists already" in again.output
