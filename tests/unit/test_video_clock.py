"""swarm observe's clock: container time stamps where a video has them (a gap is dropped frames),
frame index / fps where it has none or they go wrong."""

from __future__ import annotations

import itertools
import math

import pytest

from observer.video import VideoClock


def test_stamps_are_used_and_a_gap_spans_the_dropped_frames() -> None:
    clock = VideoClock(30.0)
    stamps = [0.0, 33.3, 66.7, 133.3, 166.7]  # the frame at 100 ms was dropped by the camera
    times = [clock.time(i, ms) for i, ms in enumerate(stamps)]
    assert times == pytest.approx([0.0, 0.0333, 0.0667, 0.1333, 0.1667], abs=1e-6)
    assert round((times[3] - times[2]) * 30) == 2 and clock.stamped == 4


def test_no_stamps_or_bad_ones_fall_back_to_the_frame_index() -> None:
    clock = VideoClock(25.0)
    assert [clock.time(i, 0.0) for i in range(3)] == pytest.approx([0.0, 0.04, 0.08])
    bad = VideoClock(10.0)
    times = [bad.time(0, 0.0), bad.time(1, 100.0), bad.time(2, math.nan), bad.time(3, 50.0), bad.time(4, 400.0)]
    assert times == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4])  # NaN and a stamp going back: by index, still increasing
    assert all(b > a for a, b in itertools.pairwise(times))
