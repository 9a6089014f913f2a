"""The monitor's HTTP API under hostile requests: every one is a 4xx, never a 500."""

from __future__ import annotations

import pytest

pytest.importorskip("starlette", reason="the monitor extra is not installed")
pytest.importorskip("plotly", reason="the monitor extra is not installed")
pytest.importorskip("httpx", reason="starlette's TestClient needs httpx")

import warnings

with warnings.catch_warnings():
    # starlette ≥ 1.x prefers httpx2; the dev extra's httpx still works, with a notice
    warnings.filterwarnings("ignore", message="Using `httpx` with `starlette.testclient`")
    from starlette.testclient import TestClient

from intelligent_lead.monitor.server import create_app
from intelligent_lead.monitor.sources import LiveConfig, LiveSource

JSON = {"content-type": "application/json"}
BODIES = [
    b"[" * 100_000,
    b'{"action": "seek", "value": ' + b"9" * 400 + b"}",
    b'{"action": "seek", "value": 1e999}',
    b'{"action": "speed", "value": NaN}',
    b'{"action": "speed", "value": true}',
    b'{"action": "speed", "value": [1]}',
    b'{"action": "speed", "value": {"a": 1}}',
    b'{"action": 3}',
    b'{"action": "rewind"}',
    b"[]",
    b"null",
    b'"pause"',
    b"",
    b"\xff\xfe\x00",
    b'{"action": "pause"' + b" " * 5000 + b"}",
    b'{"a":' * 20 + b"1" + b"}" * 20,
]


@pytest.fixture(scope="module")
def client() -> TestClient:
    source = LiveSource(LiveConfig("guide_dog", seed=1, duration=0.2, speed=100.0))
    return TestClient(create_app(source), base_url="http://127.0.0.1:8765")


@pytest.mark.parametrize("body", BODIES, ids=range(len(BODIES)))
def test_bad_control_bodies_are_4xx(client: TestClient, body: bytes) -> None:
    response = client.post("/api/control", content=body, headers=JSON)
    assert 400 <= response.status_code < 500, (body[:40], response.status_code)
    assert "error" in response.json()


@pytest.mark.parametrize(
    "headers",
    [
        {"content-type": "text/plain"},
        {"content-type": "application/x-www-form-urlencoded"},
        {"content-type": "multipart/form-data; boundary=x"},
        {},
    ],
)
def test_control_needs_json_content_type(client: TestClient, headers: dict[str, str]) -> None:
    response = client.post("/api/control", content=b'{"action": "pause"}', headers=headers)
    assert response.status_code == 415


@pytest.mark.parametrize("host", ["evil.example", "attacker.test:8765", "10.0.0.5", ""])
@pytest.mark.parametrize("path", ["/api/state", "/api/info", "/"])
def test_foreign_host_header_is_refused(client: TestClient, host: str, path: str) -> None:
    """A DNS-rebinding page reaches the server under its own name: refused."""
    assert client.get(path, headers={"host": host}).status_code == 403


@pytest.mark.parametrize("origin", ["http://evil.example", "null", "http://127.0.0.1.evil:80"])
def test_cross_origin_control_is_refused(client: TestClient, origin: str) -> None:
    response = client.post(
        "/api/control", json={"action": "pause"}, headers={"origin": origin, **JSON}
    )
    assert response.status_code == 403


def test_non_loopback_control_needs_allow_control() -> None:
    source = LiveSource(LiveConfig("guide_dog", seed=1, duration=0.2, speed=100.0))
    closed = TestClient(create_app(source, host="0.0.0.0"), base_url="http://192.0.2.7:8765")
    assert closed.post("/api/control", json={"action": "pause"}).status_code == 403
    assert closed.get("/api/info").json()["control"] is False
    opened = TestClient(
        create_app(source, host="0.0.0.0", allow_control=True), base_url="http://192.0.2.7:8765"
    )
    assert opened.get("/api/info").json()["control"] is True
