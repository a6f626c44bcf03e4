"""How often a queryable answers: a token bucket. Pure (time is given).

A query costs its queryable real work (``swarm/state`` over every robot, a site recognition, a
site learned, a status with its counters), and any session may send queries as fast as it likes.
So each expensive queryable answers at most ``rate`` queries per second on average, ``burst`` at
once; the rest get an error reply at once (``busy: ...``), counted, and the daemon's loop keeps its
time. Zenoh does not tell a queryable who asked (``Query.source_info`` is empty unless the querier
fills it in, and it could fill in anything), so the bucket is per queryable, not per session: a
flooder costs the others their answers, never the daemon its work.

    bucket = TokenBucket(rate=20.0, burst=10, clock=time.monotonic)
    if not bucket.take(): query.reply_err("busy: ...")
"""

from __future__ import annotations

from collections.abc import Callable


class TokenBucket:
    """``burst`` tokens, refilled at ``rate`` per second; ``take`` spends one if there is one."""

    def __init__(self, *, rate: float, burst: int, clock: Callable[[], float]) -> None:
        if not (rate > 0 and burst >= 1):
            raise ValueError(f"a token bucket needs rate > 0 and burst >= 1, got {rate}, {burst}")
        self.rate, self.burst, self.clock = rate, burst, clock
        self._tokens = float(burst)
        self._at = clock()
        self.refused = 0

    def take(self) -> bool:
        """True (and one token fewer) if a token is there now; False, counted, if not."""
        now = self.clock()
        self._tokens = min(float(self.burst), self._tokens + (now - self._at) * self.rate)
        self._at = now
        if self._tokens >= 1.0:
            self._tokens -= 1.0
            return True
        self.refused += 1
        return False
