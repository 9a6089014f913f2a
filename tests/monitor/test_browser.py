"""The page in a real headless Chromium (Debian's package) driven by Playwright.

The server runs on a free loopback port in a thread; the replay is paused at a chosen
time; the values the page shows must be the server's at the time the page says it shows.
A screenshot is saved in ``tmp_path`` (and to ``docs/images/monitor.png`` with
``ILEAD_UPDATE_SCREENSHOT=1``).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import urllib.request
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

pytest.importorskip("starlette", reason="the monitor's server needs the [monitor] extra")
pytest.importorskip("uvicorn", reason="the monitor's server needs the [monitor] extra")

from intelligent_lead.monitor.app import ServerThread
from intelligent_lead.monitor.sources import ReplayConfig, ReplaySource
from tests.monitor.conftest import RecordedRun

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
]
SHOWN_AT = 3.0
"""Log time (s) the replay is paused at for the checks and the screenshot."""

pytestmark = [
    pytest.mark.browser,
    pytest.mark.slow,
    pytest.mark.skipif(
        not CHROMIUM.exists(),
        reason="needs Debian's Chromium at /usr/bin/chromium (apt-get install chromium)",
    ),
]


def _get(url: str) -> Any:
    with urllib.request.urlopen(url, timeout=10) as r:
        return json.loads(r.read())


def _post(url: str, body: dict[str, object]) -> Any:
    req = urllib.request.Request(
        url, json.dumps(body).encode(), {"Content-Type": "application/json"}, method="POST"
    )
    with urllib.request.urlopen(req, timeout=10) as r:
        return json.loads(r.read())


@pytest.fixture
def server(recorded_run: RecordedRun) -> Iterator[ServerThread]:
    source = ReplaySource(ReplayConfig(path=recorded_run.log))
    with ServerThread(source) as srv:
        yield srv


def _fmt(value: float | None, digits: int, scale: float = 1.0) -> str:
    if value is None or not math.isfinite(value):
        return "–"
    return f"{value * scale:.{digits}f}"


def test_page_shows_the_pipeline_values(server: ServerThread, tmp_path: Path) -> None:
    from playwright.sync_api import sync_playwright

    base = server.url
    _post(base + "api/control", {"action": "seek", "value": SHOWN_AT})
    _post(base + "api/control", {"action": "pause"})
    errors: list[str] = []
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = browser.new_page(viewport={"width": 1600, "height": 1000})
            page.on("pageerror", lambda e: errors.append(str(e)))
            page.on("console", lambda m: errors.append(m.text) if m.type == "error" else None)
            page.goto(base)
            page.wait_for_selector("body[data-ready='1']", timeout=30_000)
            page.wait_for_function("document.body.dataset.frameT !== ''", timeout=10_000)
            shown_t = float(page.get_attribute("body", "data-frame-t") or "nan")
            assert shown_t == pytest.approx(SHOWN_AT, abs=1e-9)
            frame = _get(f"{base}api/state?t={shown_t!r}")["frame"]
            v = frame["values"]
            text = page.inner_text
            assert text("#value-user_distance") == _fmt(v["user_distance"], 3)
            assert text("[data-testid=value-speed_command]") == _fmt(v["speed_command"], 3)
            assert text("#value-turn_command") == _fmt(v["turn_command"], 3)
            assert text("#value-theta_v") == _fmt(v["theta_v"], 1, 180 / math.pi)
            assert text("#value-theta_h") == _fmt(v["theta_h"], 1, 180 / math.pi)
            assert text("#value-robot_x") == _fmt(v["robot_x"], 3)
            lead = frame["lead"]
            gate = "open" if lead["gate_open"] else lead["reason"]
            assert text("#value-gate") == gate
            assert text("#value-state") == lead["state"]
            assert text("#clock") == f"t = {SHOWN_AT:.2f} s"
            assert text("#kind") == "REPLAY"
            # the plots were drawn: plotly adds its SVG / WebGL layers
            page.wait_for_selector("#plot-series .main-svg", timeout=10_000)
            for plot in ("#plot-3d", "#plot-map", "#plot-vfh"):
                assert page.query_selector(f"{plot} .main-svg") is not None, plot
            shot = tmp_path / "monitor.png"
            page.screenshot(path=str(shot))
            assert shot.stat().st_size > 50_000
            # the play button drives the server's playback
            page.click("#btn-play")
            page.wait_for_function(
                "document.getElementById('btn-play').textContent === 'Pause'", timeout=10_000
            )
            assert _get(base + "api/state")["status"]["playing"] is True
        finally:
            browser.close()
    assert not errors, errors
    if os.environ.get("ILEAD_UPDATE_SCREENSHOT") == "1":
        target = Path(__file__).resolve().parents[2] / "docs" / "images" / "monitor.png"
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(shot, target)
