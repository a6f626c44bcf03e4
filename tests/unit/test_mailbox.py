"""swarm.core.mailbox: bounded, drop-oldest, with a timeout on get; the fair one per source."""

from __future__ import annotations

import threading
import time

import pytest

from swarm.core.mailbox import FairMailbox, Mailbox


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


def test_a_flooding_source_drops_only_its_own() -> None:
    box: FairMailbox[str] = FairMailbox(per_source=4, max_sources=3)
    box.put("b", "b0")
    for i in range(1000):
        box.put("a", f"a{i}")
    box.put("c", "c0")
    box.put("b", "b1")
    assert box.dropped == 996 and len(box) == 7
    # interleaved, each source's own in order; the flood kept only its newest
    assert box.drain() == ["b0", "a996", "c0", "b1", "a997", "a998", "a999"]
    assert len(box) == 0 and box.drain() == []


def test_sources_beyond_the_bound_are_refused_and_counted() -> None:
    box: FairMailbox[int] = FairMailbox(per_source=2, max_sources=2)
    for i in range(5):
        box.put(f"s{i}", i)
    assert box.refused == 3 and box.drain() == [0, 1]
    box.put("s9", 9)  # drained queues free their place
    assert box.drain() == [9]


def test_fair_wait_wakes_on_put() -> None:
    box: FairMailbox[str] = FairMailbox(per_source=2, max_sources=2)
    assert not box.wait(0.01)
    thread = threading.Thread(target=box.put, args=("a", "x"))
    thread.start()
    assert box.wait(5.0)
    thread.join(5.0)
    with pytest.raises(ValueError, match=">= 1"):
        FairMailbox(0, 1)
