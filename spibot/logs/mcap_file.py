"""The crash-safe MCAP file and its event journal (the file sink of `McapLog`).

The `mcap` writer keeps the open chunk in memory and writes summary/footer only in finish(),
so a crash loses the open chunk and whatever the OS has not written (link.md, "Crash-safe
logs"). This sink therefore uses small chunks, closes the chunk and fsyncs about once a
second of WALL time (the guarantee a crash cares about; sim time may run 80x faster) and at
once on every event, and keeps a sidecar JSON-lines journal `<stem>.events.jsonl` fsynced per
record. Schemas are written once per (name, encoding, data): the Foxglove message types are
shared by several topics.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

from mcap.writer import CompressionType, Writer

from spibot.logs.sinks import ChannelSpec

DEFAULT_CHUNK_SIZE = 64 * 1024  # small chunks bound the loss (link.md recipe)
DEFAULT_FSYNC_INTERVAL_S = 1.0  # "flush + fsync about once a second" (link.md)
METADATA_NAME = "spibot.log"  # MCAP metadata record: the epoch and what produced the file


def journal_path_for(path: str | Path) -> Path:
    path = Path(path)
    return path.with_name(path.stem + ".events.jsonl")


class McapFileSink:
    """Channels and messages into an MCAP file that survives a crash, plus the event journal."""

    def __init__(
        self,
        path: str | Path,
        metadata: dict[str, str],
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
        # Before any chunk: a streaming reader meets the epoch before the first message.
        self._writer.add_metadata(METADATA_NAME, metadata)
        self._schemas: dict[tuple[str, str, bytes], int] = {}
        self._channels: dict[str, int] = {}
        self._last_sync = time.monotonic()
        self.syncs = 0
        self._closed = False

    def add_channel(self, spec: ChannelSpec) -> None:
        key = (spec.schema_name, spec.schema_encoding, spec.schema_data)
        if key not in self._schemas:
            self._schemas[key] = self._writer.register_schema(
                name=spec.schema_name, encoding=spec.schema_encoding, data=spec.schema_data
            )
        self._channels[spec.topic] = self._writer.register_channel(
            topic=spec.topic, message_encoding=spec.message_encoding, schema_id=self._schemas[key]
        )

    def write(self, topic: str, stamp_ns: int, sequence: int, data: bytes) -> None:
        self._writer.add_message(self._channels[topic], stamp_ns, data, stamp_ns, sequence=sequence)
        now = time.monotonic()
        if now - self._last_sync >= self.fsync_interval_s:
            self.sync(now)

    def sync(self, now: float | None = None) -> None:
        """Close the open chunk, flush and fsync: everything written so far is on disk."""
        self._writer.flush()
        os.fsync(self._file.fileno())
        self._last_sync = time.monotonic() if now is None else now
        self.syncs += 1

    def journal(self, line: str) -> None:
        """One event record, fsynced (after the MCAP copy: see McapLog.mark_event)."""
        self._journal.write(line + "\n")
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
