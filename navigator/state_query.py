"""What a ``state`` query asks for: a subset of robots, a region of G, or everything. Pure.

    swarm/state                          every robot
    swarm/state?robots=r1,r2             those robots (ids; at most 1024)
    swarm/state?within=0,0,2.5,3         the robots whose pose lies in that rectangle of G (x0,y0,x1,y1, m)
    swarm/state?page=2                   the second page of the robots (by id)

Both filters may be given (the robots of the list within the rectangle). An answer holds at most
``PAGE_ROBOTS`` robots, sorted by id (about 0.2 MB: under every receiver's 1 MiB message size,
``swarm.core.session``), with ``page`` and ``pages``; ``?page=N`` asks for the N-th of the robots
selected. A parameter that is not one of these forms raises ``ValueError`` with the reason, which
the navigator sends back as its error reply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from swarm.core.errors import KeyExprError
from swarm.core.keys import check_id
from swarm.core.messages import RobotState, SwarmState

MAX_IDS = 1024
PAGE_ROBOTS = 1000


@dataclass(frozen=True)
class StateQuery:
    robots: frozenset[str] | None = None  # None: every robot
    within: tuple[float, float, float, float] | None = None  # x0, y0, x1, y1 in G
    page: int = 1

    @staticmethod
    def parse(robots: str | None, within: str | None, page: str | None = None) -> StateQuery:
        ids = None
        if robots is not None:
            parts = [p for p in robots.split(",") if p]
            if not parts or len(parts) > MAX_IDS:
                raise ValueError(f"robots= must list 1 to {MAX_IDS} robot ids, comma-separated")
            for p in parts:
                try:
                    check_id(p, "robot id")
                except KeyExprError as exc:
                    raise ValueError(f"robots=: {exc}") from None
            ids = frozenset(parts)
        box = None
        if within is not None:
            try:
                x0, y0, x1, y1 = (float(v) for v in within.split(","))
            except ValueError:
                raise ValueError(f"within= must be x0,y0,x1,y1 in metres, got {within!r}") from None
            if not all(math.isfinite(v) for v in (x0, y0, x1, y1)) or x1 <= x0 or y1 <= y0:
                raise ValueError(f"within= must be a finite rectangle with x0 < x1 and y0 < y1, got {within!r}")
            box = (x0, y0, x1, y1)
        number = 1
        if page is not None:
            try:
                number = int(page)
            except ValueError:
                raise ValueError(f"page= must be a page number from 1, got {page!r}") from None
            if not 1 <= number <= 10000:
                raise ValueError(f"page= must be a page number from 1 to 10000, got {page!r}")
        return StateQuery(ids, box, number)

    def select(self, state: SwarmState) -> SwarmState:
        """``state`` with only the robots asked for (a robot with no pose is never within a region),
        the page asked for of them (an empty page past the last)."""
        kept = state.robots if self.robots is None and self.within is None else self._filtered(state)
        pages = max(1, -(-len(kept) // PAGE_ROBOTS))
        if pages == 1 and self.page == 1:
            return state if kept is state.robots else replace(state, robots=kept)
        ids = sorted(kept)[(self.page - 1) * PAGE_ROBOTS: self.page * PAGE_ROBOTS]
        return replace(state, robots={rid: kept[rid] for rid in ids}, page=self.page, pages=pages)

    def _filtered(self, state: SwarmState) -> dict[str, RobotState]:
        kept = {}
        for rid, r in state.robots.items():
            if self.robots is not None and rid not in self.robots:
                continue
            if self.within is not None:
                x0, y0, x1, y1 = self.within
                if r.x is None or r.y is None or not (x0 <= r.x <= x1 and y0 <= r.y <= y1):
                    continue
            kept[rid] = r
        return kept
