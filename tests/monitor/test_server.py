"""The JSON API with starlette's TestClient: the values served are the pipeline's."""

from __future__ import annotations

import math
import time
import warnings

import pytest

pytest.importorskip("starlette", reason="the monitor's server needs the [monitor] extra")
pytest.importorskip("httpx", reason="starlette's TestClient needs httpx (dev extra)")

with warnings.catch_warnings():
    # starlette ≥ 1.x prefers httpx2 for its TestClient; the dev extra installs httpx, which
    # it still supports with this deprecation notice
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from starlette.testclient import TestClient

from intelligent_lead.monitor.app import startup_lines
from intelligent_lead.monitor.frames import SCALAR_NAMES
from intelligent_lead.monitor.server import create_app, is_loopback, plotly_js_path
from intelligent_lead.monitor.sources import (
    Action,
    LiveConfig,
    LiveSource,
    ReplayConfig,
    ReplaySource,
)
from tests.monitor.conftest import RecordedRun


class FakeClock:
    def __init__(self) -> None:
        self.now = 10.0

    def __call__(self) -> float:
        return self.now


@pytest.fixture(scope="module")
def replay_source(recorded_run: RecordedRun) -> ReplaySource:
    return ReplaySource(ReplayConfig(path=recorded_run.log), FakeClock())


@pytest.fixture
def replay_client(replay_source: ReplaySource) -> TestClient:
    # the fake clock never moves: seek to the start, playing at 1× (a fresh replay)
    replay_source.control(Action.SPEED, 1.0)
    replay_source.control(Action.SEEK, replay_source.status().t_min)
    replay_source.control(Action.PLAY)
    return TestClient(create_app(replay_source), base_url="http://127.0.0.1:8765")


def _close(a: float | None, b: float) -> bool:
    if a is None:
        return math.isnan(b)
    return abs(a - b) <= 1e-6  # JSON values are rounded to 6 decimals


def test_state_at_t_matches_the_recorded_step(
    replay_client: TestClient, recorded_run: RecordedRun
) -> None:
    for step in recorded_run.steps[5::9]:
        body = replay_client.get("/api/state", params={"t": step.t}).json()
        frame = body["frame"]
        assert frame["t"] == step.t
        lead = step.lead
        assert lead is not None
        values = frame["values"]
        assert _close(values["user_distance"], lead.user_distance)
        assert _close(values["speed_command"], lead.speed_command)
        assert _close(values["turn_command"], lead.turn_command)
        assert _close(values["theta_v"], lead.theta_v)
        assert _close(values["theta_h"], lead.theta_h)
        assert values["gate"] == (1.0 if lead.gate_open else 0.0)
        assert frame["lead"]["state"] == lead.state.value
        assert frame["lead"]["reason"] == lead.reason.value
        assert _close(values["linear_velocity"], step.control.velocity.linear)
        assert len(frame["link_lead"]) == 10
        assert body["track"]


def test_state_without_t_is_the_cursor(replay_client: TestClient) -> None:
    body = replay_client.get("/api/state").json()
    status = body["status"]
    assert status["kind"] == "replay"
    assert status["can_seek"]
    assert body["frame"]["t"] == pytest.approx(status["t_min"])


def test_series_window(replay_client: TestClient, recorded_run: RecordedRun) -> None:
    replay_client.post("/api/control", json={"action": "seek", "value": 2.0})
    body = replay_client.get(
        "/api/series", params={"names": "user_distance,gate,safety_stop", "since": 1.0}
    ).json()
    steps = [s for s in recorded_run.steps if 1.0 + 1e-9 < s.t <= 2.0 + 1e-9]
    assert body["t"] == [s.t for s in steps]  # never beyond the cursor at 2.0 s
    for d, s in zip(body["user_distance"], steps, strict=True):
        assert s.lead is not None
        assert _close(d, s.lead.user_distance)
    assert set(body) == {"t", "user_distance", "gate", "safety_stop"}


def test_control_endpoint(replay_client: TestClient) -> None:
    st = replay_client.post("/api/control", json={"action": "pause"}).json()
    assert st["playing"] is False
    st = replay_client.post("/api/control", json={"action": "speed", "value": 4}).json()
    assert st["speed"] == 4.0
    st = replay_client.post("/api/control", json={"action": "seek", "value": 1.5}).json()
    assert st["t"] == pytest.approx(1.5)
    assert replay_client.get("/api/state").json()["frame"]["t"] == pytest.approx(1.5)
    bad = replay_client.post("/api/control", json={"action": "rewind"})
    assert bad.status_code == 400
    assert "action must be one of" in bad.json()["error"]
    bad = replay_client.post("/api/control", json={"action": "speed", "value": "fast"})
    assert bad.status_code == 400
    bad = replay_client.post(
        "/api/control", content=b"not json", headers={"content-type": "application/json"}
    )
    assert bad.status_code == 400
    assert replay_client.post("/api/control", content=b"not json").status_code == 415
    assert replay_client.get("/api/control").status_code == 405


def test_bad_queries(replay_client: TestClient) -> None:
    r = replay_client.get("/api/series", params={"names": "user_distance,wheel_torque"})
    assert r.status_code == 400
    assert "unknown: wheel_torque" in r.json()["error"]
    assert replay_client.get("/api/series").status_code == 400
    r = replay_client.get("/api/state", params={"t": "soon"})
    assert r.status_code == 400
    assert "t must be a number" in r.json()["error"]
    assert replay_client.get("/api/state", params={"t": "nan"}).status_code == 400


def test_info_and_static_files(replay_client: TestClient) -> None:
    info = replay_client.get("/api/info").json()
    assert info["read_only"] is True
    assert info["series"] == list(SCALAR_NAMES)
    assert info["scene"]["walls"]
    assert info["scene"]["cylinders"]
    page = replay_client.get("/")
    assert page.status_code == 200
    assert "text/html" in page.headers["content-type"]
    html = page.text
    assert 'src="/static/plotly.min.js"' in html
    assert "http://" not in html
    assert "https://" not in html
    assert '"user_distance", "O_D"' in html  # the row behind #value-user_distance
    js = replay_client.get("/static/plotly.min.js")
    assert js.status_code == 200
    assert "javascript" in js.headers["content-type"]
    assert len(js.content) == plotly_js_path().stat().st_size


def test_live_api_with_lifespan() -> None:
    source = LiveSource(LiveConfig("guide_dog", seed=1, duration=0.3, speed=100.0))
    with TestClient(
        create_app(source), base_url="http://localhost"
    ) as client:  # lifespan starts and stops the producer
        deadline = time.monotonic() + 20.0  # generous for a loaded CI machine
        while time.monotonic() < deadline:
            if client.get("/api/state").json()["status"]["finished"]:
                break
            time.sleep(0.02)
        body = client.get("/api/state").json()
        assert body["status"]["kind"] == "live"
        assert body["status"]["finished"]
        assert body["frame"]["t"] == pytest.approx(0.3)
        r = client.post("/api/control", json={"action": "seek", "value": 0.1})
        assert r.status_code == 409
        assert "replays only" in r.json()["error"]
        assert client.post("/api/control", json={"action": "pause"}).json()["playing"] is False
    assert source.error is None


@pytest.mark.parametrize(
    ("host", "loopback"),
    [
        ("127.0.0.1", True),
        ("127.3.2.1", True),
        ("::1", True),
        ("localhost", True),
        ("0.0.0.0", False),
        ("192.168.1.20", False),
        ("example.org", False),
    ],
)
def test_is_loopback(host: str, loopback: bool) -> None:
    assert is_loopback(host) is loopback


def test_startup_lines_say_read_only_and_warn_off_loopback(replay_source: ReplaySource) -> None:
    source = replay_source
    local = "\n".join(startup_lines(source, "127.0.0.1", 8765))
    assert "http://127.0.0.1:8765/" in local
    assert "read-only" in local
    assert "loopback" in local
    assert "WARNING" not in local
    wide = "\n".join(startup_lines(source, "0.0.0.0", 8765))
    assert "WARNING: bound to 0.0.0.0, not a loopback address" in wide
