"""swarm.core.rate_limit: a token bucket on an injected clock."""

from __future__ import annotations

import pytest

from swarm.core.rate_limit import TokenBucket


class Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_burst_then_the_rate() -> None:
    clock = Clock()
    bucket = TokenBucket(rate=2.0, burst=3, clock=clock)
    assert [bucket.take() for _ in range(4)] == [True, True, True, False]
    clock.t += 0.4  # 0.8 of a token
    assert not bucket.take()
    clock.t += 0.1
    assert bucket.take() and not bucket.take()
    clock.t += 100.0  # idle: it fills to the burst, not beyond
    assert sum(bucket.take() for _ in range(10)) == 3
    assert bucket.refused == 3 + 7


def test_nonsense_limits_are_refused() -> None:
    for rate, burst in ((0.0, 1), (-1.0, 1), (1.0, 0)):
        with pytest.raises(ValueError, match="token bucket"):
            TokenBucket(rate=rate, burst=burst, clock=Clock())
