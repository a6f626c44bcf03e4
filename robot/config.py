"""The robot daemon's configuration (layered by swarm.core.config: defaults, file, flags, KEY=VALUE)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

from robot.behaviour import GoToParams, TourParams, WanderParams
from swarm.core.errors import ConfigError


@dataclass(frozen=True)
class BeaconConfig:
    """The beacon to expect until a navigator announces it on ``beacon/{id}``."""

    id: str = "b1"
    a: float = 0.45
    b: float = 0.30
    r: float = 0.04
    ceiling: float = 2.70  # H, metres above the floor


@dataclass(frozen=True)
class DriveConfig:
    wheel_base: float = 0.048  # m (SwarmBang)
    v_max: float = 0.12  # m/s
    w_max: float = math.radians(86.0)  # rad/s
    control_period: float = 0.2  # s between wheel commands (the paper's update interval)
    cmd_timeout: float = 0.3  # s a velocity command holds unless repeated (motors stop within 0.5 s)
    cut_off_after: float = 2.0  # s without a router before the robot holds still (no one sees or stops it
    #   then); it drives on when the router is back. 0: drive on regardless

    def __post_init__(self) -> None:
        if self.cut_off_after < 0:
            raise ConfigError(f"drive.cut_off_after must be >= 0 (0: never), got {self.cut_off_after}")
        for name in ("wheel_base", "v_max", "w_max", "control_period", "cmd_timeout"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"drive.{name} must be positive, got {getattr(self, name)}")


@dataclass(frozen=True)
class LocalizationConfig:
    method: Literal["disks", "paper"] = "disks"  # beacon locator (robot.locators)
    max_fix_age: float = 1.0  # s: no pose is published once the last accepted fix is older than this;
    #   a waypoint or trajectory stops then too
    lost_after: float = 10.0  # s without a fix before the robot's own behaviour stops and waits for one
    fix_sigma_px: float = 0.3  # centre noise of a good fix, pixels (sets the fix covariance)
    trans_noise: float = 0.03  # odometry: sigma of distance, per metre driven
    rot_noise: float = 0.03  # odometry: sigma of angle, per radian turned

    def __post_init__(self) -> None:
        for name in ("max_fix_age", "fix_sigma_px"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"localization.{name} must be positive, got {getattr(self, name)}")


@dataclass(frozen=True)
class SitesConfig:
    """Place recognition from the upward camera (docs/sites.md) while the beacon is lost."""

    map: str = ""  # the sites folder (swarm sites); empty: no place recognition, no learning
    method: Literal["F", "S", "S2"] = "S2"
    threshold: float = 0.6  # T
    shift: int = 0  # D in the map's pixels; 0: 32 at 320 px wide, scaled with the map's width
    period: float = 1.0  # s between recognitions published while the beacon is lost
    width: int = 320  # frames are reduced to this width (keeping their aspect) for a new map
    templates: int = 3  # per reference, when learning
    size: int = 0  # template side in the map's pixels; 0: 64 at 320 px wide, scaled
    max_references: int = 4  # per site: a confident recognition under other lighting adds one (robot.sites.adapt)
    #   up to this many; 1: never (the robot keeps the references it was taught)

    def __post_init__(self) -> None:
        if not (self.period > 0 and self.width >= 16 and self.templates >= 1 and self.shift >= 0 and self.size >= 0
                and -1.0 <= self.threshold < 1.0 and self.max_references >= 1):
            raise ConfigError(f"sites: period > 0, width >= 16, templates >= 1, shift and size >= 0 and threshold "
                              f"in [-1, 1) required, got {self}")


@dataclass(frozen=True)
class RobotConfig:
    id: str = "r1"
    camera: str = "sim"  # camera source; "sim": frames rendered by `swarm sim`
    motors: str = "sim"  # motor controller; "sim": the simulator's wheels
    camera_file: str = ""  # camera_info YAML; empty: the packaged reference camera (640x480)
    h_cam: float | None = None  # camera height (m); default: the camera file's, else 0.07
    behaviour: Literal["wander", "idle", "tour"] = "wander"
    seed: int = 0  # seeds the wander behaviour (mixed with the id)
    report_period: float = 0.5  # s between publications of its internal state (viz, symbols); 0: never
    beacon: BeaconConfig = field(default_factory=BeaconConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)
    wander: WanderParams = field(default_factory=WanderParams)
    goto: GoToParams = field(default_factory=GoToParams)
    tour: TourParams = field(default_factory=TourParams)
    sites: SitesConfig = field(default_factory=SitesConfig)
