"""Where a log's messages go: the crash-safe MCAP file, a live Foxglove WebSocket, or both.

`McapLog` encodes each message once (JSON or protobuf) and hands the same bytes to every
sink; a sink knows a topic by the `ChannelSpec` it was given before the first message.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol


@dataclass(frozen=True)
class ChannelSpec:
    """A topic, its schema (name, encoding, bytes) and its message encoding."""

    topic: str
    schema_name: str
    schema_encoding: str  # "jsonschema" | "protobuf"
    schema_data: bytes
    message_encoding: str  # "json" | "protobuf"


class MessageSink(Protocol):
    """Receives every channel before its first message, then the encoded messages."""

    def add_channel(self, spec: ChannelSpec) -> None: ...

    def write(self, topic: str, stamp_ns: int, sequence: int, data: bytes) -> None: ...

    def close(self) -> None: ...
