"""MAVLink signing timestamps that must survive a restart, persisted beside the key file.

What a receiver needs to keep rejecting a replay after a reboot, and what a sender needs to
never reuse a timestamp (MAVLink spec, link.md "Replay rules"):
- `tx`: the last timestamp sent on each link id (so the next boot starts above it even if
  the clock is behind);
- `rx`: the newest correctly signed timestamp accepted on each incoming stream
  (link id, sysid, compid) (so a frame captured before the reboot is still "not newer").

Stored as JSON in `KEY.state` (the key file's name + ".state"), written atomically (temp file
in the same directory, fsync, rename, fsync of the directory) with mode 0600. Timestamps are
not secret, but whoever can rewind them can reopen the replay window. One process owns one
state file; two endpoints in one process (the simulation) share one `SigningState` object.
An in-memory state (path None) is never written: that is the ephemeral-key case.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

STATE_FORMAT = "spibot-signing-state/1"
STATE_SUFFIX = ".state"
Stream = tuple[int, int, int]  # (link id, sysid, compid): one signed sender, as MAVLink keys it


class StateFileError(ValueError):
    """The signing state file exists but cannot be read or used (the message names it)."""


def state_path_for(key_path: Path) -> Path:
    """Where the signing state of the key at `key_path` lives: `KEY.state` beside it."""
    key_path = Path(key_path)
    return key_path.with_name(key_path.name + STATE_SUFFIX)


def _stream_name(stream: Stream) -> str:
    return ":".join(str(v) for v in stream)


def _parse_stream(name: str) -> Stream:
    parts = tuple(int(v) for v in name.split(":"))
    if len(parts) != 3 or not all(0 <= v <= 255 for v in parts):
        raise ValueError(f"bad stream name {name!r}")
    return parts  # type: ignore[return-value]


def _timestamp(value: object) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < 2**48:
        raise ValueError(f"bad timestamp {value!r}")
    return value


class SigningState:
    """Last sent timestamp per link id and newest accepted one per incoming stream."""

    def __init__(
        self,
        path: Path | None = None,
        tx: dict[int, int] | None = None,
        rx: dict[Stream, int] | None = None,
    ) -> None:
        self.path = None if path is None else Path(path)
        self.tx: dict[int, int] = dict(tx or {})
        self.rx: dict[Stream, int] = dict(rx or {})
        self.dirty = False

    @classmethod
    def load(cls, path: Path) -> SigningState:
        """The state stored at `path`; an empty one (bound to `path`) if there is no file yet."""
        path = Path(path)
        try:
            text = path.read_text(encoding="utf-8")
        except FileNotFoundError:
            return cls(path)
        except OSError as error:
            raise StateFileError(f"cannot read signing state {path}: {error}") from None
        try:
            doc = json.loads(text)
            if doc.get("format") != STATE_FORMAT:
                raise ValueError(f"format is {doc.get('format')!r}, expected {STATE_FORMAT!r}")
            tx = {int(k): _timestamp(v) for k, v in doc["tx"].items()}
            rx = {_parse_stream(k): _timestamp(v) for k, v in doc["rx"].items()}
        except (ValueError, KeyError, TypeError, AttributeError) as error:
            raise StateFileError(
                f"signing state {path} is corrupt ({error}); delete it to start over (replay "
                "protection then falls back to the 60 s new-stream window for the first frames)"
            ) from None
        return cls(path, tx, rx)

    @property
    def local_timestamp(self) -> int:
        """The newest timestamp this state has seen, sent or accepted (0 if none)."""
        return max([0, *self.tx.values(), *self.rx.values()])

    def note_sent(self, link_id: int, timestamp: int) -> None:
        if timestamp > self.tx.get(link_id, -1):
            self.tx[link_id] = timestamp
            self.dirty = True

    def note_accepted(self, stream: Stream, timestamp: int) -> None:
        if timestamp > self.rx.get(stream, -1):
            self.rx[stream] = timestamp
            self.dirty = True

    def to_json(self) -> str:
        return json.dumps(
            {
                "format": STATE_FORMAT,
                "tx": {str(k): v for k, v in sorted(self.tx.items())},
                "rx": {_stream_name(k): v for k, v in sorted(self.rx.items())},
            },
            indent=1,
        )

    def save(self) -> None:
        """Write the state atomically (no-op for an in-memory state). Raises OSError."""
        if self.path is None:
            self.dirty = False
            return
        directory = self.path.parent
        fd, tmp = tempfile.mkstemp(dir=directory, prefix=self.path.name + ".", suffix=".tmp")
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as f:  # mkstemp creates it 0600
                f.write(self.to_json())
                f.flush()
                os.fsync(f.fileno())
            os.replace(tmp, self.path)
        except BaseException:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
            raise
        _fsync_directory(directory)
        self.dirty = False


def _fsync_directory(directory: Path) -> None:
    # the rename is durable only once the directory entry is on disk
    try:
        fd = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)
