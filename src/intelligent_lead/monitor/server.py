"""The monitor's web server (starlette): one page and a read-only JSON API.

Endpoints (all JSON except ``/``):

* ``GET /`` — the page (``monitor/static/index.html``);
* ``GET /static/plotly.min.js`` — plotly.js from the installed ``plotly`` package, so the
  page works offline (no CDN);
* ``GET /api/info`` — the room map, the playback status, the series names;
* ``GET /api/state?t=`` — the frame at or before ``t`` (s), or at the current time
  without ``t``, with the robot's track so far;
* ``GET /api/series?names=a,b&since=&until=`` — scrolling-plot data: ``t`` and one list
  per name (``null`` where unknown), frames with ``since < t <= until``;
* ``POST /api/control`` — ``{"action": "play"|"pause"|"speed"|"seek", "value": x}``.

The server only reads what the pipeline produced; nothing it receives reaches the robot.

Protection against other web pages and other machines (every refusal is a 4xx with a JSON
``{"error": …}``):

* every request's ``Host`` header must name the bound address (a loopback name when bound
  to loopback), so a DNS-rebinding page cannot read the API (403);
* ``POST /api/control`` needs ``Content-Type: application/json`` (415), which a page of
  another origin cannot send without a CORS preflight that this server never grants; an
  ``Origin`` header, when present, must be this server's own (403);
* control bodies are at most :data:`MAX_BODY_BYTES` bytes (413) and
  :data:`MAX_JSON_DEPTH` levels deep (400); values must be finite numbers (400);
* bound to a non-loopback address, control is refused (403) unless the server was created
  with ``allow_control=True`` (``ilead monitor --allow-control``).
"""

from __future__ import annotations

import contextlib
import ipaddress
import json
import math
from collections.abc import AsyncIterator
from dataclasses import asdict
from importlib import resources
from pathlib import Path
from typing import Any

from starlette.applications import Starlette
from starlette.middleware import Middleware
from starlette.middleware.base import BaseHTTPMiddleware
from starlette.requests import Request
from starlette.responses import FileResponse, HTMLResponse, JSONResponse, Response
from starlette.routing import Route

from intelligent_lead import __version__
from intelligent_lead.errors import ConfigurationError, InvalidInputError
from intelligent_lead.monitor.frames import SCALAR_NAMES, frame_scalars, frame_to_json
from intelligent_lead.monitor.scene import scene_to_json
from intelligent_lead.monitor.sources import Action, MonitorSource, PlaybackStatus

__all__ = [
    "MAX_BODY_BYTES",
    "MAX_JSON_DEPTH",
    "TRACK_RATE_HZ",
    "control_allowed",
    "create_app",
    "is_loopback",
    "plotly_js_path",
    "status_to_json",
]

MAX_BODY_BYTES = 4096
"""Largest control request body (a control message is about 40 bytes)."""
MAX_JSON_DEPTH = 8
"""Deepest nesting of a control body (the message itself is one level)."""
_LOOPBACK_NAMES = ("localhost", "127.0.0.1", "::1")

TRACK_RATE_HZ = 4.0
"""Poses per second of the track drawn on the map."""


def plotly_js_path() -> Path:
    """The ``plotly.min.js`` bundled with the installed ``plotly`` package.

    Raises:
        ConfigurationError: plotly is not installed or ships no bundled file.
    """
    try:
        import plotly
    except ImportError as exc:
        raise ConfigurationError(
            "the monitor needs plotly: pip install 'intelligent-lead[monitor]'"
        ) from exc
    path = Path(plotly.__file__).parent / "package_data" / "plotly.min.js"
    if not path.is_file():
        raise ConfigurationError(f"plotly {plotly.__version__} ships no {path}")
    return path


def is_loopback(host: str) -> bool:
    """True when ``host`` names only this machine (127.0.0.0/8, ::1, localhost)."""
    if host.strip().lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _is_wildcard(host: str) -> bool:
    try:
        return ipaddress.ip_address(host.strip("[]")).is_unspecified
    except ValueError:
        return False


def control_allowed(host: str, allow_control: bool) -> bool:
    """Whether ``POST /api/control`` is served: always on loopback, else only if allowed."""
    return is_loopback(host) or allow_control


def _host_name(header: str) -> str:
    """The host of a ``Host`` header or an origin's authority, without port and brackets."""
    header = header.strip().lower()
    if header.startswith("["):
        return header[1 : header.find("]")] if "]" in header else header
    return header.rsplit(":", 1)[0] if header.count(":") == 1 else header


def _host_ok(bound: str, header: str) -> bool:
    name = _host_name(header)
    if not name:
        return False
    if is_loopback(bound):
        return is_loopback(name)
    if _is_wildcard(bound):
        return True  # every address of the machine is served; control stays opt-in
    return name == _host_name(bound) or is_loopback(name)


def _json_depth(raw: bytes) -> int:
    """Deepest bracket nesting of a JSON text (strings skipped), without parsing it."""
    depth = deepest = 0
    in_string = escaped = False
    for byte in raw:
        if in_string:
            if escaped:
                escaped = False
            elif byte == 0x5C:  # backslash
                escaped = True
            elif byte == 0x22:
                in_string = False
        elif byte == 0x22:
            in_string = True
        elif byte in (0x5B, 0x7B):
            depth += 1
            deepest = max(deepest, depth)
        elif byte in (0x5D, 0x7D):
            depth -= 1
    return deepest


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def status_to_json(status: PlaybackStatus) -> dict[str, Any]:
    """JSON form of a playback status (NaN → null)."""
    out: dict[str, Any] = asdict(status)
    out["kind"] = status.kind.value
    for key in ("t", "t_min", "t_max", "speed"):
        out[key] = _num(out[key])
    return out


def _page() -> str:
    return (resources.files("intelligent_lead.monitor") / "static" / "index.html").read_text(
        encoding="utf-8"
    )


def _float_param(request: Request, name: str) -> float | None:
    raw = request.query_params.get(name)
    if raw is None or raw == "":
        return None
    try:
        value = float(raw)
    except ValueError:
        raise InvalidInputError(f"{name} must be a number, got {raw!r}") from None
    if not math.isfinite(value):
        raise InvalidInputError(f"{name} must be finite, got {raw!r}")
    return value


def _error(exc: Exception, status: int = 400) -> JSONResponse:
    return JSONResponse({"error": str(exc)}, status_code=status)


def create_app(
    source: MonitorSource, *, host: str = "127.0.0.1", allow_control: bool = False
) -> Starlette:
    """The monitor's ASGI application over ``source`` (started and stopped with the app).

    Args:
        source: what to show.
        host: the address the server is bound to (checked against ``Host`` headers).
        allow_control: serve ``POST /api/control`` although ``host`` is not loopback.
    """
    plotly_js = plotly_js_path()
    page = _page()
    controllable = control_allowed(host, allow_control)

    async def index(request: Request) -> Response:
        return HTMLResponse(page)

    async def plotly_file(request: Request) -> Response:
        return FileResponse(plotly_js, media_type="text/javascript")

    async def info(request: Request) -> Response:
        return JSONResponse(
            {
                "version": __version__,
                "scene": scene_to_json(source.scene),
                "status": status_to_json(source.status()),
                "series": list(SCALAR_NAMES),
                "read_only": True,
                "control": controllable,
            }
        )

    async def state(request: Request) -> Response:
        try:
            t = _float_param(request, "t")
        except InvalidInputError as exc:
            return _error(exc)
        frame = source.current() if t is None else source.at(t)
        status = status_to_json(source.status())
        if frame is None:
            return JSONResponse({"status": status, "frame": None, "track": []})
        history = source.window(-math.inf, frame.t)
        step = max(1, round(1.0 / (TRACK_RATE_HZ * _period(history))))
        track = [
            [round(f.robot.x, 3), round(f.robot.y, 3)]
            for f in [*history[::step], frame]
            if f.robot is not None
        ]
        return JSONResponse({"status": status, "frame": frame_to_json(frame), "track": track})

    async def series(request: Request) -> Response:
        names = [n for n in request.query_params.get("names", "").split(",") if n]
        unknown = [n for n in names if n not in SCALAR_NAMES]
        if not names or unknown:
            return _error(
                InvalidInputError(
                    f"names must be a comma-separated list of {', '.join(SCALAR_NAMES)}"
                    + (f"; unknown: {', '.join(unknown)}" if unknown else "")
                )
            )
        try:
            since = _float_param(request, "since")
            until = _float_param(request, "until")
        except InvalidInputError as exc:
            return _error(exc)
        frames = source.window(
            -math.inf if since is None else since, math.inf if until is None else until
        )
        out: dict[str, list[float | None]] = {"t": [f.t for f in frames]}
        rows = [frame_scalars(f) for f in frames]
        for name in names:
            out[name] = [_num(r[name]) for r in rows]
        return JSONResponse(out)

    async def control(request: Request) -> Response:
        if not controllable:
            return _error(
                InvalidInputError(
                    f"control is disabled: the monitor is bound to {host}, not loopback "
                    "(start it with --allow-control to let remote users control playback)"
                ),
                403,
            )
        origin = request.headers.get("origin")
        if origin is not None and _host_name(origin.split("://", 1)[-1]) != _host_name(
            request.headers.get("host", "")
        ):
            return _error(InvalidInputError(f"cross-origin control refused ({origin})"), 403)
        media = request.headers.get("content-type", "").split(";")[0].strip().lower()
        if media != "application/json":
            return _error(InvalidInputError("Content-Type must be application/json"), 415)
        declared = request.headers.get("content-length", "")
        if declared.isdigit() and int(declared) > MAX_BODY_BYTES:
            return _error(InvalidInputError(f"body over {MAX_BODY_BYTES} bytes"), 413)
        raw = b""
        async for part in request.stream():
            raw += part
            if len(raw) > MAX_BODY_BYTES:
                return _error(InvalidInputError(f"body over {MAX_BODY_BYTES} bytes"), 413)
        if _json_depth(raw) > MAX_JSON_DEPTH:
            return _error(InvalidInputError(f"body nested over {MAX_JSON_DEPTH} levels"))
        try:
            body = json.loads(raw)
        except (ValueError, RecursionError):
            return _error(InvalidInputError("the body must be JSON"))
        if not isinstance(body, dict):
            return _error(InvalidInputError("the body must be a JSON object"))
        try:
            action = Action(str(body.get("action", "")))
        except ValueError:
            return _error(
                InvalidInputError(f"action must be one of {', '.join(a.value for a in Action)}")
            )
        value = body.get("value")
        if value is not None and (isinstance(value, bool) or not isinstance(value, int | float)):
            return _error(InvalidInputError("value must be a number"))
        try:
            number = None if value is None else float(value)
        except OverflowError:
            number = math.inf
        if number is not None and not math.isfinite(number):
            return _error(InvalidInputError("value must be a finite number"))
        try:
            status = source.control(action, number)
        except InvalidInputError as exc:
            return _error(exc, 409 if action is Action.SEEK else 400)
        return JSONResponse(status_to_json(status))

    @contextlib.asynccontextmanager
    async def lifespan(app: Starlette) -> AsyncIterator[None]:
        source.start()
        try:
            yield
        finally:
            source.stop()

    async def check_host(request: Request, call_next: Any) -> Response:
        if not _host_ok(host, request.headers.get("host", "")):
            return _error(
                InvalidInputError(
                    f"Host {request.headers.get('host', '')!r} is not this server's address"
                ),
                403,
            )
        response: Response = await call_next(request)
        return response

    return Starlette(
        middleware=[Middleware(BaseHTTPMiddleware, dispatch=check_host)],
        routes=[
            Route("/", index),
            Route("/static/plotly.min.js", plotly_file),
            Route("/api/info", info),
            Route("/api/state", state),
            Route("/api/series", series),
            Route("/api/control", control, methods=["POST"]),
        ],
        lifespan=lifespan,
    )


def _period(frames: list[Any]) -> float:
    if len(frames) < 2:
        return 1.0
    span = frames[-1].t - frames[0].t
    return span / (len(frames) - 1) if span > 0 else 1.0
