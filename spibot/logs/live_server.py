"""The live view's sink: the log's topics served on a Foxglove WebSocket (the SDK's server).

Foxglove (or any `foxglove.websocket.v1` client) connects to ws://HOST:PORT and sees every
topic of the log with the same schemas and bytes as the file. The server has its own SDK
context (two missions in one process do not share channels) and advertises the Time
capability: `broadcast_time` tells clients the mission's log time, so the app's clock follows
the simulation, not the wall.
"""

from __future__ import annotations

import foxglove
from foxglove.websocket import Capability, WebSocketServer

from spibot.logs.sinks import ChannelSpec

DEFAULT_HOST = "127.0.0.1"
DEFAULT_PORT = 8765
SUBPROTOCOL = "foxglove.sdk.v1"


class LiveServerError(RuntimeError):
    """The WebSocket server could not start (port in use, bad address)."""


class LiveServer:
    """A Foxglove WebSocket server fed like an MCAP file (a `MessageSink`).

    Channels added before `start()` reach every client in its first advertise. (The SDK
    0.30 server may refuse a subscription sent right after a later advertise, "Unknown
    channel ID": declare the topics first, then start.)
    """

    def __init__(
        self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT, name: str = "spibot"
    ) -> None:
        self.host = host
        self._port = port
        self._name = name
        self._context = foxglove.Context()
        self._server: WebSocketServer | None = None
        self._channels: dict[str, foxglove.Channel] = {}
        self._closed = False

    def start(self) -> LiveServer:
        """Listen on host:port; LiveServerError if it cannot (port in use, bad address)."""
        if self._server is None:
            try:
                self._server = foxglove.start_server(
                    name=self._name,
                    host=self.host,
                    port=self._port,
                    capabilities=[Capability.Time],
                    context=self._context,
                )
            except Exception as error:  # the SDK raises its own error types from Rust
                raise LiveServerError(
                    f"cannot serve ws://{self.host}:{self._port}: {error}"
                ) from error
        return self

    @property
    def port(self) -> int:
        """The port it listens on (the one asked for, or the one picked for port 0)."""
        return self._port if self._server is None else int(self._server.port)

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def add_channel(self, spec: ChannelSpec) -> None:
        schema = foxglove.Schema(
            name=spec.schema_name, encoding=spec.schema_encoding, data=spec.schema_data
        )
        self._channels[spec.topic] = foxglove.Channel(
            spec.topic,
            schema=schema,
            message_encoding=spec.message_encoding,
            context=self._context,
        )

    def write(self, topic: str, stamp_ns: int, sequence: int, data: bytes) -> None:
        self._channels[topic].log(data, log_time=stamp_ns)

    def broadcast_time(self, stamp_ns: int) -> None:
        """Tell the clients the current (log) time."""
        if self._server is not None:
            self._server.broadcast_time(stamp_ns)

    def close(self) -> None:
        """Stop serving (clients are disconnected)."""
        if self._closed:
            return
        self._closed = True
        for channel in self._channels.values():
            channel.close()
        if self._server is not None:
            self._server.stop()
