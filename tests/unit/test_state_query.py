"""navigator.state_query: a part of the swarm's state by ids or by a region of G, and bad asks refused."""

from __future__ import annotations

import pytest

from navigator.state_query import StateQuery
from swarm.core.messages import RobotState, SwarmState

STATE = SwarmState(t=1, navigator="n1", beacon="b1", robots={
    "r1": RobotState(x=0.5, y=0.5, theta=0.0), "r2": RobotState(x=2.0, y=1.0, theta=0.0),
    "r3": RobotState(lost=True)})


def test_everything_unless_asked_for_a_part() -> None:
    assert StateQuery.parse(None, None).select(STATE) is STATE
    assert set(StateQuery.parse("r1,r3,r9", None).select(STATE).robots) == {"r1", "r3"}
    assert set(StateQuery.parse(None, "0,0,1,1").select(STATE).robots) == {"r1"}  # r3 has no pose: never within
    assert set(StateQuery.parse("r2,r3", "0,0,3,3").select(STATE).robots) == {"r2"}


@pytest.mark.parametrize(("robots", "within", "why"), [
    ("", None, "1 to 1024"), ("r1,bad id", None, "robot id"), (",".join(f"r{i}" for i in range(1025)), None, "1024"),
    (None, "0,0,1", "x0,y0,x1,y1"), (None, "0,0,nan,1", "finite"), (None, "1,0,0,1", "x0 < x1"),
])
def test_a_bad_ask_says_what_is_wrong(robots: str | None, within: str | None, why: str) -> None:
    with pytest.raises(ValueError, match=why):
        StateQuery.parse(robots, within)


def test_a_large_swarm_comes_in_pages_by_id() -> None:
    from navigator.state_query import PAGE_ROBOTS
    n = 2 * PAGE_ROBOTS + 5
    big = SwarmState(t=1, robots={f"r{i:05d}": RobotState(x=float(i % 7), y=0.5) for i in range(n)})
    first = StateQuery.parse(None, None).select(big)
    assert (first.page, first.pages, len(first.robots)) == (1, 3, PAGE_ROBOTS)
    assert min(first.robots) == "r00000"
    third = StateQuery.parse(None, None, "3").select(big)
    assert (third.page, len(third.robots), max(third.robots)) == (3, 5, f"r{n - 1:05d}")
    seen = set().union(*(StateQuery.parse(None, None, str(p)).select(big).robots for p in (1, 2, 3)))
    assert len(seen) == n  # every robot on exactly one page
    assert StateQuery.parse(None, None, "4").select(big).robots == {}  # past the last: empty
    within = StateQuery.parse(None, "0,0,0.5,1", "1").select(big)  # x in {0}: a page of the selection
    assert within.pages == 1 and len(within.robots) == len([i for i in range(n) if i % 7 == 0])
    for bad in ("0", "x", "10001"):
        with pytest.raises(ValueError, match="page="):
            StateQuery.parse(None, None, bad)
