"""Zenoh samples into an MCAP file: one channel per key, JSON where it is exact, the payload itself
where it is not (docs/recording.md).

Per sample: the key (the channel's topic), the capture time (the message's ``t``, as the MCAP
message's ``publish_time``; the receive time when it has none), the receive time (``log_time``),
the zenoh encoding (channel metadata) and the payload. A msgpack payload with an exact JSON form
(``swarm.recording.wire_json``) is stored as that JSON on a ``json`` channel with its message's JSON
schema (``swarm.recording.channels``); any other payload (not msgpack, NaN, bytes deep inside) on a
channel whose message encoding is the zenoh encoding, byte for byte. A deletion is a sample with
an empty payload on a channel marked ``sample: delete``.

For Foxglove's 3D panel each viz sample is also written as a ``foxglove.SceneUpdate`` on
``{key}/scene`` and each global pose as a ``foxglove.FrameTransform`` on ``/tf`` (protobuf, the
SDK's schemas: ``swarm.recording.foxglove_scene``), on channels marked ``derived: foxglove``,
which are not samples: the reader (replay, eval) leaves them out. ``scenes=False`` writes none.

Chunks are lz4-compressed (zstd or none on request). ``flush`` ends the chunk in progress and
flushes the file, so what a killed recorder leaves is readable up to its last flush
(``swarm.recording.run_reader``).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import IO

from mcap.writer import CompressionType, Writer

from swarm import __version__
from swarm.core.errors import SchemaError
from swarm.core.keys import Keys
from swarm.core.messages import MSGPACK
from swarm.recording.channels import ChannelSpec, channel_spec
from swarm.recording.foxglove_scene import DERIVED_KINDS, derived
from swarm.recording.wire_json import Restore, to_json

PROFILE = "swarm"
CHUNK_BYTES = 1 << 20
# lz4 by default: twice zstd's speed on camera frames here (104 against 53 MB/s in), for 1.6x the file
COMPRESSIONS = {"lz4": CompressionType.LZ4, "zstd": CompressionType.ZSTD, "none": CompressionType.NONE}


@dataclass(frozen=True, slots=True)
class Sample:
    """One zenoh sample as received: key, payload, zenoh encoding, receive time (ns since the
    Unix epoch) and whether it is a deletion."""

    key: str
    payload: bytes
    encoding: str
    received_ns: int
    delete: bool = False


class RunWriter:
    """Writes samples to ``stream`` (opened for binary writing); ``close`` writes the summary."""

    def __init__(self, stream: IO[bytes], keys: Keys, *, recorded: str = "", images: str = "raw",
                 compression: str = "lz4", chunk_bytes: int = CHUNK_BYTES, scenes: bool = True) -> None:
        self._keys = keys
        self._images = images
        self._scenes = scenes
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {', '.join(COMPRESSIONS)}, got {compression!r}")
        self._writer = Writer(stream, chunk_size=chunk_bytes, compression=COMPRESSIONS[compression])
        self._writer.start(profile=PROFILE, library=f"swarm {__version__}")
        self._writer.add_metadata("swarm.recording", {"prefix": keys.prefix, "keyexprs": recorded,
                                                      "started_ns": str(time.time_ns()), "version": __version__,
                                                      "images": images})
        self._schemas: dict[str, int] = {}
        self._channels: dict[tuple[str, str, Restore | None, bool], int] = {}
        self._specs: dict[str, ChannelSpec] = {}  # bounded by the keys seen
        self.samples = 0
        self.bytes = 0  # payload bytes received
        self.verbatim = 0  # samples kept as their payload, not as JSON
        self.derived = 0  # scene updates and frame transforms written beside the samples
        self._derived_channels: dict[str, int] = {}  # by topic: one per viz key, and /tf
        self._closed = False

    def _schema_id(self, name: str, schema: str) -> int:
        if not name:
            return 0
        sid = self._schemas.get(name)
        if sid is None:
            sid = self._writer.register_schema(name=name, encoding="jsonschema", data=schema.encode())
            self._schemas[name] = sid
        return sid

    def _channel(self, key: str, encoding: str, restore: Restore | None, delete: bool, schema: tuple[str, str]
                 ) -> int:
        ident = (key, encoding, restore, delete)
        cid = self._channels.get(ident)
        if cid is None:
            meta = {"zenoh_encoding": encoding, "sample": "delete" if delete else "put"}
            if restore is not None:
                meta.update(restore.as_metadata())
            message_encoding = "json" if restore is not None else (encoding.split(";")[0] or "application/octet-stream")
            cid = self._writer.register_channel(topic=key, message_encoding=message_encoding, metadata=meta,
                                                schema_id=self._schema_id(*schema) if restore is not None else 0)
            self._channels[ident] = cid
        return cid

    def add(self, s: Sample) -> None:
        """Write one sample."""
        spec = self._specs.get(s.key)
        if spec is None:
            spec = self._specs[s.key] = channel_spec(s.key, self._keys, self._images)
        publish = s.received_ns
        converted = None
        if not s.delete and s.encoding.split(";")[0] == MSGPACK:
            converted = to_json(s.payload, spec.image_field, spec.added)
        if converted is not None:
            data, restore, value = converted
            t = value.get("t") if isinstance(value, dict) else None
            if isinstance(t, int) and 0 <= t < 2**63:
                publish = t
            cid = self._channel(s.key, s.encoding, restore, False, (spec.schema_name, spec.schema))
        else:
            data = b"" if s.delete else s.payload
            cid = self._channel(s.key, s.encoding, None, s.delete, ("", ""))
            self.verbatim += 1
        self._writer.add_message(channel_id=cid, log_time=s.received_ns, publish_time=publish, data=data,
                                 sequence=self.samples & 0xFFFFFFFF)
        self.samples += 1
        self.bytes += len(s.payload)
        if self._scenes and converted is not None and spec.kind in DERIVED_KINDS:
            self._add_derived(s, spec)

    def _add_derived(self, s: Sample, spec: ChannelSpec) -> None:
        """The 3D panel's message for a viz sample or a global pose (a payload that is not its
        message gets none: it is recorded as it came all the same)."""
        try:
            d = derived(spec.kind, self._keys.parse(s.key).ids, s.key, s.payload)
        except SchemaError:
            return
        if d is None:
            return
        cid = self._derived_channels.get(d.topic)
        if cid is None:
            schema = type(d.message).get_schema()
            sid = self._schemas.get(schema.name)
            if sid is None:
                sid = self._schemas[schema.name] = self._writer.register_schema(
                    name=schema.name, encoding=schema.encoding, data=bytes(schema.data))
            cid = self._derived_channels[d.topic] = self._writer.register_channel(
                topic=d.topic, message_encoding=schema.encoding, schema_id=sid, metadata={"derived": "foxglove"})
        self._writer.add_message(channel_id=cid, log_time=s.received_ns, publish_time=d.t_ns, data=d.message.encode(),
                                 sequence=self.samples & 0xFFFFFFFF)
        self.derived += 1

    def flush(self) -> None:
        """End the chunk in progress and flush the file: all written so far survives a kill."""
        if not self._closed:
            self._writer.flush()

    def close(self) -> None:
        """Write the summary and footer (the file is then complete); idempotent."""
        if not self._closed:
            self._closed = True
            self._writer.finish()
