"""Live topics over the Foxglove WebSocket protocol, with the MCAP log's schemas.

:class:`FoxgloveBridge` serves a run's messages to Foxglove (``ws://HOST:PORT``, "Open
connection" → "Foxglove WebSocket") while it runs. Every message goes out on the topic
and with the ROS 2 type the log writer uses (``DEFAULT_TOPICS``, ``/vfh``), as CDR with
the ``ros2msg`` schema text of that type, so the panels and layouts made for a recorded
log show a live robot unchanged. It needs the ``foxglove-sdk`` package (the
``[monitor]`` extra); the import happens when a bridge is made.
"""

from __future__ import annotations

import threading
from typing import Any

from intelligent_lead.errors import ConfigurationError
from intelligent_lead.io.ros_convert import (
    DEFAULT_TOPICS,
    HistogramRecord,
    RosConverter,
    custom_typestore,
    seconds_to_ns,
)

__all__ = ["FoxgloveBridge", "foxglove_topics"]

_EXTRA: dict[type, tuple[str, str]] = {
    HistogramRecord: ("/vfh", "intelligent_lead_msgs/msg/VfhHistogram")
}


def foxglove_topics() -> dict[type, tuple[str, str]]:
    """Message class → (topic, ROS 2 type), the same as the log's."""
    return {**DEFAULT_TOPICS, **_EXTRA}


class FoxgloveBridge:
    """A Foxglove WebSocket server publishing the run's messages.

    Args:
        port: TCP port (0 picks a free one; :attr:`port` tells which).
        host: interface to listen on (``0.0.0.0`` for another computer on the network).
        name: server name shown in Foxglove.

    Raises:
        ConfigurationError: foxglove-sdk is not installed, or the server cannot start.
    """

    def __init__(self, port: int = 8765, host: str = "127.0.0.1", name: str = "ilead") -> None:
        try:
            import foxglove
        except ImportError:
            raise ConfigurationError(
                "the Foxglove live view needs foxglove-sdk "
                "(pip install 'intelligent-lead[monitor]')"
            ) from None
        self._fox = foxglove
        self._context = foxglove.Context()
        try:
            self._server: Any = foxglove.start_server(
                name=name, host=host, port=port, context=self._context
            )
        except Exception as exc:  # the SDK raises its own error types
            raise ConfigurationError(
                f"cannot start the Foxglove server on {host}:{port}: {exc}"
            ) from None
        self._store = custom_typestore()
        self._conv = RosConverter(self._store)
        self._topics = foxglove_topics()
        self._channels: dict[str, Any] = {}
        self._lock = threading.Lock()
        self.published = 0
        self.skipped = 0

    @property
    def port(self) -> int:
        """The port the server listens on."""
        return int(self._server.port)

    def _channel(self, topic: str, msgtype: str) -> Any:
        channel = self._channels.get(topic)
        if channel is None:
            text, _ = self._store.generate_msgdef(msgtype, ros_version=2)
            schema = self._fox.Schema(name=msgtype, encoding="ros2msg", data=text.encode())
            channel = self._fox.Channel(
                topic, schema=schema, message_encoding="cdr", context=self._context
            )
            self._channels[topic] = channel
        return channel

    def advertise(self, kinds: tuple[type, ...]) -> None:
        """Open the channels of these message classes before any message of them."""
        with self._lock:
            for kind in kinds:
                topic, msgtype = self._topics[kind]
                self._channel(topic, msgtype)

    def publish(self, msg: object) -> None:
        """Send one message (an input or an output of the system); unknown kinds are skipped."""
        entry = self._topics.get(type(msg))
        if entry is None:
            self.skipped += 1
            return
        topic, msgtype = entry
        data = self._store.serialize_cdr(self._conv.to_ros(msg), msgtype)
        t = float(msg.t)  # type: ignore[attr-defined]  # every loggable message has t
        with self._lock:
            self._channel(topic, msgtype).log(bytes(data), log_time=seconds_to_ns(t))
            self.published += 1

    def close(self) -> None:
        """Stop the server (idempotent)."""
        server, self._server = self._server, None
        if server is not None:
            server.stop()
