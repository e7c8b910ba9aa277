"""Crash-safe mission log: MCAP (JSON messages, Foxglove-readable) plus an event journal.

The `mcap` writer keeps the open chunk in memory and writes summary/footer only in finish(),
so a crash loses the open chunk and whatever the OS has not written (link.md, "Crash-safe
logs"). This logger therefore uses small chunks, closes the chunk and fsyncs about once a
second of WALL time (the guarantee a crash cares about; sim time may run 80x faster) and at
once on mark_event(), and keeps a sidecar JSON-lines journal `<stem>.events.jsonl` fsynced per
record. read_log() reads complete messages from a truncated file (non-seeking reader, chunk
CRCs checked, the torn tail ignored).

Timestamps: log_time = publish_time = t (simulation or mission seconds) in nanoseconds.
"""

from __future__ import annotations

import json
import math
import os
import struct
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.reader import NonSeekingReader
from mcap.stream_reader import CRCValidationError
from mcap.writer import CompressionType, Writer

EVENTS_TOPIC = "/events"
DEFAULT_CHUNK_SIZE = 64 * 1024  # small chunks bound the loss (link.md recipe)
DEFAULT_FSYNC_INTERVAL_S = 1.0  # "flush + fsync about once a second" (link.md)


def journal_path_for(path: str | Path) -> Path:
    path = Path(path)
    return path.with_name(path.stem + ".events.jsonl")


def schema_for(value: Any) -> dict:
    """A permissive JSON schema describing `value` (derived from a first message)."""
    if isinstance(value, bool):
        return {"type": "boolean"}
    if isinstance(value, int | float):
        return {"type": "number"}  # an int field may carry a float later
    if isinstance(value, str):
        return {"type": "string"}
    if isinstance(value, dict):
        return {"type": "object", "properties": {str(k): schema_for(v) for k, v in value.items()}}
    if isinstance(value, list | tuple):
        return {"type": "array", "items": schema_for(value[0]) if value else {}}
    return {}


def _json_default(value: Any) -> Any:
    # numpy scalars and arrays without importing numpy here
    if hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, bytes):
        return value.hex()
    if hasattr(value, "value"):  # enums
        return value.value
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _finite(value: Any) -> Any:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    return value


def strict_json_text(payload: Any, indent: int | None = None) -> str:
    """Strict JSON text (NaN/inf become null, which JSON readers like Foxglove accept).

    Also for result files (report.json, summary.json): a strict reader must be able to load
    them, and a non-finite number there means "no value".
    """
    separators = (",", ":") if indent is None else None
    try:
        return json.dumps(
            payload, indent=indent, separators=separators, allow_nan=False, default=_json_default
        )
    except ValueError:
        plain = json.loads(json.dumps(payload, default=_json_default))  # NaN survives here
        return json.dumps(_finite(plain), indent=indent, separators=separators, allow_nan=False)


def encode_json(payload: Any) -> bytes:
    """Strict compact JSON bytes of an MCAP message (see strict_json_text)."""
    return strict_json_text(payload).encode()


class McapLog:
    """Write topics of JSON messages to an MCAP file that survives a crash."""

    def __init__(
        self,
        path: str | Path,
        chunk_size: int = DEFAULT_CHUNK_SIZE,
        fsync_interval_s: float = DEFAULT_FSYNC_INTERVAL_S,
        compression: CompressionType = CompressionType.ZSTD,
    ) -> None:
        self.path = Path(path)
        self.journal_path = journal_path_for(self.path)
        self.fsync_interval_s = fsync_interval_s
        self._file = open(self.path, "wb")  # noqa: SIM115 - kept open for the mission
        self._journal = open(self.journal_path, "w", encoding="utf-8")  # noqa: SIM115
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=compression)
        self._writer.start(profile="", library="spibot")
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self._last_sync = time.monotonic()
        self.messages_written = 0
        self.syncs = 0
        self._closed = False

    def add_topic(self, topic: str, schema: dict) -> None:
        """Register a topic with an explicit JSON schema (else derived from its first message)."""
        if topic in self._channels:
            return
        schema_id = self._writer.register_schema(
            name=topic.strip("/").replace("/", ".") or "root",
            encoding="jsonschema",
            data=json.dumps(schema).encode(),
        )
        self._channels[topic] = self._writer.register_channel(
            topic=topic, message_encoding="json", schema_id=schema_id
        )
        self._sequence[topic] = 0

    def write(self, topic: str, t: float, payload: dict) -> int:
        """Log one message at time t (s); returns its sequence number on the topic."""
        if topic not in self._channels:
            self.add_topic(topic, schema_for(payload))
        seq = self._sequence[topic]
        self._sequence[topic] = (seq + 1) % 2**32
        stamp = max(0, int(t * 1e9))
        self._writer.add_message(
            self._channels[topic], stamp, encode_json(payload), stamp, sequence=seq
        )
        self.messages_written += 1
        now = time.monotonic()
        if now - self._last_sync >= self.fsync_interval_s:
            self.sync(now)
        return seq

    def sync(self, now: float | None = None) -> None:
        """Close the open chunk, flush and fsync: everything written so far is on disk."""
        self._writer.flush()
        os.fsync(self._file.fileno())
        self._last_sync = time.monotonic() if now is None else now
        self.syncs += 1

    def mark_event(self, t: float, kind: str, **data: Any) -> None:
        """A mission/safety event: journal record (fsynced) + /events message, synced at once."""
        record = {"t": t, "kind": kind, **data}
        # MCAP first, journal second: whatever the journal lists is already durable in the
        # MCAP too, even if the process dies between the two.
        self.write(EVENTS_TOPIC, t, record)
        self.sync()
        self._journal.write(encode_json(record).decode() + "\n")
        self._journal.flush()
        os.fsync(self._journal.fileno())

    def close(self) -> None:
        """Write summary and footer (a complete, indexed MCAP)."""
        if self._closed:
            return
        self._closed = True
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        self._journal.close()

    def __enter__(self) -> McapLog:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def read_log(path: str | Path, topics: list[str] | None = None) -> Iterator[tuple[str, float, Any]]:
    """(topic, t, payload) in file order; stops quietly at a truncated or corrupt tail."""
    with open(path, "rb") as f:
        reader = NonSeekingReader(f, validate_crcs=True)
        try:
            for _schema, channel, message in reader.iter_messages(
                topics=topics, log_time_order=False
            ):
                yield channel.topic, message.log_time / 1e9, json.loads(message.data)
        except (McapError, CRCValidationError, struct.error, EOFError, ValueError):
            return  # the torn tail of a crashed writer (or a corrupt chunk): stop there


def read_events(path: str | Path) -> list[dict]:
    """The event journal (a log path or the .events.jsonl itself); a torn last line is skipped."""
    path = Path(path)
    if not path.name.endswith(".events.jsonl"):
        path = journal_path_for(path)
    events = []
    with open(path, encoding="utf-8") as f:
        for line in f:
            try:
                events.append(json.loads(line))
            except json.JSONDecodeError:
                break
    return events
