"""The navigator daemon's configuration (layered by swarm.core.config)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Annotated

from swarm.core.fields import at_least, positive


@dataclass(frozen=True)
class NavigatorConfig:
    id: str = "n1"
    beacon_id: str = "b1"
    a: float = 0.45  # beacon altitude |MN|, m
    b: float = 0.30  # beacon base |JQ|, m
    r: float = 0.04  # disk radius, m
    ceiling: Annotated[float, positive("H, m above the floor")] = 2.70
    beacon_pose: tuple[float, float, float] = (1.5, 1.5, 0.5236)  # B in G: X_b, Y_b, Phi_b
    announce_period: Annotated[float, positive("s between beacon announcements")] = 1.0
    stale_after: Annotated[float, positive("s without poses before a robot with no token counts as lost")] = 3.0
    expire_after: Annotated[float, positive("s a lost robot stays in swarm/state before it is forgotten")] = 300.0
    # s a pose's stamp may be ahead of the navigator's clock (clocks differ a little)
    max_future: Annotated[float, positive("s a pose's stamp may be ahead of the navigator's clock")] = 2.0
    max_robots: Annotated[int, at_least(1, "robots kept: a new id beyond is refused and counted")] = 1024
