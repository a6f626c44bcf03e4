"""Where the robot is in the beacon frame B: verified beacon fixes fused with wheel odometry, and how fresh.

Pure: frames, encoder readings and beacon announcements in, ``PoseBeacon`` messages out; no zenoh.
Time comes from the frames' capture stamps and the injected ``clock`` (ns since the Unix epoch, the
stamps' clock), so a test drives freshness with a fake clock.

Each frame's fix is carried forward by odometry from the frame's exposure to now and fused in an
extended Kalman filter (``robot.pose_filter``); the pose published for the frame is the filter's
carried back to the exposure. A pose is published only while the last fix is younger than
``localization.max_fix_age``: never a stale pose.

A mobile navigator's beacon has epochs (``swarm.core.beacon_epochs``): a frame is located only if
the beacon was projected at its capture time (not while it is dark and moving), every pose carries
the epoch of the frame B it is in, and when frames of a new epoch come the filter is re-expressed
in the new B through both epochs' announced poses in G, so the robot's pose holds across a move.
"""

from __future__ import annotations

import math
import time
from collections import Counter, deque
from typing import Any

import numpy as np

from robot.beacon_locator import BeaconFix, NoBeacon
from robot.config import RobotConfig
from robot.hardware import EncoderReading
from robot.locators import Locator, make_locator
from robot.odometry import Odometry
from robot.pose_filter import FilterParams, PoseFilter, fix_covariance
from swarm.core.beacon import BeaconGeometry
from swarm.core.beacon_epochs import Epoch, EpochHistory
from swarm.core.camera import UpwardCamera
from swarm.core.camera_feed import Frame
from swarm.core.daemon import WallClock
from swarm.core.errors import CommandRefused
from swarm.core.geometry import Pose2
from swarm.core.messages import Beacon, Command, PoseBeacon

MAX_BEACONS = 8  # beacons a robot keeps announcements of: a building's worth, and bounded


class Localizer:
    """Fixes, odometry, the filter and freshness of one robot; ``counters`` may be shared with its daemon."""

    def __init__(self, *, config: RobotConfig, upward: UpwardCamera, clock: WallClock = time.time_ns,
                 counters: Counter[str] | None = None) -> None:
        self.config = config
        self.loc = config.localization
        self.upward = upward
        self.clock = clock
        self.counters: Counter[str] = Counter() if counters is None else counters
        b = config.beacon
        self.beacon_id = b.id  # the beacon whose frame B the filter is in (at first: the configured one)
        self.beacons: dict[str, EpochHistory] = {b.id: EpochHistory()}  # announcements, per beacon id
        self.epoch = 0  # the epoch whose frame B the filter is in
        self.geometry = BeaconGeometry(b.a, b.b, b.r)
        self.ceiling = b.ceiling
        self.locator: Locator = make_locator(self.loc.method, camera=upward, geometry=self.geometry,
                                             ceiling_height=self.ceiling)
        self._locators: dict[tuple[BeaconGeometry, float], Locator] = {(self.geometry, self.ceiling): self.locator}
        self.odometry = Odometry(wheel_base=config.drive.wheel_base)
        self.filter = PoseFilter(FilterParams(trans_noise=self.loc.trans_noise, rot_noise=self.loc.rot_noise))
        self.filter_odom = Pose2()  # odometry pose the filter has been predicted up to
        self.last_fix_t: int | None = None  # capture time (ns) of the last accepted fix
        self.last_fix_pose: Pose2 | None = None
        self.last_quality = 0.0
        self.last_reason = ""  # why the last frame gave no fix ("" when it did)
        self.fix_times: deque[int] = deque(maxlen=64)
        self.seq = 0
        # each change of the filter's frame B since the daemon last looked: T_{B'B}, or None when the
        # filter had to start again (no way to carry a goal across)
        self.frame_changes: list[Pose2 | None] = []

    # --- inputs -----------------------------------------------------------------------------------

    def odometry_update(self, reading: EncoderReading) -> None:
        self.odometry.update(reading)

    @property
    def epochs(self) -> EpochHistory:
        """The epochs of the beacon the filter is in."""
        return self.beacons[self.beacon_id]

    def apply_beacon(self, msg: Beacon, beacon_id: str | None = None) -> bool:
        """Take a navigator's announcement of beacon ``beacon_id`` (default: the configured one); True
        when it is news and its epoch's geometry or ceiling differs from the one frames are located
        with now (it applies from that epoch's frames on, never to another's).

        Raises ConfigError or ValueError for one that cannot be used (nothing is changed).
        """
        epoch = Epoch.of(msg)
        bid = beacon_id or self.config.beacon.id
        history = self.beacons.get(bid)
        if history is None:
            if len(self.beacons) >= MAX_BEACONS:
                raise ValueError(f"beacon {bid}: this robot already knows {MAX_BEACONS} beacons")
            history = self.beacons[bid] = EpochHistory()
        news = history.record(epoch)
        return news and (epoch.geometry, epoch.ceiling) != (self.geometry, self.ceiling)

    def locator_for(self, epoch: Epoch) -> tuple[BeaconGeometry, float, Locator]:
        """The geometry, ceiling and locator ``epoch`` was projected with (locators kept per geometry)."""
        geometry = epoch.geometry or self.geometry
        ceiling = epoch.ceiling or self.ceiling
        key = (geometry, ceiling)
        locator = self._locators.get(key)
        if locator is None:
            if len(self._locators) >= 2 * MAX_BEACONS:
                self._locators.clear()
            locator = self._locators[key] = make_locator(self.loc.method, camera=self.upward, geometry=geometry,
                                                         ceiling_height=ceiling)
        return geometry, ceiling, locator

    def use_epoch_geometry(self, epoch: Epoch) -> None:
        """Locate with the geometry and ceiling ``epoch`` was projected with."""
        geometry, ceiling, locator = self.locator_for(epoch)
        if (geometry, ceiling) != (self.geometry, self.ceiling):
            self.geometry, self.ceiling, self.locator = geometry, ceiling, locator
            self.counters["geometry_changes"] += 1

    def hand_over(self, beacon_id: str, number: int) -> None:
        """A verified fix of another beacon: carry the filter into its frame B through both beacons'
        poses in G (or, without both, start again from this fix)."""
        old = self.epochs.get(self.epoch)
        new = self.beacons[beacon_id].get(number)
        new_from_old = None
        if old is not None and new is not None:
            new_from_old = new.beacon_in_global.inverse().compose(old.beacon_in_global)
            self.filter.transfer(new_from_old)
        else:
            self.filter = PoseFilter(self.filter.params)
            self.last_fix_t = None
        self.frame_changes.append(new_from_old)
        self.counters["handovers"] += 1
        self.beacon_id, self.epoch = beacon_id, number

    @property
    def beacon_in_global(self) -> Pose2 | None:
        """B in G of the filter's epoch, as its navigator announced it (None before any announcement)."""
        epoch = self.epochs.get(self.epoch)
        return None if epoch is None else epoch.beacon_in_global

    def enter_epoch(self, number: int) -> None:
        """Frames of epoch ``number`` come: carry the filter into its frame B (or, when the two
        epochs' poses in G are not both known, start again from the next fix)."""
        new_from_old = self.epochs.transfer(self.epoch, number)
        if new_from_old is not None:
            self.filter.transfer(new_from_old)
            self.counters["epochs_entered"] += 1
        else:
            self.filter = PoseFilter(self.filter.params)
            self.last_fix_t = None
            self.counters["epochs_restarted"] += 1
        self.frame_changes.append(new_from_old)
        self.epoch = number

    def locate(self, frame: Frame) -> PoseBeacon | None:
        """Locate the beacon in ``frame``, fuse the fix; the pose at the frame's time, or None when stale."""
        self.counters["frames"] += 1
        epoch = self.epochs.at(frame.t_ns)
        if epoch is not None and epoch.number != self.epoch:
            self.estimate()  # the filter up to date in the old frame, then carried into the new one
            self.enter_epoch(epoch.number)
        if epoch is not None:
            self.use_epoch_geometry(epoch)  # the frame's own epoch's: never a geometry announced after it
        others = [(bid, e) for bid, h in sorted(self.beacons.items())
                  if bid != self.beacon_id and (e := h.at(frame.t_ns)) is not None]
        latest = self.epochs.latest
        if epoch is None and latest is not None and latest.since is not None and latest.since > frame.t_ns:
            others = []  # its own beacon's next epoch is announced (a change of size): a short gap, no handover
        result: BeaconFix | NoBeacon
        if epoch is None and (len(self.epochs) or others):
            result = NoBeacon(f"the beacon is dark: between epochs (the last {latest.number if latest else 0})")
            self.counters["beacon_dark"] += 1
        else:
            result = self.locator.locate(frame.image)
        if isinstance(result, BeaconFix) and epoch is not None:
            # in view of another beacon too, and nearer its origin by the margin: that one is better
            others = self.nearer(result.robot_in_beacon, epoch, others)
        if not isinstance(result, BeaconFix) or others:
            # the beacon the filter is in is not in view (or a nearer one is): another one may be (a handover)
            for bid, other in others:
                geometry, ceiling, locator = self.locator_for(other)
                found = locator.locate(frame.image)
                if isinstance(found, BeaconFix):
                    self.estimate()
                    self.hand_over(bid, other.number)
                    self.geometry, self.ceiling, self.locator = geometry, ceiling, locator
                    result = found
                    break
        self.estimate()
        # odometry from the frame's exposure to now: fixes are carried forward by it, and the
        # published pose is carried back by it to the exposure time
        odom_at = self.odometry.pose_at(frame.t_ns) or self.odometry.pose
        since_frame = odom_at.inverse().compose(self.odometry.pose)
        fixed = False
        if isinstance(result, BeaconFix):
            self.counters["fixes"] += 1
            cov = fix_covariance(result.quality, self.footprint(), self.geometry.a, self.loc.fix_sigma_px)
            if self.filter.update(result.robot_in_beacon.compose(since_frame), cov):
                fixed = True
                self.last_fix_t = frame.t_ns
                self.last_fix_pose = result.robot_in_beacon
                self.last_quality = result.quality
                self.fix_times.append(frame.t_ns)
                self.last_reason = ""
            else:
                self.counters["fixes_refused"] += 1
                self.last_reason = "fix refused: too far from the filter's prediction"
        else:
            self.counters["no_beacon"] += 1
            self.last_reason = result.reason
        now_pose = self.filter.pose
        if now_pose is None or self.last_fix_t is None:
            return None
        age = (frame.t_ns - self.last_fix_t) * 1e-9
        if age > self.loc.max_fix_age:
            self.counters["stale_not_published"] += 1
            return None  # never a stale pose: the robot does not know where it is any more
        pose = now_pose.compose(since_frame.inverse())
        self.seq += 1
        # a predicted pose is worth less the older its last fix
        decay = 1.0 if fixed else max(0.0, 1.0 - age / self.loc.max_fix_age)
        return PoseBeacon(
            t=frame.t_ns, beacon=self.beacon_id, x=pose.x, y=pose.y, theta=pose.theta, q=self.last_quality * decay,
            seq=self.seq, cov=[float(v) for v in self.filter.P.ravel()], fix=fixed, age=age,
            rate=self.fix_rate(frame.t_ns), epoch=self.epoch,
        )

    def nearer(self, robot_in_beacon: Pose2, epoch: Epoch, others: list[tuple[str, Epoch]]) -> list[tuple[str, Epoch]]:
        """The other beacons projected now whose origins are nearer the robot than its own beacon's
        by ``localization.handover_margin``, nearest first (in G, through the announced poses)."""
        here = epoch.beacon_in_global.compose(robot_in_beacon)
        own = math.hypot(robot_in_beacon.x, robot_in_beacon.y)
        distances = [(math.hypot(here.x - e.beacon_in_global.x, here.y - e.beacon_in_global.y), bid, e)
                     for bid, e in others]
        return [(bid, e) for d, bid, e in sorted(distances, key=lambda t: t[0])
                if d + self.loc.handover_margin < own]

    # --- answers ----------------------------------------------------------------------------------

    def estimate(self) -> Pose2 | None:
        """The filter's pose of R in B now (at the latest odometry), predicted up to date."""
        delta = self.filter_odom.inverse().compose(self.odometry.pose)
        self.filter.predict(delta)
        self.filter_odom = self.odometry.pose
        return self.filter.pose

    def fix_age(self) -> float | None:
        """Seconds since the last accepted fix's capture (by ``clock``); None before the first."""
        return None if self.last_fix_t is None else (self.clock() - self.last_fix_t) * 1e-9

    def lost(self) -> bool:
        """No accepted fix for longer than ``localization.max_fix_age`` (or never)."""
        age = self.fix_age()
        return age is None or age > self.loc.max_fix_age

    def fix_rate(self, now_ns: int, window: float = 2.0) -> float:
        """Accepted fixes per second over the last ``window`` seconds."""
        return sum(1 for t in self.fix_times if now_ns - t <= window * 1e9) / window

    def footprint(self) -> float:
        """Ceiling metres per pixel near the optical axis."""
        k = self.upward.K
        return (self.ceiling - self.upward.h_cam) / float(np.sqrt(k[0, 0] * k[1, 1]))

    def goal_in_beacon(self, cmd: Command) -> tuple[float, float]:
        """A waypoint command's goal in B; CommandRefused when its frame cannot be reached from here."""
        if cmd.x is None or cmd.y is None:  # excluded by Command.check; narrows the types
            raise CommandRefused("waypoint refused: no x, y")
        if cmd.frame == "beacon":
            return (cmd.x, cmd.y)
        if cmd.frame == "robot":
            here = self.estimate()
            if here is None:
                raise CommandRefused("waypoint in the robot frame refused: not localized yet")
            # relative to the robot's pose at the command's t (an observer's click refers to the frame
            # it saw): carried back from now by odometry while its history covers t, else now
            then = self.odometry.pose_at(cmd.t)
            if then is not None:
                here = here.compose(self.odometry.pose.inverse().compose(then))
            x, y = here.apply((cmd.x, cmd.y))
            return (float(x), float(y))
        if self.beacon_in_global is None:
            raise CommandRefused("waypoint in the global frame refused: no navigator announced the beacon")
        x, y = self.beacon_in_global.inverse().apply((cmd.x, cmd.y))
        return (float(x), float(y))

    def last_fix(self) -> dict[str, Any] | None:
        """The last accepted fix as the status reports it."""
        if self.last_fix_t is None or self.last_fix_pose is None:
            return None
        now, p = self.clock(), self.last_fix_pose
        return {"t": self.last_fix_t, "x": p.x, "y": p.y, "theta": p.theta, "q": self.last_quality,
                "age": (now - self.last_fix_t) * 1e-9, "beacon": self.beacon_id, "rate": self.fix_rate(now),
                "reason": self.last_reason}
