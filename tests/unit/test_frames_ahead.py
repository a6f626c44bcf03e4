"""FramesAhead: every frame in order with its own time stamp, errors raised at the consumer, an
early exit stops the reader."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from observer.frames_ahead import POS_MSEC, FramesAhead


class Capture:
    """A capture of ``n`` frames (frame i filled with i) whose time stamp follows the frame read;
    ``fail_at``: the read that raises."""

    def __init__(self, n: int, fail_at: int | None = None) -> None:
        self.n, self.fail_at, self.i = n, fail_at, 0
        self.reads = 0
        self.reader: set[str] = set()

    def read(self) -> tuple[bool, np.ndarray | None]:
        self.reader.add(threading.current_thread().name)
        self.reads += 1
        if self.fail_at is not None and self.i == self.fail_at:
            raise OSError("corrupt packet")
        if self.i >= self.n:
            return False, None
        frame = np.full((2, 2, 3), self.i, dtype=np.uint8)
        self.i += 1
        return True, frame

    def get(self, prop: int) -> float:
        assert prop == POS_MSEC
        return 40.0 * (self.i - 1)


def test_every_frame_in_order_with_its_own_stamp() -> None:
    cap = Capture(50)
    with FramesAhead(cap, depth=2) as frames:
        got = [(int(f[0, 0, 0]), pos) for f, pos in frames]
    assert got == [(i, 40.0 * i) for i in range(50)]
    assert cap.reader == {"frames-ahead"}  # decoded on the reader thread, not the consumer's


def test_a_decoding_error_is_raised_in_the_consumer_after_the_frames_before_it() -> None:
    seen: list[int] = []
    with pytest.raises(OSError, match="corrupt packet"), FramesAhead(Capture(10, fail_at=6)) as frames:
        for f, _ in frames:
            seen.append(int(f[0, 0, 0]))
    assert seen == list(range(6))


def test_leaving_early_stops_the_reader_with_bounded_reads() -> None:
    cap = Capture(10_000)
    ahead = FramesAhead(cap, depth=3)
    with ahead as frames:
        for i, _ in enumerate(frames):
            if i == 4:
                break
    assert not ahead._thread.is_alive()
    assert cap.reads <= 5 + 3 + 2  # what was consumed, the queue, the one in hand and the one being put


def test_iterating_outside_the_context_is_an_error() -> None:
    with pytest.raises(RuntimeError, match="inside its `with` block"):
        next(iter(FramesAhead(Capture(3))))
    with pytest.raises(ValueError, match="depth"):
        FramesAhead(Capture(3), depth=0)
