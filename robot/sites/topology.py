"""The topological map's reasoning: routes over the edges between sites, what a robot concludes
when it arrives at the end of an edge, and the edges a touring robot records. Pure.

The site-recognition paper's map is a graph: sites are nodes, edges are the behaviours that take a
robot from one site to the next (go towards, follow a wall or a corridor, ``robot.sites.model.Edge``).

- ``plan_route``: the shortest route (by the edges' measured lengths) from one site to another.
- ``arrival``: at the end of an edge the robot recognises the view. The map knows where the edge
  leads, which settles what the view alone cannot: a view the recogniser finds ambiguous or
  contested between the expected site and a look-alike is the expected site, provided the expected
  site's own templates matched. A confident answer for another site is a wrong turn (the strict
  rule gives no wrong sites, so the robot is elsewhere): the robot replans from there and never goes
  on as if it were where it should be. No match at all: the robot is not sure, and says so.
- ``record_leg``: a robot touring the building records each leg between two recognised sites
  as an edge; a leg driven again refines the edge's length (the mean of its measurements).
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass, replace
from typing import Literal

from robot.sites.model import Edge, SitesMap
from robot.sites.recognition import Recognition
from swarm.core.errors import SitesError

Outcome = Literal["reached", "resolved", "wrong-turn", "unsure"]


def plan_route(sites_map: SitesMap, start: str, goal: str) -> tuple[Edge, ...]:
    """The edges of the shortest route from site ``start`` to site ``goal`` (none when they are the
    same); SitesError when either is unknown or no route joins them. Ties: the fewest edges, then
    the order the edges were learned."""
    for name in (start, goal):
        if name not in sites_map.sites:
            raise SitesError(f"no site {name!r} in the map")
    if start == goal:
        return ()
    out: dict[str, list[tuple[int, Edge]]] = {}
    for i, e in enumerate(sites_map.edges):
        out.setdefault(e.src, []).append((i, e))
    best: dict[str, tuple[float, int]] = {start: (0.0, 0)}
    came: dict[str, Edge] = {}
    queue: list[tuple[float, int, int, str]] = [(0.0, 0, -1, start)]
    done: set[str] = set()
    while queue:
        length, hops, _, site = heapq.heappop(queue)
        if site in done:
            continue
        done.add(site)
        if site == goal:
            break
        for i, e in out.get(site, []):
            key = (length + e.length_m, hops + 1)
            if e.dst not in done and key < best.get(e.dst, (float("inf"), 0)):
                best[e.dst] = key
                came[e.dst] = e
                heapq.heappush(queue, (key[0], key[1], i, e.dst))
    if goal not in came:
        raise SitesError(f"no route from {start!r} to {goal!r} over the map's {len(sites_map.edges)} edges")
    route: list[Edge] = []
    site = goal
    while site != start:
        route.append(came[site])
        site = came[site].src
    return tuple(reversed(route))


@dataclass(frozen=True)
class Arrival:
    """What a robot concludes at the end of an edge: ``outcome``, the ``site`` it is at (None when
    unsure) and why, in one line."""

    outcome: Outcome
    site: str | None
    why: str

    @property
    def at_site(self) -> bool:
        return self.outcome in ("reached", "resolved")


def arrival(recognition: Recognition, expected: str, margin: float = 0.05) -> Arrival:
    """The robot's conclusion on arriving where an edge to ``expected`` ends (module docstring).

    ``recognition``: the strict rule's answer for the view there; ``margin``: the rule's margin,
    within which the expected site's score must come to the best score to settle an ambiguity."""
    got = recognition.site
    if got == expected:
        return Arrival("reached", expected, "recognised")
    if got is not None:
        return Arrival("wrong-turn", got, f"recognised {got}, not {expected}")
    own = recognition.scores.get(expected)
    if own is None:
        why = recognition.reason or "no site"
        return Arrival("unsure", None, f"{expected} not matched ({why})")
    top = max((s for s in recognition.scores.values() if s is not None), default=own)
    if own >= top - margin:
        return Arrival("resolved", expected, f"{expected} by the map ({recognition.reason})")
    return Arrival("unsure", None, f"{expected} {own:.2f} well below another site's {top:.2f} ({recognition.reason})")


def record_leg(sites_map: SitesMap, src: str, dst: str, behaviour: str, params: dict[str, float],
               length_m: float) -> SitesMap:
    """``sites_map`` with the leg a touring robot drove from ``src`` to ``dst``: a new edge, or the
    edge it drove again, its length the mean of all its drives (``Edge.measured`` counts them), with
    the behaviour and parameters of the latest."""
    old = next((e for e in sites_map.edges if (e.src, e.dst) == (src, dst)), None)
    runs = 0 if old is None else old.measured
    length = length_m if old is None else (old.length_m * runs + length_m) / (runs + 1)
    edge = Edge(src=src, dst=dst, behaviour=behaviour, params=tuple(sorted(params.items())), length_m=length,
                measured=runs + 1)
    if old is None:
        return sites_map.with_edge(edge)
    return replace(sites_map, edges=tuple(edge if (e.src, e.dst) == (src, dst) else e for e in sites_map.edges))
