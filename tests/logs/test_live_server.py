"""The live view's sink: the log's topics on the Foxglove SDK's WebSocket server."""

from __future__ import annotations

import json
import struct

import pytest
from websockets.sync.client import connect

from spibot.logs.live_server import SUBPROTOCOL, LiveServer, LiveServerError
from spibot.logs.log_clock import LogClock
from spibot.logs.mcap_log import McapLog

EPOCH_NS = 1_750_000_000 * 10**9


def _text(ws) -> dict:
    message = ws.recv(timeout=5)
    assert isinstance(message, str), message
    return json.loads(message)


def test_a_client_sees_the_channels_and_the_subscribed_messages():
    server = LiveServer(port=0)  # any free port, once started
    try:
        log = McapLog(None, live=server, clock=LogClock(EPOCH_NS))
        log.add_topic("/a", {"type": "object", "properties": {"x": {"type": "number"}}}, "x.A")
        log.write("/a", 0.0, {"x": 1.0})  # before start: nobody hears it, nothing breaks
        server.start()
        assert server.port > 0 and server.url == f"ws://127.0.0.1:{server.port}"
        with connect(server.url, subprotocols=[SUBPROTOCOL], open_timeout=5) as ws:
            info = _text(ws)
            assert info["op"] == "serverInfo" and "time" in info["capabilities"]
            advertise = _text(ws)
            assert advertise["op"] == "advertise"
            (channel,) = advertise["channels"]
            assert channel["topic"] == "/a" and channel["schemaName"] == "x.A"
            assert channel["encoding"] == "json" and channel["schemaEncoding"] == "jsonschema"
            subscribe = {"id": 7, "channelId": channel["id"]}
            ws.send(json.dumps({"op": "subscribe", "subscriptions": [subscribe]}))
            got = []
            for i in range(50):  # the subscription takes effect asynchronously
                log.write("/a", 0.1 * (i + 1), {"x": 2.0})
                server.broadcast_time(EPOCH_NS)
                frame = ws.recv(timeout=5)
                if isinstance(frame, bytes) and frame[0] == 1:  # message data
                    got.append(frame)
                    break
            (data,) = got
            subscription, log_time = struct.unpack_from("<IQ", data, 1)
            assert subscription == 7 and log_time > EPOCH_NS
            assert json.loads(data[13:]) == {"x": 2.0}
    finally:
        server.close()


def test_a_busy_port_is_a_clear_error():
    first = LiveServer(port=0).start()
    try:
        with pytest.raises(LiveServerError, match=f"ws://127.0.0.1:{first.port}"):
            LiveServer(port=first.port).start()
    finally:
        first.close()
