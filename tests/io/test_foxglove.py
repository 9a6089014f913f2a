"""Foxglove live view: a WebSocket client sees the log's channels and decodes messages.

The client side is written from the Foxglove WebSocket protocol specification (the
SDK's subprotocol ``foxglove.sdk.v1``: JSON ``serverInfo``/``advertise``/``subscribe``,
binary message data = opcode 0x01, subscription id u32 LE, log time u64 LE, payload),
with the ``websockets`` package, not the SDK; payloads are decoded with the log's own
typestore.
"""

from __future__ import annotations

import asyncio
import json
import struct
from pathlib import Path
from typing import Any

import numpy as np
import pytest

pytest.importorskip("foxglove", reason="the Foxglove live view needs foxglove-sdk ([monitor])")
websockets = pytest.importorskip("websockets", reason="the test client needs websockets")

from intelligent_lead.io.foxglove import FoxgloveBridge, foxglove_topics  # noqa: E402
from intelligent_lead.io.ros_convert import DEFAULT_TOPICS, custom_typestore  # noqa: E402
from intelligent_lead.messages import LaserScan, SafetyEvent, StopReason, WheelCommand  # noqa: E402


async def _session(bridge: FoxgloveBridge) -> tuple[dict[str, Any], list[tuple[str, int, bytes]]]:
    from websockets.asyncio.client import connect

    url = f"ws://127.0.0.1:{bridge.port}"
    async with connect(url, subprotocols=["foxglove.sdk.v1"]) as ws:  # type: ignore[list-item]
        channels: dict[str, Any] = {}
        info: dict[str, Any] = {}
        while len(channels) < 3:
            msg = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
            if msg["op"] == "serverInfo":
                info = msg
            elif msg["op"] == "advertise":
                for ch in msg["channels"]:
                    channels[ch["topic"]] = ch
        subs = [
            {"id": k, "channelId": channels[topic]["id"]}
            for k, topic in enumerate(["/wheel_cmd", "/scan", "/safety"])
        ]
        await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
        await asyncio.sleep(0.3)  # the server registers the subscriptions
        ids = {s["id"]: t for s, t in zip(subs, ["/wheel_cmd", "/scan", "/safety"], strict=True)}
        for k in range(3):
            bridge.publish(WheelCommand(t=1.0 + k, left=0.1 * k, right=-0.2))
        bridge.publish(
            LaserScan(
                t=2.5,
                angle_min=-0.5,
                angle_increment=0.25,
                range_min=0.1,
                range_max=30.0,
                ranges=np.array([1.0, 2.0, np.inf, 4.0, 5.0]),
            )
        )
        bridge.publish(SafetyEvent(t=3.0, reason=StopReason.LEAD_RELEASED, active=True))
        got: list[tuple[str, int, bytes]] = []
        while len(got) < 5:
            data = await asyncio.wait_for(ws.recv(), 5.0)
            if isinstance(data, bytes) and data[0] == 0x01:
                sub, log_time = struct.unpack_from("<IQ", data, 1)
                got.append((ids[sub], log_time, data[13:]))
        return {"info": info, "channels": channels}, got


def test_a_websocket_client_sees_the_log_schemas_and_messages() -> None:
    bridge = FoxgloveBridge(port=0)
    try:
        bridge.advertise((WheelCommand, LaserScan, SafetyEvent))
        meta, got = asyncio.run(_session(bridge))
    finally:
        bridge.close()
    assert meta["info"]["name"] == "ilead"
    store = custom_typestore()
    channels = meta["channels"]
    for kind in (WheelCommand, LaserScan, SafetyEvent):
        topic, msgtype = DEFAULT_TOPICS[kind]
        ch = channels[topic]
        # the same type, schema text and encoding as the MCAP log
        assert ch["schemaName"] == msgtype
        assert ch["encoding"] == "cdr"
        assert ch["schemaEncoding"] == "ros2msg"
        assert ch["schema"] == store.generate_msgdef(msgtype, ros_version=2)[0]
    wheels = [(t, p) for topic, t, p in got if topic == "/wheel_cmd"]
    assert [t for t, _ in wheels] == [1_000_000_000, 2_000_000_000, 3_000_000_000]
    decoded = [store.deserialize_cdr(p, DEFAULT_TOPICS[WheelCommand][1]) for _, p in wheels]
    assert [d.header.stamp.sec for d in decoded] == [1, 2, 3]
    assert [d.left for d in decoded] == pytest.approx([0.0, 0.1, 0.2])
    assert [d.right for d in decoded] == [-0.2] * 3
    scan = next(
        store.deserialize_cdr(p, "sensor_msgs/msg/LaserScan") for t, _, p in got if t == "/scan"
    )
    np.testing.assert_array_equal(scan.ranges, np.array([1, 2, np.inf, 4, 5], np.float32))
    assert scan.angle_increment == pytest.approx(0.25)
    assert any(t == "/safety" for t, _, _ in got)
    assert bridge.published == 5


def test_topics_are_the_logs_and_unknown_messages_are_skipped() -> None:
    assert set(DEFAULT_TOPICS.items()) <= set(foxglove_topics().items())
    bridge = FoxgloveBridge(port=0)
    try:
        bridge.publish(object())
        assert bridge.skipped == 1
    finally:
        bridge.close()
        bridge.close()


def test_ilead_run_hands_every_message_to_the_tap(tmp_path: Path) -> None:
    # what ``ilead run --foxglove`` publishes: the runs' inputs and outputs, as logged
    from intelligent_lead.experiments.registry import run_experiment
    from intelligent_lead.messages import EncoderReading, LeadOutput

    seen: list[object] = []
    run_experiment("guide-dog", tmp_path / "run", max_duration=0.5, tap=seen.append)
    kinds = {type(m) for m in seen}
    assert {EncoderReading, LaserScan, LeadOutput, WheelCommand} <= kinds
    assert kinds <= set(foxglove_topics())  # everything has a Foxglove channel
