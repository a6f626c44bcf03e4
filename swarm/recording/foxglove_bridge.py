"""The swarm live in Foxglove: zenoh samples onto a Foxglove WebSocket server (foxglove-sdk).

Each key becomes a channel when its first sample comes (its topic the key, JSON with the same
schema and the same image messages as ``swarm record`` writes: ``swarm.recording.channels``), so
the Foxglove app shows and plots the swarm as it runs, exactly as it opens a recording. zenoh's
callbacks only post to a bounded mailbox (the oldest dropped and counted when the bridge cannot
keep up); the bridge's loop converts and logs, and converts nothing on a channel no client
subscribes to. A payload with no JSON form is skipped and counted.

Beside them, for the 3D panel (``swarm.recording.foxglove_scene``): each viz key's WKT as
``foxglove.SceneUpdate`` on ``{key}/scene``, and the robots' global poses as the
``foxglove.FrameTransform`` from ``G`` to each robot on ``/tf``.
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass, field

import foxglove
import foxglove.channels
import zenoh

from swarm.core.errors import SchemaError
from swarm.core.keys import Keys
from swarm.core.mailbox import Mailbox
from swarm.core.messages import MSGPACK
from swarm.recording.channels import ChannelSpec, channel_spec
from swarm.recording.foxglove_scene import DERIVED_KINDS, VIZ_KINDS, derived, derived_topic
from swarm.recording.run_writer import Sample
from swarm.recording.wire_json import to_json

QUEUE = 20_000
MAX_CHANNELS = 4096  # keys beyond are not bridged (counted): a flood of keys must not grow it


@dataclass
class BridgeCounts:
    samples: int = 0
    logged: int = 0
    skipped: int = 0  # no JSON form (not msgpack, NaN, ...), or a deletion
    refused_keys: int = 0
    dropped: int = 0
    scene_items_skipped: int = 0  # viz items whose WKT does not parse
    channels: dict[str, int] = field(default_factory=dict)


class FoxgloveBridge:
    """Logs samples to ``context``'s channels (one per key); ``run`` drains the mailbox until ``stop``."""

    def __init__(self, keys: Keys, context: foxglove.Context, images: str = "raw") -> None:
        self.keys = keys
        self.context = context
        self.images = images
        self.box: Mailbox[Sample] = Mailbox(QUEUE)
        self.counts = BridgeCounts()
        self._channels: dict[str, foxglove.Channel] = {}
        self._specs: dict[str, ChannelSpec] = {}
        # the 3D panel's channels, by topic ({key}/scene, /tf): as many as viz keys, and one
        self._derived: dict[str, foxglove.channels.SceneUpdateChannel | foxglove.channels.FrameTransformChannel] = {}

    def on_sample(self, s: zenoh.Sample) -> None:
        """zenoh's callback: post only."""
        self.box.put(Sample(key=str(s.key_expr), payload=s.payload.to_bytes(), encoding=str(s.encoding),
                            received_ns=time.time_ns(), delete=s.kind == zenoh.SampleKind.DELETE))

    def _channel(self, key: str) -> foxglove.Channel | None:
        channel = self._channels.get(key)
        if channel is None:
            if len(self._channels) >= MAX_CHANNELS:
                self.counts.refused_keys += 1
                return None
            spec = self._specs[key] = channel_spec(key, self.keys, self.images)
            schema = foxglove.Schema(name=spec.schema_name, encoding="jsonschema", data=spec.schema.encode()) \
                if spec.schema else None
            channel = self._channels[key] = foxglove.Channel(key, schema=schema, message_encoding="json",
                                                             context=self.context)
        return channel

    def log(self, s: Sample) -> None:
        """One sample onto its key's channel (made on the first)."""
        self.counts.samples += 1
        if s.delete or s.encoding.split(";")[0] != MSGPACK:
            self.counts.skipped += 1
            return
        channel = self._channel(s.key)
        if channel is None:
            return
        spec = self._specs[s.key]
        if spec.kind in DERIVED_KINDS:
            self._log_derived(s, spec)
        if not channel.has_sinks():
            return
        converted = to_json(s.payload, spec.image_field, spec.added)
        if converted is None:
            self.counts.skipped += 1
            return
        text, _, value = converted
        t = value.get("t") if isinstance(value, dict) else None
        channel.log(text, log_time=t if isinstance(t, int) and 0 <= t < 2**63 else s.received_ns)
        self.counts.logged += 1
        self.counts.channels[s.key] = self.counts.channels.get(s.key, 0) + 1

    def _log_derived(self, s: Sample, spec: ChannelSpec) -> None:
        """A viz key's scene update, or a global pose's frame transform (channels made on first use,
        nothing decoded for a channel no client subscribes to)."""
        topic = derived_topic(spec.kind, s.key)
        if topic is None:
            return
        channel = self._derived.get(topic)
        if channel is None:
            make = foxglove.channels.SceneUpdateChannel if spec.kind in VIZ_KINDS \
                else foxglove.channels.FrameTransformChannel
            channel = self._derived[topic] = make(topic, context=self.context)
        if not channel.has_sinks():
            return
        try:
            d = derived(spec.kind, self.keys.parse(s.key).ids, s.key, s.payload)
        except SchemaError:
            self.counts.skipped += 1
            return
        if d is not None:
            self.counts.scene_items_skipped += d.items_skipped
            channel.log(d.message, log_time=d.t_ns)  # type: ignore[arg-type]

    def run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            sample = self.box.get(0.1)
            while sample is not None:
                self.log(sample)
                sample = self.box.get(0.0) if len(self.box) else None
            self.counts.dropped = self.box.dropped

    def close(self) -> None:
        for channel in self._channels.values():
            channel.close()
        for extra in self._derived.values():
            extra.close()
        self._channels.clear()
        self._derived.clear()
