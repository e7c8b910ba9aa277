"""Strict JSON text for log messages and result files: NaN/inf become null, numpy values plain.

A strict reader (Foxglove, `json.loads(..., parse_constant=...)`, jq) must be able to load
every message and every result file; a non-finite number there means "no value".
"""

from __future__ import annotations

import json
import math
from typing import Any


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
