"""Generic validation of msgpack messages against typed dataclass schemas.

One place decides what a valid message is. A schema is a frozen dataclass whose fields have
plain type hints (int, float, str, bool, bytes, Literal[...], X | None, list[X], dict[str, X],
a nested schema) plus optional ``field(metadata=...)`` bounds: ``lo``/``hi`` for numbers,
``max_len`` for strings, bytes, lists and maps.

Rules:
- float fields accept ints (converted) but never bools, NaN or infinity;
- int fields reject bools and floats;
- a missing required field, a wrong type or a value out of bounds raises SchemaError naming the
  key, the field (dotted path) and the value;
- fields the schema does not know are ignored (newer producers may add fields, docs/keys-and-messages.md);
- ``_v`` is the schema version (not ``v``, which is a speed in several messages): absent means 1;
  any version the class does not support is an error;
- the payload's size is capped per class (``MAX_BYTES``) before it is unpacked.
"""

from __future__ import annotations

import dataclasses
import math
import types
import typing
from typing import Any, ClassVar, TypeVar, Union, get_args, get_origin

import msgpack

from swarm.core.errors import SchemaError

DEFAULT_MAX_BYTES = 64 * 1024
DEFAULT_MAX_STR = 4096
DEFAULT_MAX_ITEMS = 1024
INT64_MAX = 2**63 - 1

# field metadata for the schemas (plain dataclasses.field, so type checkers see defaults)
TIME = {"lo": 0, "hi": INT64_MAX}  # ns since the Unix epoch
ANGLE = {"lo": -math.pi - 1e-9, "hi": math.pi + 1e-9}
COUNT = {"lo": 0, "hi": INT64_MAX}
POS = {"lo": -1e4, "hi": 1e4}  # metres: a position farther than 10 km is a bug, not a place
SPEED = {"lo": -100.0, "hi": 100.0}  # m/s or rad/s
PIXEL = {"lo": -1e6, "hi": 1e6}


def length(n: int) -> dict[str, int]:
    """At most ``n`` items (a list, dict or string) or bytes."""
    return {"max_len": n}


def within(lo: float, hi: float) -> dict[str, float]:
    return {"lo": lo, "hi": hi}
VERSION_FIELD = "_v"


class Schema:
    """Mixin for message dataclasses: version, size cap and cross-field checks."""

    VERSION: ClassVar[int] = 1
    SUPPORTED_VERSIONS: ClassVar[tuple[int, ...]] = (1,)
    MAX_BYTES: ClassVar[int] = DEFAULT_MAX_BYTES

    def check(self, key: str) -> None:
        """Cross-field validation; override to raise SchemaError."""


S = TypeVar("S", bound=Schema)


_HINTS: dict[type, dict[str, Any]] = {}


def _hints(cls: type) -> dict[str, Any]:
    hints = _HINTS.get(cls)
    if hints is None:
        hints = typing.get_type_hints(cls)
        _HINTS[cls] = hints
    return hints


def _is_optional(tp: Any) -> tuple[bool, Any]:
    origin = get_origin(tp)
    if origin is Union or origin is types.UnionType:
        args = [a for a in get_args(tp) if a is not type(None)]
        if len(args) != len(get_args(tp)):
            return True, args[0] if len(args) == 1 else Union[tuple(args)]  # noqa: UP007
    return False, tp


def _convert(key: str, path: str, value: Any, tp: Any, meta: Any) -> Any:
    optional, inner = _is_optional(tp)
    if value is None:
        if optional or tp is Any:  # Any (free-form maps such as a status's config) takes nil too
            return None
        raise SchemaError(key, path, value, "must not be nil")
    tp = inner
    origin = get_origin(tp)
    lo = meta.get("lo") if meta else None
    hi = meta.get("hi") if meta else None
    max_len = meta.get("max_len") if meta else None

    if tp is float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise SchemaError(key, path, value, "must be a number")
        value = float(value)
        if not math.isfinite(value):
            raise SchemaError(key, path, value, "must be a finite number")
        if (lo is not None and value < lo) or (hi is not None and value > hi):
            raise SchemaError(key, path, value, f"must be within [{lo}, {hi}]")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SchemaError(key, path, value, "must be an integer")
        lo_i = -INT64_MAX - 1 if lo is None else lo
        hi_i = INT64_MAX if hi is None else hi
        if not lo_i <= value <= hi_i:
            raise SchemaError(key, path, value, f"must be within [{lo_i}, {hi_i}]")
        return value
    if tp is bool:
        if not isinstance(value, bool):
            raise SchemaError(key, path, value, "must be a boolean")
        return value
    if tp is str:
        if not isinstance(value, str):
            raise SchemaError(key, path, value, "must be a string")
        if len(value) > (max_len or DEFAULT_MAX_STR):
            raise SchemaError(key, path, value, f"longer than {max_len or DEFAULT_MAX_STR} characters")
        return value
    if tp is bytes:
        if not isinstance(value, (bytes, bytearray)):
            raise SchemaError(key, path, value, "must be binary")
        if max_len is not None and len(value) > max_len:
            raise SchemaError(key, path, f"<{len(value)} bytes>", f"longer than {max_len} bytes")
        return bytes(value)
    if origin is typing.Literal:
        allowed = get_args(tp)
        if value not in allowed or isinstance(value, bool) != any(isinstance(a, bool) for a in allowed):
            raise SchemaError(key, path, value, f"must be one of {', '.join(map(repr, allowed))}")
        return value
    if origin is list:
        (item_tp,) = get_args(tp)
        if not isinstance(value, (list, tuple)):
            raise SchemaError(key, path, value, "must be a list")
        limit = max_len or DEFAULT_MAX_ITEMS
        if len(value) > limit:
            raise SchemaError(key, path, f"<{len(value)} items>", f"more than {limit} items")
        return [_convert(key, f"{path}[{i}]", v, item_tp, None) for i, v in enumerate(value)]
    if origin is dict:
        key_tp, val_tp = get_args(tp)
        if not isinstance(value, dict):
            raise SchemaError(key, path, value, "must be a map")
        limit = max_len or DEFAULT_MAX_ITEMS
        if len(value) > limit:
            raise SchemaError(key, path, f"<{len(value)} entries>", f"more than {limit} entries")
        out = {}
        for k, v in value.items():
            k2 = _convert(key, f"{path}.<key>", k, key_tp, None)
            out[k2] = _convert(key, f"{path}.{k}", v, val_tp, None)
        return out
    if tp is Any:
        return value
    if isinstance(tp, type) and dataclasses.is_dataclass(tp):
        if not isinstance(value, dict):
            raise SchemaError(key, path, value, "must be a map")
        return _from_map(key, path + ".", value, tp)
    raise TypeError(f"schema type {tp!r} at {path} is not supported")


def _from_map(key: str, prefix: str, data: dict[Any, Any], cls: type) -> Any:
    hints = _hints(cls)
    kwargs = {}
    for f in dataclasses.fields(cls):
        path = prefix + f.name
        if f.name in data:
            kwargs[f.name] = _convert(key, path, data[f.name], hints[f.name], f.metadata)
        elif f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            raise SchemaError(key, path, None, "missing")
    obj = cls(**kwargs)
    if isinstance(obj, Schema):
        obj.check(key)
    return obj


def from_map(cls: type[S], data: Any, key: str) -> S:
    """Validate an already unpacked map against ``cls``; raise SchemaError."""
    if not isinstance(data, dict):
        raise SchemaError(key, "<payload>", data, "must be a map")
    version = data.get(VERSION_FIELD, 1)
    if isinstance(version, bool) or not isinstance(version, int) or version not in cls.SUPPORTED_VERSIONS:
        raise SchemaError(key, VERSION_FIELD, version, f"unknown schema version (supported: {cls.SUPPORTED_VERSIONS})")
    obj: S = _from_map(key, "", data, cls)
    return obj


def to_map(msg: Any) -> dict[str, Any]:
    """The plain map of a message (nested dataclasses become maps), with its version ``_v``."""
    out: dict[str, Any] = {}
    for f in dataclasses.fields(msg):
        out[f.name] = _plain(getattr(msg, f.name))
    if isinstance(msg, Schema):
        out[VERSION_FIELD] = msg.VERSION
    return out


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def pack(data: Any) -> bytes:
    """msgpack-encode a plain value (str keys, bin type for bytes)."""
    out: bytes = msgpack.packb(data, use_bin_type=True)
    return out


def unpack(payload: bytes, key: str, max_bytes: int = DEFAULT_MAX_BYTES) -> Any:
    """msgpack-decode ``payload`` with a size cap; raise SchemaError on anything malformed."""
    if len(payload) > max_bytes:
        raise SchemaError(key, "<payload>", f"<{len(payload)} bytes>", f"larger than {max_bytes} bytes")
    try:
        return msgpack.unpackb(payload, raw=False, strict_map_key=False, max_bin_len=max_bytes)
    except Exception as exc:  # msgpack raises several unrelated types for malformed input
        raise SchemaError(key, "<payload>", payload[:16], f"not valid msgpack ({type(exc).__name__})") from None


def encode(msg: Schema) -> bytes:
    """Encode a message to msgpack bytes."""
    return pack(to_map(msg))


def decode(cls: type[S], payload: bytes, key: str) -> S:
    """Decode and validate msgpack ``payload`` received on ``key`` as a ``cls``."""
    return from_map(cls, unpack(payload, key, cls.MAX_BYTES), key)
