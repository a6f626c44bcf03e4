"""navigator.relocation on a fake clock: the phases of a plan, their timings, a move that times out."""

from __future__ import annotations

from navigator.relocation import Phase, Relocation, RelocationParams, Stop
from swarm.core.geometry import Pose2

A, B, C = Stop(Pose2(1.0, 1.0, 0.0), 5.0), Stop(Pose2(2.0, 1.0, 0.0), 3.0), Stop(Pose2(3.0, 1.0, 0.0), 1.0)


def run(r: Relocation, t: float, arrived: bool = False) -> str | None:
    change = r.step(t, arrived)
    return None if change is None else change.kind


def test_a_relocation_goes_announce_dark_settle_project() -> None:
    r = Relocation([A, B], RelocationParams(notice=1.0, settle=0.5), now=0.0)
    assert r.phase is Phase.SERVING and r.projecting and r.goal is None
    assert run(r, 4.9) is None
    assert run(r, 5.0) == "announce" and r.phase is Phase.ANNOUNCED and r.projecting and r.until == 6.0
    assert run(r, 5.9) is None
    assert run(r, 6.0) == "dark" and r.phase is Phase.MOVING and not r.projecting and r.goal == B
    assert run(r, 30.0) is None  # driving, not there yet
    assert run(r, 31.0, arrived=True) == "settle" and r.phase is Phase.SETTLING and r.goal is None
    assert run(r, 31.4) is None
    assert run(r, 31.5) == "project" and r.phase is Phase.DONE and r.projecting
    assert run(r, 1000.0) is None  # the last stop: serving there for good


def test_a_move_that_takes_too_long_settles_where_it_is() -> None:
    r = Relocation([A, B], RelocationParams(notice=0.0, settle=0.0, move_timeout=10.0), now=0.0)
    assert run(r, 5.0) == "announce"
    assert run(r, 5.0) == "dark"
    change = r.step(15.0, False)
    assert change is not None and change.kind == "settle" and change.timed_out


def stops_driven_to(r: Relocation, seconds: int = 40) -> list[int]:
    """The stops a plan drives to over ``seconds`` of 1 s steps, arriving at once."""
    visited = []
    for t in range(1, seconds + 1):
        change = r.step(float(t), arrived=True)
        if change is not None and change.kind == "dark":
            visited.append(r.index)
    return visited


def test_a_looping_plan_goes_round_and_a_single_stop_never_moves() -> None:
    r = Relocation([A, B, C], RelocationParams(notice=0.0, settle=0.0, loop=True), now=0.0)
    assert stops_driven_to(r)[:4] == [1, 2, 0, 1]
    still = Relocation([A], RelocationParams(), now=0.0)
    assert still.phase is Phase.DONE and run(still, 1e6) is None


def test_a_plan_taken_where_it_stands_loops_over_its_own_stops_only() -> None:
    here = Stop(Pose2(0.0, 0.0, 0.0), 0.0)
    r = Relocation([here, B, C], RelocationParams(notice=0.0, settle=0.0, loop=True), now=0.0, wrap_to=1)
    assert stops_driven_to(r)[:4] == [1, 2, 1, 2]


def test_waiting_for_tasks_leaves_a_stop_once_they_are_done_and_the_dwell_is_the_time_out() -> None:
    r = Relocation([A, B], RelocationParams(notice=1.0, settle=0.5, wait_tasks=True), now=0.0)
    assert r.step(1.0, tasks_done=False) is None
    change = r.step(2.0, tasks_done=True)  # before A's 5 s dwell
    assert change is not None and change.kind == "announce" and change.tasks_done and r.until == 3.0
    timed_out = Relocation([A, B], RelocationParams(wait_tasks=True), now=0.0)
    change = timed_out.step(5.0, tasks_done=False)  # the dwell, tasks or not
    assert change is not None and change.kind == "announce" and not change.tasks_done
    deaf = Relocation([A, B], RelocationParams(wait_tasks=False), now=0.0)
    assert deaf.step(2.0, tasks_done=True) is None  # without wait_tasks, reports change nothing


def test_leaving_when_empty_waits_for_robots_to_come_then_go_for_the_hold_time() -> None:
    long = Stop(Pose2(1.0, 1.0, 0.0), 100.0)
    r = Relocation([long, B], RelocationParams(notice=1.0, leave_empty=2.0), now=0.0)
    assert r.step(1.0, served=0) is None and r.step(10.0, served=0) is None  # nobody came yet: it stays
    assert r.step(11.0, served=2) is None
    assert r.step(12.0, served=0) is None  # gone for 0 s
    assert r.step(13.0, served=1) is None  # one back (a robot in the overlap): the hold starts again
    assert r.step(14.0, served=0) is None and r.step(15.9, served=0) is None
    change = r.step(16.0, served=0)
    assert change is not None and change.kind == "announce" and change.early == "empty" and not change.tasks_done
    assert "gone" in change.why


def test_leaving_when_empty_is_off_by_default_and_unknown_counts_change_nothing() -> None:
    long = Stop(Pose2(1.0, 1.0, 0.0), 100.0)
    off = Relocation([long, B], RelocationParams(), now=0.0)
    assert off.step(1.0, served=3) is None and off.step(50.0, served=0) is None
    on = Relocation([long, B], RelocationParams(leave_empty=1.0), now=0.0)
    assert on.step(1.0, served=3) is None and on.step(2.0, served=None) is None and on.step(5.0) is None
    change = on.step(100.0, served=None)  # the dwell is the time-out
    assert change is not None and change.early == "" and change.why == "its dwell is over"


def test_the_served_record_starts_again_at_each_stop() -> None:
    p = RelocationParams(notice=0.0, settle=0.0, leave_empty=1.0)
    r = Relocation([Stop(Pose2(0.0, 0.0, 0.0), 100.0), Stop(Pose2(5.0, 0.0, 0.0), 100.0), C], p, now=0.0)
    r.step(1.0, served=1)
    assert r.step(2.0, served=0) is None
    assert r.step(3.0, served=0) is not None  # left the first stop, empty
    assert r.step(3.0) is not None and r.step(4.0, arrived=True) is not None  # dark, settle
    assert r.step(4.0) is not None and r.phase is Phase.SERVING  # projecting at the second stop
    assert r.step(10.0, served=0) is None and r.step(20.0, served=0) is None  # nobody served here yet
