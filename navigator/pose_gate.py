"""Which robots' poses the navigator takes as they come: a token bucket per robot key. Pure (time is given).

The navigator converts each pose on its subscriber's thread as it arrives (handing every pose to
its own loop's thread cost more than the conversion: bench/scale.py), so nothing queues in
between for a flood to fill. Instead each robot key may send at most ``rate`` poses per second on
average (``burst`` at once): a robot flooding its key loses only its own excess, refused at the
cost of a dict lookup, and the others' poses go through as before. At most ``max_keys`` keys are
kept (a new one beyond is refused and counted), so a flood of keys does not grow it.
"""

from __future__ import annotations

from collections.abc import Callable

from swarm.core.rate_limit import TokenBucket


class PoseGate:
    def __init__(self, *, rate: float, burst: int, max_keys: int, clock: Callable[[], float]) -> None:
        self.rate, self.burst, self.max_keys, self.clock = rate, burst, max_keys, clock
        self._buckets: dict[str, TokenBucket] = {}
        self.flooded = 0  # poses over a robot's rate
        self.refused_keys = 0  # poses of keys beyond max_keys

    def admit(self, key: str) -> bool:
        """Whether the pose just come on ``key`` is taken (False: refused and counted)."""
        bucket = self._buckets.get(key)
        if bucket is None:
            if len(self._buckets) >= self.max_keys:
                self.refused_keys += 1
                return False
            bucket = self._buckets[key] = TokenBucket(rate=self.rate, burst=self.burst, clock=self.clock)
        if bucket.take():
            return True
        self.flooded += 1
        return False

    def forget(self, key: str) -> None:
        """A robot the navigator forgot: its bucket goes too."""
        self._buckets.pop(key, None)
