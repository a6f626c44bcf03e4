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
    expire_after: float = 300.0  # s a lost robot stays in swarm/state before it is forgotten
    max_future: float = 2.0  # s a pose's stamp may be ahead of the navigator's clock (clocks differ a little)
    max_robots: int = 1024  # robots the navigator keeps: a new id beyond is refused and counted

    def __post_init__(self) -> None:
        if self.max_robots < 1:
            raise ConfigError(f"max_robots must be >= 1, got {self.max_robots}")
        for name in ("ceiling", "announce_period", "stale_after", "expire_after", "max_future"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"{name} must be positive, got {getattr(self, name)}")
