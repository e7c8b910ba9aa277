"""Checks of command-line inputs made before any work starts: output paths, numbers, JSON.

Each check raises `ConfigError` with one line that names the option, so `spibot.cli` reports
it as `error: ...` with exit code 2 before a simulation starts or a file is half-written
(a mission that ran for minutes and then could not write its report helps nobody).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any

from spibot.config import ConfigError


def _nearest_existing(path: Path) -> Path:
    """`path` itself if it exists, else its closest ancestor that does."""
    for candidate in (path, *path.parents):
        if candidate.exists():
            return candidate
    return Path(".")


def _check_creatable_dir(directory: Path, option: str, shown: Path) -> None:
    """`directory` exists as a writable directory, or can be created (mkdir -p) by us."""
    existing = _nearest_existing(directory)
    if not existing.is_dir():
        raise ConfigError(f"{option} {shown}: {existing} is a file, not a directory")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise ConfigError(f"{option} {shown}: directory {existing} is not writable")
    # os.access says yes to root everywhere; a real probe file also catches read-only mounts
    # and pseudo file systems (/proc, /sys) before any work starts.
    try:
        with tempfile.TemporaryFile(dir=existing):
            pass
    except OSError as error:
        reason = error.strerror or "cannot write there"
        raise ConfigError(f"{option} {shown}: cannot write in {existing} ({reason})") from None


def check_output_dir(path: Path, option: str = "--out") -> Path:
    """An output directory we can write into (made later if missing); ConfigError if not."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ConfigError(f"{option} {path}: exists and is not a directory")
    _check_creatable_dir(path, option, path)
    return path


def check_output_file(path: Path, option: str = "--out", overwrite: bool = True) -> Path:
    """An output file we can write (its directory made later if missing); ConfigError if not."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{option} {path}: is a directory; give a file name")
    if path.exists() and not overwrite:
        raise ConfigError(f"{option} {path}: already exists")
    _check_creatable_dir(path.parent, option, path)
    return path


def _fmt(bound: float) -> str:
    return str(int(bound)) if float(bound).is_integer() else f"{bound:g}"


def range_text(lo: float | None, hi: float | None, lo_open: bool = False) -> str:
    """How a bound reads in help and errors: "in [0, 600]", "in (0, 600]", ">= 1"."""
    if lo is not None and hi is not None:
        return f"in {'(' if lo_open else '['}{_fmt(lo)}, {_fmt(hi)}]"
    if lo is not None:
        return f"{'>' if lo_open else '>='} {_fmt(lo)}"
    return f"<= {_fmt(hi)}" if hi is not None else "any"


def _shown(value: object, limit: int = 40) -> str:
    text = repr(value)
    return text if len(text) <= limit else f"{text[: limit - 3]}..."


def check_number(
    value: object,
    option: str,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    integer: bool = False,
) -> float | int:
    """`value` if it is a finite number within the bounds; ConfigError naming `option` if not.

    `integer`: the option takes whole numbers (only changes the wording of the error).
    """
    # Comparisons, not math.isfinite: NaN fails every comparison, and an int too large for a
    # float would make isfinite raise.
    ok = not isinstance(value, bool) and isinstance(value, int | float)
    if ok and isinstance(value, float):
        ok = math.isfinite(value)
    if ok and lo is not None:
        ok = value > lo if lo_open else value >= lo  # type: ignore[operator]
    if ok and hi is not None:
        ok = value <= hi  # type: ignore[operator]
    if not ok:
        kind = "an integer" if integer else "a finite number"
        raise ConfigError(
            f"{option} must be {kind} {range_text(lo, hi, lo_open)}, not {_shown(value)}"
        )
    return value  # type: ignore[return-value]


def strict_json(payload: Any, what: str, indent: int | None = None) -> str:
    """JSON text of `payload`; ConfigError (never NaN or Infinity in the output) if not finite."""
    try:
        return json.dumps(payload, indent=indent, allow_nan=False)
    except ValueError:
        raise ConfigError(
            f"{what} holds a non-finite number (NaN or infinity): the inputs overflow; "
            "use smaller values"
        ) from None
