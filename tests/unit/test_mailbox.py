"""swarm.core.mailbox: bounded, drop-oldest, with a timeout on get."""

from __future__ import annotations

import threading
import time

import pytest

from swarm.core.mailbox import Mailbox


def test_fifo_order() -> None:
    box: Mailbox[int] = Mailbox(4)
    for i in range(3):
        box.put(i)
    assert len(box) == 3
    assert [box.get(0.0), box.get(0.0), box.get(0.0)] == [0, 1, 2]
    assert len(box) == 0
    assert box.dropped == 0


def test_drop_oldest_when_full_and_count() -> None:
    box: Mailbox[int] = Mailbox(3)
    for i in range(8):
        box.put(i)
    assert len(box) == 3
    assert box.dropped == 5
    assert box.drain() == [5, 6, 7]
    assert len(box) == 0
    assert box.drain() == []


def test_get_timeout_returns_none() -> None:
    box: Mailbox[str] = Mailbox(1)
    start = time.monotonic()
    assert box.get(0.02) is None
    assert time.monotonic() - start >= 0.015  # it did wait, about the timeout
    assert box.get(0.0) is None


def test_get_wakes_on_put_from_another_thread() -> None:
    box: Mailbox[str] = Mailbox(2)
    ready = threading.Event()

    def producer() -> None:
        ready.wait(5.0)
        box.put("hello")

    thread = threading.Thread(target=producer)
    thread.start()
    ready.set()
    assert box.get(5.0) == "hello"
    thread.join(5.0)
    assert not thread.is_alive()


def test_size_must_be_positive() -> None:
    with pytest.raises(ValueError, match=">= 1"):
        Mailbox(0)
