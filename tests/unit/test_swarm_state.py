"""navigator.swarm_state: the navigator's table of robots, and its snapshot for swarm/state."""

from __future__ import annotations

import pytest

from navigator.swarm_state import SwarmStateTable
from swarm.core.geometry import Pose2
from swarm.core.messages import SwarmState
from swarm.core.schema import decode, encode

S = 1_000_000_000
T0 = 1_700_000_000 * S


def snap(table: SwarmStateTable, now_ns: int) -> SwarmState:
    return table.snapshot(now_ns, navigator="nav1", beacon="b0", dropped={})


def test_newer_pose_replaces_older_does_not() -> None:
    table = SwarmStateTable()
    assert table.update_pose("r1", Pose2(1.0, 1.0, 0.0), T0 + 2 * S, 5, "b0")
    assert not table.update_pose("r1", Pose2(9.0, 9.0, 0.0), T0 + 1 * S, 9, "b0")  # older capture
    assert not table.update_pose("r1", Pose2(8.0, 8.0, 0.0), T0 + 2 * S, 4, "b0")  # same time, lower seq
    assert not table.update_pose("r1", Pose2(7.0, 7.0, 0.0), T0 + 2 * S, 5, "b0")  # duplicate
    s = snap(table, T0 + 2 * S).robots["r1"]
    assert (s.x, s.y, s.t, s.seq) == (1.0, 1.0, T0 + 2 * S, 5)
    assert table.update_pose("r1", Pose2(2.0, 2.0, 0.5), T0 + 2 * S, 6, "b1")  # same time, higher seq
    assert table.update_pose("r1", Pose2(3.0, 3.0, 0.5), T0 + 3 * S, 0, "b1")  # newer, seq restarted
    s = snap(table, T0 + 3 * S).robots["r1"]
    assert (s.x, s.y, s.theta, s.seq, s.beacon) == (3.0, 3.0, 0.5, 0, "b1")


def test_lost_when_liveliness_token_gone() -> None:
    table = SwarmStateTable(stale_after=3.0)
    table.set_alive("r1", True)
    table.update_pose("r1", Pose2(1.0, 2.0, 0.0), T0, 1, "b0")
    s = snap(table, T0 + S // 10).robots["r1"]
    assert s.alive and not s.lost
    table.set_alive("r1", False)
    s = snap(table, T0 + S // 10).robots["r1"]  # fresh pose, but the token went away
    assert not s.alive and s.lost
    assert (s.x, s.y) == (1.0, 2.0)  # the last pose is still served, flagged lost
    table.set_alive("r1", True)
    assert not snap(table, T0 + S // 10).robots["r1"].lost


def test_token_alive_keeps_robot_even_with_old_pose() -> None:
    table = SwarmStateTable(stale_after=3.0)
    table.set_alive("r1", True)
    table.update_pose("r1", Pose2(), T0, 1, "b0")
    s = snap(table, T0 + 60 * S).robots["r1"]
    assert not s.lost
    assert s.age == pytest.approx(60.0)


def test_lost_when_no_token_and_stale() -> None:
    table = SwarmStateTable(stale_after=3.0)
    table.update_pose("r1", Pose2(), T0, 1, "b0")
    assert not snap(table, T0 + 2 * S).robots["r1"].lost
    assert not snap(table, T0 + 3 * S).robots["r1"].lost
    assert snap(table, T0 + 3 * S + S // 2).robots["r1"].lost


def test_token_only_entry() -> None:
    table = SwarmStateTable()
    table.set_alive("r2", True)
    s = snap(table, T0).robots["r2"]
    assert (s.x, s.y, s.theta, s.t, s.age) == (None, None, None, None, None)
    assert s.alive and not s.lost
    table.set_alive("r3", False)  # a token that was never seen alive, and no pose
    assert snap(table, T0).robots["r3"].lost


def test_age_computed_at_snapshot_time() -> None:
    table = SwarmStateTable()
    table.update_pose("r1", Pose2(), T0, 1, "b0")
    assert snap(table, T0 + 3 * S // 2).robots["r1"].age == pytest.approx(1.5)
    assert snap(table, T0 + 4 * S).robots["r1"].age == pytest.approx(4.0)
    assert snap(table, T0 - S).robots["r1"].age == 0.0  # a pose stamped ahead of our clock: never negative


def test_snapshot_fields_and_wire_round_trip() -> None:
    table = SwarmStateTable()
    table.update_pose("r2", Pose2(0.5, 0.25, -1.0), T0, 3, "b0")
    table.update_pose("r1", Pose2(1.5, 1.25, 2.0), T0, 7, "b0")
    table.set_alive("r1", True)
    state = table.snapshot(T0 + S, navigator="nav1", beacon="b0", dropped={"poses": 2})
    assert list(state.robots) == ["r1", "r2"]
    assert (state.t, state.navigator, state.beacon, state.dropped) == (T0 + S, "nav1", "b0", {"poses": 2})
    assert decode(SwarmState, encode(state), "swarm/state") == state


def test_a_late_sample_is_ignored_a_clock_stepped_back_is_taken() -> None:
    table = SwarmStateTable(reset_after=1.0)
    assert table.update_pose("r1", Pose2(1.0, 0.0, 0.0), T0, 100, "b0", received_ns=T0)
    assert not table.update_pose("r1", Pose2(9.0, 0.0, 0.0), T0 - S // 10, 99, "b0", received_ns=T0 + S // 10)
    # the robot's clock stepped back 60 s (or it restarted, seq from 0): once the held pose is over
    # reset_after old, the entry follows it instead of freezing
    assert not table.update_pose("r1", Pose2(2.0, 0.0, 0.0), T0 - 60 * S, 0, "b0", received_ns=T0 + S // 2)
    assert table.update_pose("r1", Pose2(3.0, 0.0, 0.0), T0 - 59 * S, 1, "b0", received_ns=T0 + 2 * S)
    assert table.update_pose("r1", Pose2(4.0, 0.0, 0.0), T0 - 58 * S, 2, "b0", received_ns=T0 + 3 * S)
    assert snap(table, T0 + 3 * S).robots["r1"].x == 4.0


def test_lost_robots_are_forgotten_and_the_table_is_bounded() -> None:
    table = SwarmStateTable(expire_after=10.0, max_robots=2)
    table.set_alive("r1", True, T0)
    table.update_pose("r1", Pose2(), T0, 1, "b0", received_ns=T0)
    table.update_pose("r2", Pose2(), T0, 1, "b0", received_ns=T0)
    assert not table.update_pose("r3", Pose2(), T0, 1, "b0", received_ns=T0) and table.refused == 1
    table.set_alive("r1", False, T0 + S)
    assert table.expire(T0 + 5 * S) == []
    assert table.expire(T0 + 12 * S) == ["r1", "r2"]  # r1 lost 11 s ago; r2 stale (no token) since T0
    assert table.update_pose("r3", Pose2(), T0 + 12 * S, 1, "b0", received_ns=T0 + 12 * S)


def test_a_robot_handed_over_to_another_beacon_is_listed_by_that_navigator_only() -> None:
    table = SwarmStateTable()
    table.set_alive("r1", True, 0)
    assert table.update_pose("r1", Pose2(1.0, 1.0, 0.0), 10, 1, "b1", received_ns=10)
    assert table.hand_over("r1") and "r1" not in table.entries and table.handed_over == 1
    table.set_alive("r1", False, 20)  # its token goes: not this navigator's robot any more
    assert "r1" not in table.entries and not table.hand_over("r1")
    assert table.update_pose("r1", Pose2(1.1, 1.0, 0.0), 30, 2, "b1", received_ns=30)  # back under b1
    entry = table.entries["r1"]
    assert entry.alive and entry.pose == Pose2(1.1, 1.0, 0.0)
