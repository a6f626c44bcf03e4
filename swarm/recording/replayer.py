"""``swarm replay``'s loop: a recording's samples put back on zenoh with their original timing.

Each sample is put at its receive time relative to the first one, divided by ``rate`` (0: as fast
as zenoh takes them), on its key, with its encoding and its very bytes; a deletion is a delete.
Puts block rather than drop when the network is congested (a replay should lose nothing). Only
keys intersecting one of ``keyexprs`` are replayed, when given.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import zenoh

from swarm.recording.run_reader import RunReader


@dataclass(frozen=True)
class ReplayStats:
    samples: int
    skipped: int  # not on the keys asked for
    loops: int
    truncated: bool
    seconds: float

    def line(self) -> str:
        cut = ", the file was cut (recorder killed?): replayed up to its last complete chunk" if self.truncated else ""
        return f"replayed {self.samples} samples ({self.skipped} on other keys), {self.loops} pass(es), " \
               f"{self.seconds:.1f} s{cut}"


def replay(session: zenoh.Session, reader: RunReader, stop: threading.Event, *, rate: float = 1.0,
           keyexprs: Sequence[str] = (), loop: bool = False,
           progress: Callable[[ReplayStats], None] | None = None, progress_s: float = 1.0) -> ReplayStats:
    """Replay ``reader``'s samples until the end (or, with ``loop``, until ``stop``); the stats."""
    wanted = [zenoh.KeyExpr(k) for k in keyexprs]
    publishers: dict[tuple[str, str], zenoh.Publisher] = {}
    chosen: dict[str, bool] = {}
    samples = skipped = loops = 0
    start = time.monotonic()
    next_report = start
    truncated = False

    def stats() -> ReplayStats:
        return ReplayStats(samples, skipped, loops, truncated, time.monotonic() - start)

    try:
        while not stop.is_set():
            t0: int | None = None
            pass_start = time.monotonic()
            for s in reader.samples():
                if stop.is_set():
                    break
                keep = chosen.get(s.key)
                if keep is None:
                    keep = chosen[s.key] = not wanted or any(zenoh.KeyExpr(s.key).intersects(w) for w in wanted)
                if not keep:
                    skipped += 1
                    continue
                if t0 is None:
                    t0 = s.received_ns
                if rate > 0:
                    due = pass_start + (s.received_ns - t0) / 1e9 / rate
                    wait = due - time.monotonic()
                    if wait > 0 and stop.wait(wait):
                        break
                if s.delete:
                    session.delete(s.key)
                else:
                    pub = publishers.get((s.key, s.encoding))
                    if pub is None:
                        pub = session.declare_publisher(s.key, encoding=zenoh.Encoding(s.encoding),
                                                        congestion_control=zenoh.CongestionControl.BLOCK)
                        publishers[(s.key, s.encoding)] = pub
                    pub.put(s.payload)
                samples += 1
                if progress is not None and time.monotonic() >= next_report:
                    progress(stats())
                    next_report = time.monotonic() + progress_s
            truncated = truncated or reader.truncated
            loops += 1
            if not loop or samples == 0:
                break
    finally:
        for pub in publishers.values():
            pub.undeclare()
    return stats()
