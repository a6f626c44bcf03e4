"""The whole swarm's state from every navigator's own part. Pure.

Each navigator holds only the robots whose poses are in its beacon (``robot/{id}/pose/beacon/{bid}``
is all it subscribes to), and serves them on ``navigator/{id}/served``. Its answer to ``state`` is the
whole swarm all the same (zenoh consolidates several queryables' answers on one key into one, so
each answer must be whole): its own part merged with the other navigators' parts, asked when the
query comes (navigator.state_service). A robot is listed once: a fresh entry wins over a lost one
(a robot handed over is lost where it was until that navigator forgets it), then the newer pose.
The other parts' ages are carried to this answer's time.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import replace

from swarm.core.messages import RobotState, SwarmState


def _rank(r: RobotState) -> tuple[bool, int]:
    return (not r.lost, r.t or 0)


def _aged(r: RobotState, by_s: float) -> RobotState:
    """``r`` as served ``by_s`` seconds later."""
    if by_s <= 0:
        return r
    return replace(r, age=None if r.age is None else r.age + by_s,
                   fix_age=None if r.fix_age is None else r.fix_age + by_s)


def merge_parts(own: SwarmState, parts: Iterable[SwarmState]) -> SwarmState:
    """``own`` (this navigator's robots, each with ``navigator`` set) with ``parts`` (the others',
    each robot once in the result; the others' navigators' own robots only)."""
    robots = {rid: r if r.navigator else replace(r, navigator=own.navigator) for rid, r in own.robots.items()}
    for part in parts:
        if part.navigator == own.navigator:
            continue  # its own answer (the query reaches every navigator's queryable)
        later = (own.t - part.t) * 1e-9
        for rid, theirs in part.robots.items():
            if theirs.navigator not in (None, "", part.navigator):
                continue  # a part holds its navigator's robots only: anything else is not its to say
            held = robots.get(rid)
            if held is None or _rank(theirs) > _rank(held):
                robots[rid] = _aged(replace(theirs, navigator=part.navigator), later)
    return replace(own, robots=dict(sorted(robots.items())))
