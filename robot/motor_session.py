"""The driver's exchanges with the motor controller (docs/motor-protocol.md), with no port and no thread.

``MotorSession`` numbers each request and remembers it until its reply comes or ``reply_timeout``
passes; it parses the bytes that arrive (flushing a partial frame after ``idle_flush`` seconds of
silence) and matches each reply to its request by sequence number and type. Times are
``time.monotonic()`` seconds, passed in; the host's epoch clock (ns) stamps each request so that
its reply can date the controller's clock (``robot.controller_clock``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal

from robot.motor_protocol import Frame, FrameParser, Message, MsgType, encode

Clock = Callable[[], int]  # ns since the Unix epoch
Unmatched = Literal["late_replies", "unexpected_replies"]  # the driver's counter for a reply matching no request


@dataclass
class Pending:
    """A request awaiting its reply: its type, and when it was sent (monotonic s, epoch ns)."""

    type: MsgType
    sent_mono: float
    sent_ns: int


@dataclass(frozen=True)
class Reply:
    """A reply matched to its request: ``rtt`` the round trip, seconds."""

    message: Message
    request: Pending
    rtt: float


class MotorSession:
    """Requests numbered and awaited, replies parsed and matched; one per driver, across reconnections."""

    def __init__(self, *, reply_timeout: float, idle_flush: float, clock: Clock) -> None:
        self.reply_timeout = reply_timeout
        self.idle_flush = idle_flush
        self.clock = clock
        self.parser = FrameParser()
        self._seq = 0
        self._pending: dict[int, Pending] = {}
        self._expired: deque[int] = deque(maxlen=64)
        self._last_rx = 0.0

    def restart(self, now: float) -> None:
        """A new connection at ``now``: bytes and requests of the previous one are dropped."""
        self.parser.flush()
        self._pending.clear()
        self._last_rx = now

    def abandon(self) -> None:
        """The link is lost: no reply to the requests awaiting one will come."""
        self._pending.clear()

    def request(self, message: Message, now: float) -> bytes:
        """The frame that sends ``message`` with the next sequence number, awaited from ``now``."""
        seq = self._seq
        self._seq = (self._seq + 1) & 0xFFFF
        self._pending[seq] = Pending(message.TYPE, now, self.clock())
        return encode(message, seq)

    def frames(self, data: bytes, now: float) -> list[Frame]:
        """The frames completed by ``data`` (read at ``now``; empty: nothing arrived), with a partial
        frame flushed once nothing has arrived for ``idle_flush`` seconds."""
        if data:
            self._last_rx = now
            return self.parser.feed(data)
        if self.parser.pending and now - self._last_rx > self.idle_flush:
            return self.parser.flush()
        return []

    def match(self, frame: Frame, now: float) -> Reply | Unmatched:
        """The request ``frame`` answers (no longer awaited), or why it answers none."""
        request = self._pending.pop(frame.seq, None)
        if request is None:
            return "late_replies" if frame.seq in self._expired else "unexpected_replies"
        if request.type.reply != frame.message.TYPE:
            return "unexpected_replies"
        return Reply(frame.message, request, now - request.sent_mono)

    def expire(self, now: float) -> int:
        """Give up the requests unanswered for ``reply_timeout`` at ``now``; how many."""
        late = [s for s, p in self._pending.items() if now - p.sent_mono > self.reply_timeout]
        for seq in late:
            del self._pending[seq]
            self._expired.append(seq)
        return len(late)
