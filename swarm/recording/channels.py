"""What each key's MCAP channel holds: its JSON schema, and how images are shown. Pure.

A key of the contract gets the JSON schema of its message (``swarm.core.message_kinds``, made by
msgspec from the fields' declarations, named ``swarm.<Message>``), so Foxglove and Lichtblick
know its fields' types and bounds and plot them. Camera frames (``sim/camera/*``,
``sim/overhead/*``) are images those viewers show, the frame's own fields beside the viewer's:
``raw`` (default) a ``foxglove.RawImage`` (the pixels as they came, base64), ``png`` a
``foxglove.CompressedImage`` (a lossless PNG: about half the bytes of a rendered frame, but
13 ms to encode a 640x480 one here, too slow for several cameras at full rate). Keys outside
the contract get no schema (their JSON still opens).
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
from swarm.recording.wire_json import CHANNELS

IMAGE_KINDS = frozenset({"sim_camera", "sim_overhead"})
COMPRESSED_IMAGE = "foxglove.CompressedImage"
RAW_IMAGE = "foxglove.RawImage"
IMAGE_MODES = ("raw", "png")


@dataclass(frozen=True)
class ChannelSpec:
    """A key's channel: its kind (None outside the contract), schema name and JSON schema ("" for
    none), the field of raw pixels shown as an image, and the viewer fields added from a message."""

    kind: str | None
    schema_name: str = ""
    schema: str = ""
    image_field: str = ""
    added: Callable[[dict[str, Any]], dict[str, Any]] | None = None


def _image_fields(key: str, mode: str) -> Callable[[dict[str, Any]], dict[str, Any]]:
    def added(msg: dict[str, Any]) -> dict[str, Any]:
        t = msg.get("t")
        t = t if isinstance(t, int) and t >= 0 else 0
        out: dict[str, Any] = {"timestamp": {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}, "frame_id": key}
        if mode == "png":
            out["format"] = "png"
        else:
            width = msg.get("width")
            out["step"] = width * CHANNELS.get(str(msg.get("encoding")), 1) if isinstance(width, int) else 0
        return out
    return added


@functools.lru_cache(maxsize=64)
def message_schema(kind: str, image: str = "") -> str:
    """The JSON schema (text) of ``kind``'s message, its definitions inlined at the root: the
    message's own fields, ``_v``, and for an image (``image``: a mode of IMAGE_MODES) the viewer's
    image fields."""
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
        if image == "png":
            properties["format"] = {"type": "string", "description": "image format: png (lossless)"}
            properties["data"] = {"type": "string", "contentEncoding": "base64",
                                  "description": "the frame as PNG (its raw pixels on the wire)"}
        else:
            properties["step"] = {"type": "integer", "minimum": 0, "description": "bytes per row"}
    root["properties"] = properties
    if defs:
        root["$defs"] = defs
    return json.dumps(root, separators=(",", ":"))


def channel_spec(key: str, keys: Keys, images: str = "raw") -> ChannelSpec:
    """The channel of ``key`` (any key: a key outside the contract gets no schema); ``images``:
    how camera frames are shown (IMAGE_MODES)."""
    try:
        kind = keys.parse(key).kind
    except KeyExprError:
        return ChannelSpec(kind=None)
    if kind not in SCHEMA_BY_KIND:
        return ChannelSpec(kind=kind)
    if kind in IMAGE_KINDS:
        if images not in IMAGE_MODES:
            raise ValueError(f"images must be one of {IMAGE_MODES}, got {images!r}")
        return ChannelSpec(kind=kind, schema_name=COMPRESSED_IMAGE if images == "png" else RAW_IMAGE,
                           schema=message_schema(kind, image=images), image_field="data" if images == "png" else "",
                           added=_image_fields(key, images))
    return ChannelSpec(kind=kind, schema_name=f"swarm.{SCHEMA_BY_KIND[kind].__name__}", schema=message_schema(kind))
