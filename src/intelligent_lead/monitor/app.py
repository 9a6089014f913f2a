"""Running the monitor's server: in the foreground (``ilead monitor``) or in a thread (tests).

The listening socket is bound before uvicorn starts, so the real port is known (``port=0``
picks a free one) and printed together with what the server does: it only reads the
pipeline, and it says whether it is reachable from other machines.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Callable
from types import TracebackType
from typing import Self

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.monitor.server import create_app, is_loopback
from intelligent_lead.monitor.sources import MonitorSource

__all__ = ["ServerThread", "bind_socket", "serve", "startup_lines"]


def bind_socket(host: str, port: int) -> socket.socket:
    """A listening TCP socket on ``host:port`` (``port`` 0: a free port).

    Raises:
        ConfigurationError: the address cannot be bound (in use, unknown host).
    """
    try:
        family, kind, proto, _, address = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)[0]
        sock = socket.socket(family, kind, proto)
    except OSError as exc:
        raise ConfigurationError(f"cannot resolve {host!r}: {exc}") from exc
    try:
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(address)
        sock.listen(128)
    except OSError as exc:
        sock.close()
        raise ConfigurationError(f"cannot listen on {host}:{port}: {exc}") from exc
    return sock


def _url(host: str, port: int) -> str:
    shown = f"[{host}]" if ":" in host else host
    return f"http://{shown}:{port}/"


def startup_lines(
    source: MonitorSource, host: str, port: int, *, allow_control: bool = False
) -> list[str]:
    """What the server prints when it starts: the address, what remote users can do."""
    status = source.status()
    lines = [
        f"ilead monitor: {status.kind.value} {status.name} at {_url(host, port)}",
        "read-only: the monitor only reads the pipeline and never sends commands to the robot",
    ]
    if is_loopback(host):
        lines.append(f"bound to {host} (loopback): only this machine can open the page")
    elif allow_control:
        lines.append(
            f"WARNING: bound to {host}, not a loopback address, with --allow-control: anyone "
            "who can reach it can watch the run AND pause, resume, change the speed of and "
            "seek the playback (there is no authentication; nothing reaches the robot); "
            "use --host 127.0.0.1 to keep it local"
        )
    else:
        lines.append(
            f"WARNING: bound to {host}, not a loopback address: anyone who can reach it can "
            "watch the run (there is no authentication); playback control (pause, speed, "
            "seek) is disabled for everyone, give --allow-control to enable it; "
            "use --host 127.0.0.1 to keep it local"
        )
    lines.append("press Ctrl+C to stop")
    return lines


def _server(source: MonitorSource, host: str, allow_control: bool) -> object:
    import uvicorn

    app = create_app(source, host=host, allow_control=allow_control)
    config = uvicorn.Config(app, log_level="warning", lifespan="on")
    return uvicorn.Server(config)


def serve(
    source: MonitorSource,
    *,
    host: str,
    port: int,
    echo: Callable[[str], object] = print,
    allow_control: bool = False,
) -> None:
    """Serve the monitor in the foreground until interrupted."""
    sock = bind_socket(host, port)
    try:
        for line in startup_lines(source, host, sock.getsockname()[1], allow_control=allow_control):
            echo(line)
        server = _server(source, host, allow_control)
        server.run(sockets=[sock])  # type: ignore[attr-defined]
    finally:
        sock.close()


class ServerThread:
    """The monitor served from a background thread (tests, notebooks).

    Args:
        source: what to show.
        host: address to bind (loopback by default).
        port: 0 picks a free port.
        start_timeout: seconds to wait for the server to accept connections.
        allow_control: serve playback control although ``host`` is not loopback.

    Use as a context manager; leaving it shuts the server down (lifespan shutdown, which
    stops the source) and joins the thread.
    """

    def __init__(
        self,
        source: MonitorSource,
        host: str = "127.0.0.1",
        port: int = 0,
        start_timeout: float = 20.0,
        allow_control: bool = False,
    ) -> None:
        self._source = source
        self._host = host
        self._sock = bind_socket(host, port)
        self.port: int = self._sock.getsockname()[1]
        self._timeout = start_timeout
        self._server: object = _server(source, host, allow_control)
        self._thread = threading.Thread(target=self._run, name="ilead-monitor-server", daemon=True)
        self._error: BaseException | None = None

    @property
    def url(self) -> str:
        """The page's address."""
        return _url(self._host, self.port)

    def _run(self) -> None:
        try:
            self._server.run(sockets=[self._sock])  # type: ignore[attr-defined]
        except BaseException as exc:  # surfaced by __enter__ / __exit__
            self._error = exc

    def __enter__(self) -> Self:
        self._thread.start()
        deadline = time.monotonic() + self._timeout
        while not getattr(self._server, "started", False):
            if self._error is not None or not self._thread.is_alive():
                self._close()
                raise ConfigurationError(f"monitor server failed to start: {self._error}")
            if time.monotonic() > deadline:
                self._close()
                raise ConfigurationError("monitor server did not start in time")
            time.sleep(0.02)
        return self

    def _close(self) -> None:
        self._server.should_exit = True  # type: ignore[attr-defined]
        if self._thread.is_alive():
            self._thread.join(timeout=15.0)
        self._sock.close()

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._close()
