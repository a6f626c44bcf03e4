"""The navigator daemon's configuration (layered by swarm.core.config)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Annotated, Literal

from swarm.core.fields import at_least, positive, within

Unit = Annotated[float, within(0.0, 1.0)]
Stop = tuple[float, float, float, float]  # X_b, Y_b, Phi_b (B in G: where to project) and dwell, s


@dataclass(frozen=True)
class MotionConfig:
    """A mobile navigator (``kind: sim``): a diff-drive body in the simulator that projects the beacon
    above itself and moves it along ``plan`` (navigator.relocation)."""

    kind: Literal["fixed", "sim"] = "fixed"  # fixed: the beacon stays at beacon_pose for good
    # the stops; the first is where the navigator starts (default: beacon_pose, for good)
    plan: tuple[Stop, ...] = ()
    loop: bool = False  # after the last stop, start the plan again
    # leave a stop as soon as every robot served there reports its task done (robot/{id}/task);
    # each stop's dwell is then its time-out
    wait_tasks: bool = False
    # leave a stop once the robots it served there have all gone (to other beacons) for this long, s
    # (0: never); the dwell is then its time-out. Navigators leapfrog ahead of a crossing swarm so
    leave_empty: Annotated[float, within(0.0, 3600.0, "s")] = 0.0
    notice: Annotated[float, within(0.0, 60.0, "s between a relocation's announcement and the dark")] = 1.0
    settle: Annotated[float, within(0.0, 60.0, "s standing at a stop before projecting again")] = 1.0
    move_timeout: Annotated[float, positive("s of driving before it settles where it is")] = 120.0
    speed: Annotated[float, within(0.01, 2.0, "m/s")] = 0.2
    wheel_base: Annotated[float, within(0.01, 2.0, "m")] = 0.10
    # the external fix of its body in G: "sim" (the simulator's truth plus noise) or none (odometry only)
    fix: Literal["sim", "none"] = "sim"
    fix_sigma_xy: Annotated[float, within(0.0, 1.0, "m")] = 0.003
    fix_sigma_theta: Annotated[float, within(0.0, 1.0, "rad")] = math.radians(0.2)
    fix_period: Annotated[float, within(0.01, 60.0, "s")] = 0.1
    seed: int = 0


@dataclass(frozen=True)
class ProjectorConfig:
    """Where the beacon's image goes: none (not the navigator's to switch), sim (the simulator lights
    the ceiling), or file:PATH.png (the image a real projector shows; navigator.projector)."""

    output: str = "none"
    brightness: Annotated[float, within(0.0, 1.0, "of the projector's full output")] = 1.0
    # the disks' colour (red, green, blue, each 0..1, at brightness): the file's image is in colour; a
    # grey camera (the robots', the sim's) sees its luma, 0.299 R + 0.587 G + 0.114 B of the light
    colour: tuple[Unit, Unit, Unit] = (1.0, 1.0, 1.0)
    width: Annotated[int, at_least(64, "px")] = 1920
    height: Annotated[int, at_least(64, "px")] = 1080
    pixels_per_metre: Annotated[float, positive("the projector's px per metre on the ceiling")] = 1000.0
    # s from a new image to its light on the ceiling: frames in between are of no epoch
    latency: Annotated[float, within(0.0, 5.0, "s")] = 0.1
    notice: Annotated[float, within(0.0, 60.0, "s between a change's announcement and the switch")] = 0.5
    # the projector's mount as calibrated (navigator.keystone): its lens's height and its tilt about G's
    # x and y axes; the beacon is announced where a mount so tilted puts it (0: a levelled mount)
    lens_height: Annotated[float, within(0.0, 2.0, "m above the floor")] = 0.15
    tilt_x: Annotated[float, within(-0.2, 0.2, "rad")] = 0.0
    tilt_y: Annotated[float, within(-0.2, 0.2, "rad")] = 0.0


@dataclass(frozen=True)
class AdaptiveConfig:
    """The beacon by policy (navigator.beacon_shape): the small beacon (``scale``) while a robot is
    farther than ``far`` m from B's origin, the full one once all are within ``near`` m; the
    brightness raised by ``brightness_step`` while fewer than half its robots fix at ``fix_rate``."""

    far: Annotated[float, at_least(0.0, "m (0: off)")] = 0.0
    near: Annotated[float, at_least(0.0, "m")] = 0.6
    scale: Annotated[float, within(0.2, 3.0, "of the configured beacon's size")] = 0.67
    fix_rate: Annotated[float, at_least(0.0, "fixes/s a robot should keep (0: off)")] = 0.0
    brightness_step: Annotated[float, within(0.01, 1.0, "of the projector's full output")] = 0.25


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
    # at each announcement, the robots it serves outside its beacon's effective area are sent back
    # (navigator/{id}/recall; a robot running its own wander behaviour drives back towards B)
    recall: bool = True
    stale_after: Annotated[float, positive("s without poses before a robot with no token counts as lost")] = 3.0
    expire_after: Annotated[float, positive("s a lost robot stays in swarm/state before it is forgotten")] = 300.0
    # s a pose's stamp may be ahead of the navigator's clock (clocks differ a little)
    max_future: Annotated[float, positive("s a pose's stamp may be ahead of the navigator's clock")] = 2.0
    # the robots' beacon-frame poses it subscribes to: "contract", robot/*/pose/beacon (every robot's:
    # it converts its beacon's and hands the others over); "beacon", robot/*/pose/beacon/{beacon_id}
    # (its own beacon's only, which this runtime's robots also publish: several navigators then
    # share a large swarm's load; a robot publishing the contract's key alone is not seen)
    pose_key: Literal["contract", "beacon"] = "contract"
    # s a state answer waits for the other navigators' parts (navigator.state_service)
    peer_timeout: Annotated[float, within(0.01, 10.0, "s")] = 0.5
    max_robots: Annotated[int, at_least(1, "robots kept: a new id beyond is refused and counted")] = 1024
    # a robot's poses per second taken on average (a camera's rate is 30-60): beyond, refused and counted
    max_pose_rate: Annotated[float, positive("poses/s per robot taken on average; the excess is refused")] = 120.0
    # the robots' camera file (camera_info YAML) for the effective area drawn on the observer's page
    # (default: the packaged reference camera)
    coverage_camera: str = ""
    motion: MotionConfig = field(default_factory=MotionConfig)
    projector: ProjectorConfig = field(default_factory=ProjectorConfig)
    adaptive: AdaptiveConfig = field(default_factory=AdaptiveConfig)
