"""Turning what arrives on zenoh into one JSON line, whatever its encoding."""

from __future__ import annotations

import json
import math
from typing import Any

import msgpack

from swarm.core.messages import JSON, MSGPACK


def jsonable(value: Any) -> Any:
    """msgpack-decoded data as JSON-safe data: bytes -> {"bytes": n}, NaN/inf -> null."""
    if isinstance(value, dict):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [jsonable(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return {"bytes": len(value)}
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def decode_payload(payload: bytes, encoding: str) -> Any:
    """Decode by zenoh encoding: msgpack and JSON as data, anything else as text (or its size)."""
    enc = encoding.split(";")[0]
    if enc == MSGPACK:
        try:
            return jsonable(msgpack.unpackb(payload, raw=False, strict_map_key=False))
        except Exception as exc:  # msgpack raises several unrelated types for malformed input
            raise ValueError(f"not valid msgpack ({type(exc).__name__})") from None
    if enc in (JSON, "text/json"):
        return json.loads(payload)
    try:
        return payload.decode("utf-8")
    except UnicodeDecodeError:
        return {"bytes": len(payload)}


def dumps(value: Any) -> str:
    return json.dumps(value, separators=(",", ":"), allow_nan=False)
