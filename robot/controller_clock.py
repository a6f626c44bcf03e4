"""The motor controller's clock (us since its boot) mapped to the host's epoch (ns). Pure.

Each encoder reply dates one exchange: the request left at ``sent_ns`` and the reply came back at
``received_ns`` (host epoch ns), and the controller read its encoders at ``t_us`` somewhere in
between. The offset host - controller is taken as that of the recent exchange with the shortest
round trip (its midpoint is the tightest bound), and the mapped times always advance.
"""

from __future__ import annotations

from collections import deque


class ControllerClock:
    """Dates the controller's timestamps on the host's epoch, from the last ``window`` exchanges."""

    def __init__(self, window: int = 32) -> None:
        self._offsets: deque[tuple[int, int]] = deque(maxlen=window)  # (rtt ns, host ns - controller ns)
        self._last_t_us: int | None = None
        self._last_t_ns: int | None = None

    def went_back(self, t_us: int) -> bool:
        """Whether ``t_us`` is before the last timestamp dated (the controller restarted)."""
        return self._last_t_us is not None and t_us < self._last_t_us

    def date(self, t_us: int, sent_ns: int, received_ns: int) -> int:
        """``t_us`` on the host's epoch (ns), learning from this exchange; after the previous date.

        A controller clock that went back (``went_back``) forgets the offsets learned before."""
        if self.went_back(t_us):
            self._offsets.clear()
        self._last_t_us = t_us
        self._offsets.append((received_ns - sent_ns, (sent_ns + received_ns) // 2 - t_us * 1000))
        t_ns = t_us * 1000 + min(self._offsets)[1]
        if self._last_t_ns is not None and t_ns <= self._last_t_ns:
            t_ns = self._last_t_ns + 1  # the offset estimate moved; time must still advance
        self._last_t_ns = t_ns
        return t_ns
