"""swarm.core.beacon_epochs: which epoch a frame is of, what is kept, how a pose crosses epochs."""

from __future__ import annotations

import pytest

from swarm.core.beacon_epochs import Epoch, EpochHistory
from swarm.core.geometry import Pose2


def test_a_frame_is_of_the_epoch_projected_at_its_capture() -> None:
    h = EpochHistory()
    assert h.at(0) is None and h.latest is None
    assert h.record(Epoch(0, Pose2(1.0, 1.0, 0.0), since=None, until=None))
    assert not h.record(Epoch(0, Pose2(1.0, 1.0, 0.0)))  # the same announcement again
    assert h.record(Epoch(0, Pose2(1.0, 1.0, 0.0), until=100))  # a relocation announced
    assert h.record(Epoch(1, Pose2(2.0, 1.0, 0.5), since=150))
    assert [e.number if e else None for e in (h.at(99), h.at(100), h.at(149), h.at(150))] == [0, None, None, 1]
    assert h.latest is not None and h.latest.number == 1


def test_only_the_last_epochs_are_kept_and_older_ones_refused() -> None:
    h = EpochHistory(keep=3)
    for n in range(5):
        h.record(Epoch(n, Pose2(float(n), 0.0, 0.0), since=n * 10, until=n * 10 + 5))
    assert len(h) == 3 and h.get(1) is None and h.get(2) is not None
    assert not h.record(Epoch(0, Pose2(0.0, 0.0, 0.0)))  # too old to convert anything with
    assert h.record(Epoch(7, Pose2(7.0, 0.0, 0.0)))
    assert h.get(2) is None and h.latest is not None and h.latest.number == 7


def test_a_pose_transferred_between_epochs_is_the_same_place_in_g() -> None:
    h = EpochHistory()
    b0, b1 = Pose2(1.5, 1.5, 0.5236), Pose2(2.4, 1.1, -0.7)
    h.record(Epoch(0, b0))
    h.record(Epoch(1, b1))
    robot_in_b0 = Pose2(0.3, -0.2, 1.0)
    moved = h.transfer(0, 1)
    assert moved is not None
    in_g_before, in_g_after = b0.compose(robot_in_b0), b1.compose(moved.compose(robot_in_b0))
    assert in_g_after.as_tuple() == pytest.approx(in_g_before.as_tuple(), abs=1e-12)
    assert h.transfer(0, 5) is None


def test_a_newer_epoch_ends_the_older_ones_whatever_order_they_come_in() -> None:
    """Announcements can cross (a query's answer after a newer put): an epoch never stays open past
    the start of a newer one, so a frame of the gap between them is of neither."""
    h = EpochHistory()
    h.record(Epoch(1, Pose2(2.0, 1.0, 0.0), since=200))
    h.record(Epoch(0, Pose2(1.0, 1.0, 0.0), since=None, until=None))  # the old, open announcement, late
    assert h.get(0) is not None and h.get(0).until == 200  # type: ignore[union-attr]
    h.record(Epoch(2, Pose2(2.0, 1.0, 0.0), since=500))  # a change of size, announced ahead
    assert [e.number if e else None for e in (h.at(150), h.at(250), h.at(499), h.at(500))] == [0, 1, 1, 2]
