"""Messages on the wire: typed dataclass schemas, encoded as msgpack maps and validated on decode.

A schema is a frozen dataclass declared as ``swarm.core.fields`` says: each field's type, bounds
and doc in its annotation (``x: Annotated[float, POS]``), its default as the dataclass default.
Decoding validates with msgspec against those declarations.

Rules:
- float fields accept ints (converted) but never bools; every float declares bounds, so NaN and
  infinity never pass;
- int fields reject bools and floats;
- a missing required field, a wrong type or a value out of bounds raises SchemaError naming the
  key, the field (dotted path) and the value;
- fields the schema does not know are ignored (newer producers may add fields, docs/keys-and-messages.md);
- ``_v`` is the schema version (not ``v``, which is a speed in several messages): absent means 1;
  any version the class does not support is an error;
- the payload's size is capped per class (``MAX_BYTES``) before it is unpacked;
- ``check(key)`` holds a schema's cross-field rules.

The wire is msgpack-python's encoding of ``to_map(msg)``: str keys, bin type for bytes, ``_v`` last.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Annotated, Any, ClassVar, TypeVar

import msgpack
import msgspec

from swarm.core.errors import SchemaError
from swarm.core.fields import FINITE, MISSING, FieldError, Meta, MsgpackDecoder, length, within

__all__ = ["ANGLE", "COUNT", "FINITE", "PIXEL", "POS", "SPEED", "TIME", "Float", "Schema", "decode", "encode",
           "length", "pack", "to_map", "within"]

DEFAULT_MAX_BYTES = 64 * 1024
INT64_MAX = 2**63 - 1
VERSION_FIELD = "_v"

# bounds shared by the schemas
TIME = Meta(ge=0, le=INT64_MAX, description="ns since the Unix epoch")
Time = int  # ns since the Unix epoch (annotate as Annotated[Time, TIME])
ANGLE = Meta(ge=-math.pi - 1e-9, le=math.pi + 1e-9, description="radians")
COUNT = Meta(ge=0, le=INT64_MAX)
POS = Meta(ge=-1e4, le=1e4, description="metres: a position farther than 10 km is a bug, not a place")
SPEED = Meta(ge=-100.0, le=100.0, description="m/s or rad/s")
PIXEL = Meta(ge=-1e6, le=1e6, description="pixels")
Float = Annotated[float, FINITE]  # a float with no tighter bounds


class Schema:
    """Mixin for message dataclasses: version, size cap and cross-field checks."""

    VERSION: ClassVar[int] = 1
    SUPPORTED_VERSIONS: ClassVar[tuple[int, ...]] = (1,)
    MAX_BYTES: ClassVar[int] = DEFAULT_MAX_BYTES

    def check(self, key: str) -> None:
        """Cross-field validation; override to raise SchemaError."""


S = TypeVar("S", bound=Schema)


class _Version(msgspec.Struct, rename={"v": VERSION_FIELD}):
    """The one field every message has, read before the message itself."""

    v: Any = 1


_VERSION = msgspec.msgpack.Decoder(_Version)
_DECODERS: dict[type, MsgpackDecoder[Any]] = {}


def _decoder(cls: type[S]) -> MsgpackDecoder[S]:
    dec = _DECODERS.get(cls)
    if dec is None:
        dec = _DECODERS[cls] = MsgpackDecoder(cls)
    return dec


def _holds_dataclass(tp: Any) -> bool:
    """Whether a value of annotation ``tp`` may hold a dataclass (which msgpack cannot pack): a
    dataclass itself, ``Any``/``object``, or a container of one. Lists, tuples and dicts of plain
    values pack as they are (msgpack packs a tuple as it packs a list)."""
    if tp is Any or tp is object or (isinstance(tp, type) and dataclasses.is_dataclass(tp)):
        return True
    if typing.get_origin(tp) is typing.Literal:
        return False
    if isinstance(tp, (str, typing.ForwardRef)):
        return True  # unresolved: the slow, safe way
    return any(_holds_dataclass(a) for a in typing.get_args(tp) if not isinstance(a, Meta))


_PLANS: dict[type, tuple[tuple[tuple[str, bool], ...], int | None]] = {}


def _plan(cls: type) -> tuple[tuple[tuple[str, bool], ...], int | None]:
    """Per message class: each field's name and whether it needs ``_plain``, and its version (None
    for a dataclass that is not a Schema)."""
    plan = _PLANS.get(cls)
    if plan is None:
        try:
            hints = typing.get_type_hints(cls, include_extras=True)
        except (NameError, TypeError):
            hints = {}
        fields = tuple((f.name, _holds_dataclass(hints.get(f.name, Any))) for f in dataclasses.fields(cls))
        plan = _PLANS[cls] = (fields, cls.VERSION if issubclass(cls, Schema) else None)
    return plan


def to_map(msg: Any) -> dict[str, Any]:
    """The plain map of a message (nested dataclasses become maps), with its version ``_v``.

    Only the fields whose declaration may hold a dataclass are walked (``_plan``, once per class):
    encoding a pose is then a dict of its fields, several times cheaper than walking every value."""
    fields, version = _plan(type(msg))
    out = {name: (_plain(getattr(msg, name)) if walk else getattr(msg, name)) for name, walk in fields}
    if version is not None:
        out[VERSION_FIELD] = version
    return out


def _plain(value: Any) -> Any:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        fields, _ = _plan(type(value))
        return {name: (_plain(getattr(value, name)) if walk else getattr(value, name)) for name, walk in fields}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def pack(data: Any) -> bytes:
    """msgpack-encode a plain value (str keys, bin type for bytes)."""
    out: bytes = msgpack.packb(data, use_bin_type=True)
    return out


def encode(msg: Schema) -> bytes:
    """Encode a message to msgpack bytes."""
    return pack(to_map(msg))


def decode(cls: type[S], payload: bytes, key: str) -> S:
    """Decode and validate msgpack ``payload`` received on ``key`` as a ``cls``; SchemaError if it fails."""
    if len(payload) > cls.MAX_BYTES:
        raise SchemaError(key, "<payload>", f"<{len(payload)} bytes>", f"larger than {cls.MAX_BYTES} bytes")
    try:
        version = _VERSION.decode(payload).v
    except msgspec.ValidationError:  # not a map, or not msgpack at all (checked second)
        raise SchemaError(key, "<payload>", _plain_value(payload, key), "expected a map") from None
    except msgspec.DecodeError as exc:
        raise SchemaError(key, "<payload>", payload[:16], f"not valid msgpack ({exc})") from None
    if isinstance(version, bool) or not isinstance(version, int) or version not in cls.SUPPORTED_VERSIONS:
        raise SchemaError(key, VERSION_FIELD, version, f"unknown schema version (supported: {cls.SUPPORTED_VERSIONS})")
    try:
        msg = _decoder(cls).decode(payload)
    except FieldError as exc:
        p = exc.problem
        raise SchemaError(key, p.path, None if p.value is MISSING else p.value, p.reason) from None
    except msgspec.DecodeError as exc:  # e.g. a str that is not UTF-8
        raise SchemaError(key, "<payload>", payload[:16], f"not valid msgpack ({exc})") from None
    msg.check(key)
    return msg


def _plain_value(payload: bytes, key: str) -> Any:
    """The payload decoded without a schema; SchemaError if it is not msgpack."""
    try:
        return msgspec.msgpack.decode(payload)
    except msgspec.DecodeError as exc:
        raise SchemaError(key, "<payload>", payload[:16], f"not valid msgpack ({exc})") from None

