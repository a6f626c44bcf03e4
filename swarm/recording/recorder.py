"""``swarm record``'s loop: subscribe, queue, write, flush, report.

zenoh's callbacks only stamp each sample with its receive time and post it to a bounded queue
(``QUEUE`` samples and ``QUEUE_BYTES`` of payloads; a sample beyond either is dropped and counted:
a recorder that cannot keep up says so, and never grows without bound); this loop writes them
(``RunWriter``), ends a chunk every ``flush_s`` (what a kill leaves is readable up to there) and
reports samples, bytes and drops. On stop it undeclares, writes what is queued and the summary.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import zenoh

from swarm.core.mailbox import Mailbox
from swarm.recording.run_writer import RunWriter, Sample

QUEUE = 200_000
QUEUE_BYTES = 512 * 1024 * 1024


@dataclass(frozen=True)
class RecordStats:
    samples: int
    bytes: int
    dropped: int
    verbatim: int
    seconds: float

    def line(self) -> str:
        return (f"recorded {self.samples} samples, {self.bytes / 1e6:.1f} MB, {self.dropped} dropped "
                f"({self.verbatim} kept as payload, not JSON), {self.seconds:.0f} s")


def record(session: zenoh.Session, keyexprs: Sequence[str], writer: RunWriter, stop: threading.Event, *,
           duration_s: float = 0.0, max_samples: int = 0, flush_s: float = 1.0,
           progress: Callable[[RecordStats], None] | None = None, progress_s: float = 1.0) -> RecordStats:
    """Record until ``stop``, ``duration_s`` (0: none) or ``max_samples`` (0: none); the stats."""
    box: Mailbox[Sample] = Mailbox(QUEUE)
    lock = threading.Lock()
    queued = [0, 0]  # payload bytes queued, samples refused (the queue full)

    def on_sample(s: zenoh.Sample) -> None:
        payload = s.payload.to_bytes()
        with lock:
            if queued[0] + len(payload) > QUEUE_BYTES or len(box) >= QUEUE:
                queued[1] += 1
                return
            queued[0] += len(payload)
        box.put(Sample(key=str(s.key_expr), payload=payload, encoding=str(s.encoding),
                       received_ns=time.time_ns(), delete=s.kind == zenoh.SampleKind.DELETE))

    def take(sample: Sample) -> None:
        with lock:
            queued[0] -= len(sample.payload)
        writer.add(sample)

    start = time.monotonic()
    deadline = start + duration_s if duration_s > 0 else float("inf")
    subs = [session.declare_subscriber(k, on_sample) for k in keyexprs]

    def stats() -> RecordStats:
        return RecordStats(writer.samples, writer.bytes, queued[1], writer.verbatim, time.monotonic() - start)

    try:
        next_flush = next_report = start
        while not stop.is_set() and time.monotonic() < deadline and not (max_samples and writer.samples >= max_samples):
            sample = box.get(0.05)
            while sample is not None:
                take(sample)
                if max_samples and writer.samples >= max_samples:
                    break
                sample = box.get(0.0) if len(box) else None
            now = time.monotonic()
            if now >= next_flush:
                writer.flush()
                next_flush = now + flush_s
            if progress is not None and now >= next_report:
                progress(stats())
                next_report = now + progress_s
    finally:
        for sub in subs:
            sub.undeclare()
        for sample in box.drain():
            if max_samples and writer.samples >= max_samples:
                break
            take(sample)
        writer.close()
    return stats()
