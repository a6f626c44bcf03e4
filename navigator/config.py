"""The navigator daemon's configuration (layered by swarm.core.config)."""

from __future__ import annotations

from dataclasses import dataclass

from swarm.core.errors import ConfigError


@dataclass(frozen=True)
class NavigatorConfig:
    id: str = "n1"
    beacon_id: str = "b1"
    a: float = 0.45  # beacon altitude |MN|, m
    b: float = 0.30  # beacon base |JQ|, m
    r: float = 0.04  # disk radius, m
    ceiling: float = 2.70  # H, m above the floor
    beacon_pose: tuple[float, float, float] = (1.5, 1.5, 0.5236)  # B in G: X_b, Y_b, Phi_b
    announce_period: float = 1.0  # s between beacon announcements
    stale_after: float = 3.0  # s without poses before a robot with no liveliness token counts as lost

    def __post_init__(self) -> None:
        for name in ("ceiling", "announce_period", "stale_after"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
