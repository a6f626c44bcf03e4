"""The robot daemon's configuration (layered by swarm.core.config: defaults, file, flags, KEY=VALUE)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Literal

from robot.behaviour import GoToParams, TourParams, WanderParams
from swarm.core.fields import Meta, at_least, positive, within

Behaviour = Literal["wander", "idle", "tour"]  # the robot's own behaviour in auto mode (robot.modes)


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
    wheel_base: Annotated[float, positive("m (SwarmBang)")] = 0.048
    v_max: Annotated[float, positive("m/s")] = 0.12
    w_max: Annotated[float, positive("rad/s")] = math.radians(86.0)
    control_period: Annotated[float, positive("s between wheel commands (the paper's update interval)")] = 0.2
    # s a velocity command holds unless repeated (motors stop within 0.5 s)
    cmd_timeout: Annotated[float, positive("s a velocity command holds unless repeated")] = 0.3
    # s without a router before the robot holds still (no one sees or stops it then); it drives on when
    # the router is back. 0: drive on regardless
    cut_off_after: Annotated[float, at_least(0.0, "s without a router before the robot holds still")] = 2.0


@dataclass(frozen=True)
class LocalizationConfig:
    method: Literal["disks", "paper"] = "disks"  # beacon locator (robot.locators)
    # s: no pose is published once the last accepted fix is older than this; a waypoint or trajectory stops then too
    max_fix_age: Annotated[float, positive("s")] = 1.0
    lost_after: float = 10.0  # s without a fix before the robot's own behaviour stops and waits for one
    # s a frame waits for an encoder reading at or after its capture (robot.frame_hold); 0: never waits
    odometry_wait: Annotated[float, within(0.0, 1.0, "s")] = 0.1
    fix_sigma_px: Annotated[float, positive("centre noise of a good fix, pixels (sets the fix covariance)")] = 0.3
    # m: in view of two beacons, a robot hands over to the other once it is this much nearer that one's
    # origin (a fix's error grows with the distance from B's origin); below it, it keeps its beacon
    # while that one verifies (robot.localizer)
    handover_margin: Annotated[float, within(0.0, 100.0, "m")] = 0.3
    trans_noise: float = 0.03  # odometry: sigma of distance, per metre driven
    rot_noise: float = 0.03  # odometry: sigma of angle, per radian turned


@dataclass(frozen=True)
class SitesConfig:
    """Place recognition from the upward camera (docs/sites.md) while the beacon is lost."""

    map: str = ""  # the sites folder (swarm sites); empty: no place recognition, no learning
    method: Literal["F", "S", "S2"] = "S2"
    threshold: Annotated[float, Meta(ge=-1.0, lt=1.0, description="T, a correlation")] = 0.6
    # D in the map's pixels; 0: 32 at 320 px wide, scaled with the map's width
    shift: Annotated[int, at_least(0)] = 0
    period: Annotated[float, positive("s between recognitions published while the beacon is lost")] = 1.0
    # frames are reduced to this width (keeping their aspect) for a new map
    width: Annotated[int, at_least(16, "pixels")] = 320
    templates: Annotated[int, at_least(1)] = 3  # per reference, when learning
    size: Annotated[int, at_least(0)] = 0  # template side in the map's pixels; 0: 64 at 320 px wide, scaled
    # per site: a confident recognition under other lighting adds one (robot.sites.adapt) up to this
    # many; 1: never (the robot keeps the references it was taught)
    max_references: Annotated[int, at_least(1)] = 4
    # a touring robot records the map's edges: the leg between the sites of consecutive tour stops
    # (robot.sites.tour_record), written to the map's folder
    record: bool = False


@dataclass(frozen=True)
class RobotConfig:
    id: str = "r1"
    camera: str = "sim"  # camera source; "sim": frames rendered by `swarm sim`
    motors: str = "sim"  # motor controller; "sim": the simulator's wheels
    camera_file: str = ""  # camera_info YAML; empty: the packaged reference camera (640x480)
    h_cam: float | None = None  # camera height (m); default: the camera file's, else 0.07
    behaviour: Behaviour = "wander"
    seed: int = 0  # seeds the wander behaviour (mixed with the id)
    report_period: float = 0.5  # s between publications of its internal state (viz, symbols); 0: never
    beacon: BeaconConfig = field(default_factory=BeaconConfig)
    drive: DriveConfig = field(default_factory=DriveConfig)
    localization: LocalizationConfig = field(default_factory=LocalizationConfig)
    wander: WanderParams = field(default_factory=WanderParams)
    goto: GoToParams = field(default_factory=GoToParams)
    tour: TourParams = field(default_factory=TourParams)
    sites: SitesConfig = field(default_factory=SitesConfig)
