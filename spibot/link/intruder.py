"""An intruder's transmissions for a simulated mission: a JSON-lines file of raw frames.

One object per line: {"t": seconds, "to": "robot" | "drone", "hex": "<raw bytes>"}, e.g. a
frame forged with plain pymavlink or captured from a previous run's `/link/frames` topic.
Blank lines are skipped. `spibot mission --intruder FILE.jsonl` loads the file with
`load_intruder_file` and hands it to the simulated radio with `schedule_intruder`
(`SikChannel.inject`: arrival at t + air time, no loss; see spibot.link.sik_channel).

Errors name the file and line: bad JSON, not an object, missing or unknown keys, a "t" that
is not a finite number >= 0, an unknown "to", a "hex" that is not an even-length hex string.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Literal, Protocol

KEYS = ("t", "to", "hex")
RECEIVERS = ("robot", "drone")


class IntruderFileError(ValueError):
    """An intruder file line that cannot be used; the message names file and line."""


@dataclass(frozen=True)
class IntruderFrame:
    t: float
    to: Literal["robot", "drone"]
    data: bytes

    def to_json(self) -> str:
        return json.dumps({"t": self.t, "to": self.to, "hex": self.data.hex()})


class Injectable(Protocol):
    def inject(self, t: float, to: Literal["robot", "drone"], data: bytes) -> float: ...


def _field_errors(doc: dict) -> str | None:
    missing = [k for k in KEYS if k not in doc]
    if missing:
        return f"missing key(s) {', '.join(missing)}"
    unknown = sorted(set(doc) - set(KEYS))
    if unknown:
        return f"unknown key(s) {', '.join(unknown)} (expected t, to, hex)"
    t = doc["t"]
    if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t) or t < 0:
        return f'"t" must be a finite number of seconds >= 0, got {t!r}'
    if doc["to"] not in RECEIVERS:
        return f'"to" must be "robot" or "drone", got {doc["to"]!r}'
    if not isinstance(doc["hex"], str) or not doc["hex"]:
        return '"hex" must be a non-empty string of hex digits'
    return None


def parse_intruder_line(line: str, where: str) -> IntruderFrame | None:
    """One line of an intruder file (None for a blank line); `where` is "FILE:LINE"."""
    if not line.strip():
        return None
    try:
        doc = json.loads(line)
    except json.JSONDecodeError as error:
        raise IntruderFileError(
            f"{where}: bad JSON ({error.msg} at column {error.colno})"
        ) from None
    if not isinstance(doc, dict):
        raise IntruderFileError(f"{where}: expected a JSON object {{t, to, hex}}")
    problem = _field_errors(doc)
    if problem is not None:
        raise IntruderFileError(f"{where}: {problem}")
    try:
        data = bytes.fromhex(doc["hex"])
    except ValueError:
        raise IntruderFileError(f'{where}: "hex" is not an even-length hex string') from None
    return IntruderFrame(float(doc["t"]), doc["to"], data)


def parse_intruder_lines(lines: Iterable[str], source: str = "<intruder>") -> list[IntruderFrame]:
    frames = []
    for number, line in enumerate(lines, start=1):
        frame = parse_intruder_line(line, f"{source}:{number}")
        if frame is not None:
            frames.append(frame)
    return frames


def load_intruder_file(path: Path | str) -> list[IntruderFrame]:
    """All frames of an intruder JSON-lines file, in file order."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise IntruderFileError(f"cannot read intruder file {path}: {error.strerror}") from None
    except UnicodeDecodeError as error:
        raise IntruderFileError(f"intruder file {path} is not UTF-8 text: {error.reason}") from None
    return parse_intruder_lines(text.splitlines(), str(path))


def schedule_intruder(channel: Injectable, frames: Iterable[IntruderFrame]) -> int:
    """Queue every frame on the simulated radio; returns how many."""
    count = 0
    for frame in frames:
        channel.inject(frame.t, frame.to, frame.data)
        count += 1
    return count
