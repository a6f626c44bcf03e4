"""What each key's MCAP channel holds: its JSON schema, and how images are shown. Pure.

A key of the contract gets the JSON schema of its message (``swarm.core.message_kinds``, made by
msgspec from the fields' declarations, named ``swarm.<Message>``), so Foxglove and Lichtblick
know its fields' types and bounds and plot them. Camera frames (``sim/camera/*``,
``sim/overhead/*``) are ``foxglove.CompressedImage`` messages (a lossless PNG, the frame's own
fields beside it), which those viewers show as images. Keys outside the contract get no schema
(their JSON still opens).
"""

from __future__ import annotations

import functools
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import msgspec

from swarm.core.errors import KeyExprError
from swarm.core.keys import Keys
from swarm.core.message_kinds import SCHEMA_BY_KIND

IMAGE_KINDS = frozenset({"sim_camera", "sim_overhead"})
COMPRESSED_IMAGE = "foxglove.CompressedImage"


@dataclass(frozen=True)
class ChannelSpec:
    """A key's channel: its kind (None outside the contract), schema name and JSON schema ("" for
    none), the field of raw pixels shown as an image, and the viewer fields added from a message."""

    kind: str | None
    schema_name: str = ""
    schema: str = ""
    image_field: str = ""
    added: Callable[[dict[str, Any]], dict[str, Any]] | None = None


def _image_fields(key: str) -> Callable[[dict[str, Any]], dict[str, Any]]:
    def added(msg: dict[str, Any]) -> dict[str, Any]:
        t = msg.get("t")
        t = t if isinstance(t, int) and t >= 0 else 0
        return {"timestamp": {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}, "frame_id": key,
                "format": "png"}
    return added


@functools.lru_cache(maxsize=64)
def message_schema(kind: str, image: bool = False) -> str:
    """The JSON schema (text) of ``kind``'s message, its definitions inlined at the root: the
    message's own fields, ``_v``, and for an image a CompressedImage's fields."""
    cls = SCHEMA_BY_KIND[kind]
    full = msgspec.json.schema(cls)
    defs = dict(full.get("$defs", {}))
    root = dict(defs.pop(cls.__name__, full))
    properties = dict(root.get("properties", {}))
    properties["_v"] = {"type": "integer", "description": "schema version"}
    if image:
        properties["timestamp"] = {"type": "object", "title": "time",
                                   "properties": {"sec": {"type": "integer", "minimum": 0},
                                                  "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}},
                                   "description": "the frame's t"}
        properties["frame_id"] = {"type": "string", "description": "the zenoh key"}
        properties["format"] = {"type": "string", "description": "image format: png (lossless)"}
        properties["data"] = {"type": "string", "contentEncoding": "base64",
                              "description": "the frame as PNG (its raw pixels on the wire)"}
    root["properties"] = properties
    if defs:
        root["$defs"] = defs
    return json.dumps(root, separators=(",", ":"))


def channel_spec(key: str, keys: Keys) -> ChannelSpec:
    """The channel of ``key`` (any key: a key outside the contract gets no schema)."""
    try:
        kind = keys.parse(key).kind
    except KeyExprError:
        return ChannelSpec(kind=None)
    if kind not in SCHEMA_BY_KIND:
        return ChannelSpec(kind=kind)
    if kind in IMAGE_KINDS:
        return ChannelSpec(kind=kind, schema_name=COMPRESSED_IMAGE, schema=message_schema(kind, image=True),
                           image_field="data", added=_image_fields(key))
    return ChannelSpec(kind=kind, schema_name=f"swarm.{SCHEMA_BY_KIND[kind].__name__}", schema=message_schema(kind))
