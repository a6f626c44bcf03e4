"""A bounded, thread-safe mailbox between zenoh callbacks and a daemon's own loop.

Callbacks (on zenoh's threads) only ``put``; the daemon's loop ``get``s with a timeout, so one
thread owns the daemon's state and a stop request is noticed within that timeout. When full, the
oldest item is dropped and counted: for pose and frame streams the newest value is what matters
(zenoh's RingChannel semantics, with a timeout that RingChannel.recv lacks). ``FairMailbox``
keeps one such queue per source, so one source's flood cannot push out another's items.
"""

from __future__ import annotations

import threading
from collections import deque
from typing import Generic, TypeVar

T = TypeVar("T")


class Mailbox(Generic[T]):
    def __init__(self, maxlen: int) -> None:
        if maxlen < 1:
            raise ValueError(f"mailbox size must be >= 1, got {maxlen}")
        self._items: deque[T] = deque()
        self._maxlen = maxlen
        self._cond = threading.Condition()
        self.dropped = 0

    def put(self, item: T) -> None:
        with self._cond:
            if len(self._items) >= self._maxlen:
                self._items.popleft()
                self.dropped += 1
            self._items.append(item)
            self._cond.notify()

    def get(self, timeout: float) -> T | None:
        """The oldest item, waiting up to ``timeout`` seconds; None if none came."""
        with self._cond:
            if not self._items:
                self._cond.wait(timeout)
            return self._items.popleft() if self._items else None

    def drain(self) -> list[T]:
        with self._cond:
            items = list(self._items)
            self._items.clear()
            return items

    def __len__(self) -> int:
        with self._cond:
            return len(self._items)


class FairMailbox(Generic[T]):
    """One bounded queue per source (a robot id), so a source that floods drops only its own items:
    ``put(source, item)`` drops that source's oldest when its queue holds ``per_source``, and a new
    source beyond ``max_sources`` is refused (both counted); ``drain`` takes every queue's items in
    turn (round robin), so each source gets its share of the consumer too."""

    def __init__(self, per_source: int, max_sources: int) -> None:
        if per_source < 1 or max_sources < 1:
            raise ValueError(f"mailbox sizes must be >= 1, got {per_source}, {max_sources}")
        self._queues: dict[str, deque[T]] = {}
        self._per_source = per_source
        self._max_sources = max_sources
        self._cond = threading.Condition()
        self._pending = 0
        self.dropped = 0  # items a full queue dropped (its source's oldest)
        self.refused = 0  # items from a source beyond max_sources

    def put(self, source: str, item: T) -> None:
        with self._cond:
            queue = self._queues.get(source)
            if queue is None:
                if len(self._queues) >= self._max_sources:
                    self.refused += 1
                    return
                queue = self._queues[source] = deque()
            if len(queue) >= self._per_source:
                queue.popleft()
                self.dropped += 1
                self._pending -= 1
            queue.append(item)
            self._pending += 1
            self._cond.notify()

    def wait(self, timeout: float) -> bool:
        """Until an item is there (True) or ``timeout`` seconds passed (False)."""
        with self._cond:
            if not self._pending:
                self._cond.wait(timeout)
            return self._pending > 0

    def drain(self) -> list[T]:
        """Every item, the sources' queues interleaved (each source's own in order); empty queues go."""
        with self._cond:
            queues = [q for q in self._queues.values() if q]
            out: list[T] = []
            while queues:
                queues = [q for q in queues if q]
                out.extend(q.popleft() for q in queues)
            self._queues.clear()
            self._pending = 0
            return out

    def __len__(self) -> int:
        with self._cond:
            return self._pending
