"""navigator.state_merge: the whole swarm from each navigator's own part, every robot once."""

from __future__ import annotations

from navigator.state_merge import merge_parts
from swarm.core.messages import RobotState, SwarmState

T = 1_800_000_000 * 10**9


def robot(t_s: float, *, lost: bool = False, x: float = 1.0, navigator: str | None = None) -> RobotState:
    return RobotState(x=x, y=2.0, theta=0.0, t=T + int(t_s * 1e9), age=0.1, lost=lost, alive=not lost, beacon="b",
                      seq=1, fix_age=0.2, navigator=navigator)


def part(navigator: str, at_s: float, **robots: RobotState) -> SwarmState:
    return SwarmState(t=T + int(at_s * 1e9), navigator=navigator, beacon=f"b{navigator[1:]}", robots=robots)


def test_each_robot_is_listed_once_under_its_navigator_and_sorted() -> None:
    own = part("n1", 10.0, r3=robot(9.9), r1=robot(9.9))
    merged = merge_parts(own, [part("n2", 10.0, r2=robot(9.9)), part("n3", 10.0, r4=robot(9.9))])
    assert list(merged.robots) == ["r1", "r2", "r3", "r4"]
    assert [r.navigator for r in merged.robots.values()] == ["n1", "n2", "n1", "n3"]
    assert merged.navigator == "n1" and merged.t == own.t


def test_a_robot_handed_over_is_the_fresh_navigators_and_its_own_answer_is_ignored() -> None:
    own = part("n1", 10.0, r1=robot(5.0, lost=True, x=1.0))  # it left n1's beacon: lost there
    merged = merge_parts(own, [part("n2", 10.0, r1=robot(9.9, x=2.5)), part("n1", 10.0, r1=robot(0.0, x=9.0))])
    assert merged.robots["r1"].navigator == "n2" and merged.robots["r1"].x == 2.5
    both_fresh = merge_parts(part("n1", 10.0, r1=robot(9.8, x=1.0)), [part("n2", 10.0, r1=robot(9.9, x=2.5))])
    assert both_fresh.robots["r1"].x == 2.5  # the newer pose
    fresh_here = merge_parts(part("n1", 10.0, r1=robot(9.0, x=1.0)), [part("n2", 10.0, r1=robot(9.9, lost=True))])
    assert fresh_here.robots["r1"].navigator == "n1"  # fresh beats lost, however new


def test_a_part_answered_earlier_is_aged_to_this_answer_and_says_only_its_own_robots() -> None:
    own = part("n1", 10.0)
    merged = merge_parts(own, [part("n2", 9.5, r2=robot(9.4), r9=robot(9.4, navigator="n3"))])
    r2 = merged.robots["r2"]
    assert r2.age is not None and abs(r2.age - 0.6) < 1e-9 and r2.fix_age is not None and abs(r2.fix_age - 0.7) < 1e-9
    assert "r9" not in merged.robots  # n2 may not speak for n3's robots
