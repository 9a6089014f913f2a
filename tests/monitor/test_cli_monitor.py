"""``ilead monitor``: bad input and a missing extra exit 2 with a clear message."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest
from typer.testing import CliRunner

pytest.importorskip("starlette", reason="ilead monitor needs the [monitor] extra")

from intelligent_lead.cli import monitor_cmd
from intelligent_lead.cli.main import app

runner = CliRunner()


def test_without_the_extra_it_says_how_to_install(monkeypatch: pytest.MonkeyPatch) -> None:
    real = importlib.util.find_spec

    def find_spec(name: str, *args: object, **kwargs: object) -> object:
        return None if name == "uvicorn" else real(name)

    monkeypatch.setattr(monitor_cmd.importlib.util, "find_spec", find_spec)
    result = runner.invoke(app, ["monitor"])
    assert result.exit_code == 2
    assert "pip install 'intelligent-lead[monitor]'" in result.output
    assert "uvicorn" in result.output


def test_missing_replay_log(tmp_path: Path) -> None:
    result = runner.invoke(app, ["monitor", "--replay", str(tmp_path / "nope")])
    assert result.exit_code == 2
    assert "does not exist" in result.output


def test_unknown_scenario_and_bad_speed() -> None:
    result = runner.invoke(app, ["monitor", "--scenario", "no_such_room"])
    assert result.exit_code == 2
    assert "error:" in result.output
    result = runner.invoke(app, ["monitor", "--speed", "0"])
    assert result.exit_code == 2
    assert "--speed must be" in result.output
    result = runner.invoke(app, ["monitor", "--port", "70000"])
    assert result.exit_code == 2
    assert "--port" in result.output


def test_port_in_use_is_a_clear_error() -> None:
    from intelligent_lead.monitor.app import bind_socket

    sock = bind_socket("127.0.0.1", 0)
    try:
        port = sock.getsockname()[1]
        result = runner.invoke(
            app, ["monitor", "--scenario", "guide_dog", "--duration", "0.1", "--port", str(port)]
        )
    finally:
        sock.close()
    assert result.exit_code == 2
    assert "cannot listen on 127.0.0.1" in result.output
