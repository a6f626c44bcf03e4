"""Whether a robot reaches its router, asked of its session at most every ``period`` seconds (the
answer is used at every control tick; the question walks zenoh's transports)."""

from __future__ import annotations

import math
from collections.abc import Callable

from swarm.core.daemon import Monotonic


class RouterLink:
    """``ask()``: does the session reach a router now; None (not a client of one): always linked."""

    def __init__(self, ask: Callable[[], bool] | None, monotonic: Monotonic, period: float = 0.5) -> None:
        self.ask, self.monotonic, self.period = ask, monotonic, period
        self._answer = (True, -math.inf)  # its latest answer and when it was asked

    def __call__(self) -> bool:
        if self.ask is None:
            return True
        now = self.monotonic()
        if now - self._answer[1] >= self.period:
            self._answer = (bool(self.ask()), now)
        return self._answer[0]
