"""A msgpack payload as a JSON document and back, byte for byte.

``swarm record`` writes each sample as JSON (what Foxglove and Lichtblick read) and ``swarm replay``
must put back the very bytes it received, so a conversion is kept only when it is exact: the JSON
is turned back into msgpack and compared with the payload (``to_json`` returns None otherwise, and
the recorder keeps the payload as it came). Pure.

What JSON lacks, and how it is carried:
- bytes: a top-level field holding bytes becomes its base64 text, and its name is returned (a
  channel lists them, ``Restore.base64``); bytes deeper in a message are not converted;
- an image field (``Restore.png``): raw pixels (``mono8``/``bgr8`` with the message's ``width`` and
  ``height``) become a lossless PNG, base64 (a ``foxglove.CompressedImage``);
- fields added for a viewer (``Restore.added``: a CompressedImage's ``timestamp``, ``frame_id``,
  ``format``) are appended after the message's own and dropped on the way back;
- NaN and infinities have no JSON, nor do maps with keys that are not strings: such a payload is
  not converted.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import msgpack
import msgspec
import numpy as np

PNG_PARAMS = [cv2.IMWRITE_PNG_COMPRESSION, 1]  # fast; PNG is lossless at every level
CHANNELS = {"mono8": 1, "bgr8": 3}


@dataclass(frozen=True)
class Restore:
    """How a channel's JSON turns back into the payload: the base64 fields, the image field (PNG),
    the fields added for viewers."""

    base64: tuple[str, ...] = ()
    png: str = ""
    added: tuple[str, ...] = ()

    def as_metadata(self) -> dict[str, str]:
        """As MCAP channel metadata (strings): field names as JSON lists."""
        return {"base64": json.dumps(list(self.base64)), "png": self.png, "added": json.dumps(list(self.added))}

    @classmethod
    def from_metadata(cls, meta: dict[str, str]) -> Restore:
        """``as_metadata``'s inverse; ValueError for metadata that is not such."""
        def names(key: str) -> tuple[str, ...]:
            try:
                value = json.loads(meta.get(key) or "[]")
            except json.JSONDecodeError:
                raise ValueError(f"channel metadata {key!r} is not a JSON list") from None
            if not isinstance(value, list) or not all(isinstance(n, str) for n in value):
                raise ValueError(f"channel metadata {key!r} is not a list of field names")
            return tuple(value)
        return cls(base64=names("base64"), png=meta.get("png", ""), added=names("added"))


def _png(data: bytes, width: int, height: int, encoding: str) -> bytes | None:
    channels = CHANNELS.get(encoding)
    if channels is None or len(data) != width * height * channels:
        return None
    pixels = np.frombuffer(data, dtype=np.uint8).reshape((height, width) if channels == 1 else (height, width, 3))
    ok, png = cv2.imencode(".png", pixels, PNG_PARAMS)
    return bytes(png) if ok else None


def _pixels(png: bytes) -> bytes:
    image = cv2.imdecode(np.frombuffer(png, dtype=np.uint8), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise ValueError("the image field is not a PNG")
    return bytes(np.ascontiguousarray(image).tobytes())


def unpack(payload: bytes) -> Any:
    """msgpack-decoded ``payload``; ValueError when it is not msgpack."""
    try:
        return msgpack.unpackb(payload, raw=False, strict_map_key=False)
    except Exception as exc:  # msgpack raises several unrelated types for malformed input
        raise ValueError(f"not msgpack ({type(exc).__name__})") from None


Added = Callable[[dict[str, Any]], dict[str, Any]]


def to_json(payload: bytes, image_field: str = "", added: Added | None = None) -> tuple[bytes, Restore, Any] | None:
    """The JSON of msgpack ``payload``, how to restore it and the decoded value; None when no JSON
    gives the payload back exactly. ``image_field``: a field of raw pixels to store as PNG;
    ``added``: the fields for viewers to append to a map, from the map (a CompressedImage's)."""
    try:
        value = unpack(payload)
    except ValueError:
        return None
    doc = value
    names: list[str] = []
    png = ""
    extra: dict[str, Any] = {}
    if isinstance(value, dict):
        names = [k for k, v in value.items() if type(v) is bytes]
        if image_field in names:
            w, h, enc = value.get("width"), value.get("height"), value.get("encoding")
            packed = _png(value[image_field], w, h, enc) if isinstance(w, int) and isinstance(h, int) and \
                isinstance(enc, str) else None
            if packed is not None:
                names.remove(image_field)
                png = image_field
                doc = dict(value)
                doc[png] = packed
        extra = added(value) if added is not None else {}
        if extra:
            if any(k in value for k in extra):
                return None
            doc = {**doc, **extra}
    restore = Restore(base64=tuple(names), png=png, added=tuple(extra))
    try:  # bytes anywhere become base64 (only the top-level fields listed come back: else the check fails)
        text = msgspec.json.encode(doc)
        if not (names or png):
            back = from_json_value(msgspec.json.decode(text), restore)
            return (text, restore, value) if msgpack.packb(back, use_bin_type=True) == payload else None
        # Large bytes fields (frames): base64 and PNG give their bytes back by construction, so the
        # check is that the payload is msgpack's own encoding of the value (one C call) and that
        # the rest of the map survives JSON (checked on the map with those fields emptied)
        if msgpack.packb(value, use_bin_type=True) != payload:
            return None
        blobs = set(names) | ({png} if png else set())
        small = {k: (b"" if k in blobs else v) for k, v in doc.items()}
        back = from_json_value(msgspec.json.decode(msgspec.json.encode(small)),
                               Restore(restore.base64, "", restore.added))
        if png:
            back[png] = b""
    except (TypeError, OverflowError, msgspec.EncodeError):
        return None
    expected = msgpack.packb({k: (b"" if k in blobs else v) for k, v in value.items()}, use_bin_type=True)
    return (text, restore, value) if msgpack.packb(back, use_bin_type=True) == expected else None


def from_json_value(doc: Any, restore: Restore) -> Any:
    """The msgpack-ready value of a decoded JSON document (``to_json``'s inverse, before packing)."""
    if not isinstance(doc, dict):
        return doc
    out = {}
    for k, v in doc.items():
        if k in restore.added:
            continue
        if restore.png and k == restore.png and isinstance(v, str):
            out[k] = _pixels(base64.b64decode(v))
        elif k in restore.base64 and isinstance(v, str):
            out[k] = base64.b64decode(v)
        else:
            out[k] = v
    return out


def from_json(text: bytes, restore: Restore) -> bytes:
    """The msgpack payload a JSON document recorded with ``restore`` came from; ValueError if it is
    not such a document."""
    try:
        doc = msgspec.json.decode(text)
    except msgspec.DecodeError as exc:
        raise ValueError(f"not JSON: {exc}") from None
    out: bytes = msgpack.packb(from_json_value(doc, restore), use_bin_type=True)
    return out
