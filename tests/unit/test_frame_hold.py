"""robot.frame_hold: a frame waits for the encoder reading that covers its capture time, bounded."""

from __future__ import annotations

import numpy as np

from robot.frame_hold import FrameHold
from swarm.core.camera_feed import Frame

IMAGE = np.zeros((2, 2), np.uint8)


def frame(t_ns: int, seq: int = 0) -> Frame:
    return Frame(image=IMAGE, t_ns=t_ns, seq=seq)


def test_a_frame_waits_for_the_reading_at_or_after_it() -> None:
    hold = FrameHold(wait=0.1)
    hold.put(frame(1_000), now=5.0)
    assert list(hold.ready(999, now=5.01)) == []  # the newest reading is older than the frame
    assert [f.t_ns for f in hold.ready(1_000, now=5.02)] == [1_000]
    assert len(hold) == 0 and hold.released_uncovered == 0


def test_it_goes_on_uncovered_after_the_wait_and_says_so() -> None:
    hold = FrameHold(wait=0.1)
    hold.put(frame(1_000), now=5.0)
    assert list(hold.ready(None, now=5.099)) == []  # no reading yet
    assert [f.t_ns for f in hold.ready(None, now=5.11)] == [1_000]
    assert hold.released_uncovered == 1


def test_frames_go_in_order_and_a_stalled_loop_drops_the_oldest() -> None:
    hold = FrameHold(wait=0.1, capacity=3)
    for i in range(5):
        hold.put(frame(1_000 + i, seq=i), now=5.0)
    assert hold.dropped == 2
    assert [f.seq for f in hold.ready(1_003, now=5.0)] == [2, 3]  # the one after the reading waits
    assert [f.seq for f in hold.ready(1_004, now=5.0)] == [4]


def test_no_wait_never_holds() -> None:
    hold = FrameHold(wait=0.0)
    hold.put(frame(1_000), now=5.0)
    assert len(list(hold.ready(None, now=5.0))) == 1
