"""A recorded run read back: every sample's key, payload (the bytes received), encoding and times,
in the order they were recorded.

The file is read as a stream, record by record, so a file whose recorder was killed (no summary,
its last chunk cut) gives every sample up to its last complete chunk and says it was cut
(``RunReader.truncated``) instead of failing. A file that is not MCAP, is empty or is not there
raises RunFileError naming it.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader

from swarm.core.errors import RunFileError
from swarm.recording.wire_json import Restore, from_json

MAGIC = b"\x89MCAP0\r\n"


@dataclass(frozen=True, slots=True)
class RecordedSample:
    """A sample as recorded: ``payload`` is the bytes zenoh delivered (JSON turned back into them)."""

    key: str
    payload: bytes
    encoding: str
    delete: bool
    received_ns: int  # the MCAP log_time
    captured_ns: int  # the MCAP publish_time: the message's t, or the receive time
    sequence: int


class RunReader:
    """Iterate a recording's samples (``samples()``); ``metadata`` and ``bytes_read`` as it goes,
    ``truncated`` and ``error`` after the iteration ended."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise RunFileError(f"{self.path}: no such recording")
        with self.path.open("rb") as f:
            head = f.read(len(MAGIC))
        if not head:
            raise RunFileError(f"{self.path}: empty file, not a recording")
        if head != MAGIC:
            raise RunFileError(f"{self.path}: not an MCAP file (it does not start with the MCAP magic)")
        self.metadata: dict[str, dict[str, str]] = {}
        self.truncated = False
        self.error = ""
        self.bytes_read = 0  # how far into the file the reading is (for a progress bar)

    def samples(self, want: Callable[[str], bool] | None = None) -> Iterator[RecordedSample]:
        """Every sample in recorded order (only those on the keys ``want`` accepts, when given:
        the others are not even decompressed into payloads)."""
        restores: dict[int, Restore | None] = {}
        with self.path.open("rb") as f:
            yield from self._read(f, restores, want)

    def _read(self, f: IO[bytes], restores: dict[int, Restore | None], want: Callable[[str], bool] | None
              ) -> Iterator[RecordedSample]:
        channels: dict[int, Channel] = {}
        wanted: dict[int, bool] = {}
        try:
            for record in StreamReader(f, record_size_limit=1 << 31).records:  # in file order
                if isinstance(record, Channel):
                    channels[record.id] = record
                    # a channel derived for a viewer (foxglove's 3D panel) holds no sample
                    wanted[record.id] = "derived" not in record.metadata and (want is None or want(record.topic))
                    restores[record.id] = (Restore.from_metadata(record.metadata)
                                           if record.message_encoding == "json" else None)
                elif isinstance(record, Metadata):
                    self.metadata[record.name] = dict(record.metadata)
                elif isinstance(record, Message):
                    self.bytes_read = f.tell()
                    channel = channels.get(record.channel_id)
                    if channel is None:
                        raise McapError(f"message on unknown channel {record.channel_id}")
                    if not wanted[channel.id]:
                        continue
                    restore = restores[channel.id]
                    payload = from_json(record.data, restore) if restore is not None else record.data
                    yield RecordedSample(key=channel.topic, payload=payload,
                                         encoding=channel.metadata.get("zenoh_encoding", channel.message_encoding),
                                         delete=channel.metadata.get("sample") == "delete",
                                         received_ns=record.log_time, captured_ns=record.publish_time,
                                         sequence=record.sequence)
        except (McapError, struct.error, EOFError, ValueError) as exc:
            self.truncated = True
            self.error = f"{type(exc).__name__}: {exc}"
