"""The robot daemon: camera -> beacon fix -> ``pose/beacon``; encoders -> ``odom``; ``cmd`` -> wheels.

One thread owns the state: zenoh callbacks only post to mailboxes, ``step()`` does the work
(tests call it directly), ``run()`` loops until stopped. Motors are commanded every
``control_period``; a velocity command holds for ``cmd_timeout`` only, and the motor controller
itself stops when commands stop, so a dead daemon never leaves its wheels turning.

While the beacon is lost (no fix for ``localization.max_fix_age``), and a sites map is configured
(``sites.map``), the robot recognizes the place it is at from its upward camera and publishes it
on ``robot/{id}/site`` every ``sites.period``; ``robot/{id}/site`` answers a query at any time and
``robot/{id}/site/learn?name=NAME`` stores the current view as site NAME (robot.site_service).

Modes: ``auto`` (the configured behaviour), ``manual`` (velocity commands), ``waypoint``
(go-to), ``stopped`` (after ``stop``, an expired velocity command or an arrival; ``resume``
returns to ``auto``).
"""

from __future__ import annotations

import logging
import os
import threading
import time
import zlib
from collections import Counter, deque
from collections.abc import Callable

import numpy as np
import zenoh

from robot.beacon_locator import BeaconFix
from robot.behaviour import Drive, Tour, Wander, go_to
from robot.config import RobotConfig
from robot.hardware import Camera, Frame, MotorController
from robot.locators import Locator, make_locator
from robot.odometry import Odometry
from robot.pose_filter import FilterParams, PoseFilter, fix_covariance
from robot.self_report import neighbours_layer, path_layer, uncertainty_layer
from robot.site_service import SiteService
from robot.trajectories import TrajectoryRunner, plan
from robot.viz import RobotViz
from swarm.beacon import BeaconGeometry
from swarm.camera import CameraInfo, UpwardCamera
from swarm.config import to_dict
from swarm.errors import ConfigError, KeyExprError, SchemaError, SitesError, SwarmError
from swarm.geometry import Pose2
from swarm.keys import Keys
from swarm.kinematics import DriveLimits, wheel_speeds
from swarm.mailbox import Mailbox
from swarm.messages import Beacon, Command, Log, Odom, PoseBeacon, Status
from swarm.runtime import BadInput, host_name, msgpack_publisher, reply
from swarm.schema import decode, encode

Clock = Callable[[], int]  # ns since the Unix epoch


class RobotDaemon:
    def __init__(
        self,
        *,
        session: zenoh.Session,
        config: RobotConfig,
        camera_info: CameraInfo,
        camera: Camera,
        motors: MotorController,
        keys: Keys,
        bad_input: BadInput,
        clock: Clock = time.time_ns,
        log: logging.Logger | None = None,
    ) -> None:
        self.session = session
        self.config = config
        self.keys = keys
        self.camera = camera
        self.motors = motors
        self.clock = clock
        self.log = log or logging.getLogger(f"robot.{config.id}")
        self.bad = bad_input
        d = config.drive
        self.limits = DriveLimits(wheel_base=d.wheel_base, v_max=d.v_max, w_max=d.w_max)
        self.upward = UpwardCamera(camera_info, h_cam=config.h_cam)
        b = config.beacon
        self.beacon_id = b.id
        self.beacon_in_global: Pose2 | None = None
        self.geometry = BeaconGeometry(b.a, b.b, b.r)
        self.ceiling = b.ceiling
        self.locator: Locator = self._make_locator()
        self.odometry = Odometry(wheel_base=d.wheel_base)
        loc = config.localization
        self.filter = PoseFilter(FilterParams(trans_noise=loc.trans_noise, rot_noise=loc.rot_noise))
        self.filter_odom = Pose2()  # odometry pose the filter has been predicted up to
        self.last_fix_t: int | None = None
        self.last_fix_pose: Pose2 | None = None
        self.last_quality = 0.0
        self.fix_times: deque[int] = deque(maxlen=64)
        seed = config.seed * 1_000_003 + zlib.crc32(config.id.encode())
        self.wander = Wander(config.wander, seed)
        self.tour = Tour(config.tour, config.goto)
        self.mode = "auto"
        self.manual: tuple[float, float] = (0.0, 0.0)
        self.manual_until = 0.0
        self.goal_in_beacon: tuple[float, float] | None = None
        self.trajectory: TrajectoryRunner | None = None
        self.trajectory_start: Pose2 | None = None
        self.behaviour_state = ""
        self.last_drive = Drive(0.0, 0.0, "")
        self.last_reason = ""
        self.counters: Counter[str] = Counter()
        self.seq = 0
        self.started = time.monotonic()
        self.next_control = time.monotonic()
        self._commands: Mailbox[Command] = Mailbox(32)
        self._beacons: Mailbox[Beacon] = Mailbox(8)
        self._neighbours: Mailbox[tuple[str, PoseBeacon]] = Mailbox(256)
        self.neighbours: dict[str, tuple[int, Pose2]] = {}
        self.next_report = time.monotonic()
        self.sites = SiteService(config.sites, camera_name=config.id) if config.sites.map else None
        self.next_site = time.monotonic()
        self.last_site_reason = ""
        self._declared: list[zenoh.Subscriber | zenoh.Queryable | zenoh.Publisher | zenoh.LivelinessToken] = []
        self._lock = threading.Lock()

    def _make_locator(self) -> Locator:
        return make_locator(self.config.localization.method, camera=self.upward, geometry=self.geometry,
                            ceiling_height=self.ceiling)

    # --- lifecycle ------------------------------------------------------------------------------

    def start(self) -> None:
        rid = self.config.id
        k = self.keys
        self.pub_pose = msgpack_publisher(self.session, k.robot_pose_beacon(rid))
        self.pub_odom = msgpack_publisher(self.session, k.robot_odom(rid))
        self.pub_log = msgpack_publisher(self.session, k.robot_log(rid))
        self._declared += [self.pub_pose, self.pub_odom, self.pub_log]
        self._declared.append(self.session.declare_subscriber(k.robot_cmd(rid), self._on_cmd))
        self._declared.append(self.session.declare_subscriber(k.pattern("beacon"), self._on_beacon))
        self._declared.append(self.session.declare_subscriber(k.pattern("robot_pose_beacon"), self._on_neighbour))
        self.viz = RobotViz(session=self.session, keys=k, robot_id=rid, clock=self.clock)
        self._declared.append(self.session.declare_queryable(k.robot_status(rid), self._on_status))
        self.pub_site = msgpack_publisher(self.session, k.robot_site(rid))
        self._declared.append(self.pub_site)
        self._declared.append(self.session.declare_queryable(k.robot_site(rid), self._on_site_query))
        self._declared.append(self.session.declare_queryable(k.robot_site_learn(rid), self._on_learn))
        self._declared.append(self.session.liveliness().declare_token(k.alive("robot", rid)))
        for r in self.session.get(k.beacon(self.beacon_id), timeout=1.0):
            if r.ok is not None:
                self._on_beacon(r.ok)
        self.publish_log("info", f"robot {rid} up: behaviour {self.config.behaviour}, beacon {self.beacon_id}")

    def close(self) -> None:
        try:
            self.motors.stop()
        finally:
            for entity in reversed(self._declared):
                entity.undeclare()
            self._declared.clear()
            if hasattr(self, "viz"):
                self.viz.close()
            self.camera.close()
            self.motors.close()

    def run(self, stop: threading.Event) -> None:
        while not stop.is_set():
            self.step()

    # --- zenoh callbacks: post only ---------------------------------------------------------------

    def _on_cmd(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            self._commands.put(decode(Command, sample.payload.to_bytes(), key))
        except SchemaError as exc:
            self.bad.record("command", exc)

    def _on_beacon(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if key != self.keys.beacon(self.beacon_id):
            return  # another navigator's beacon: this robot localizes against its configured one
        try:
            self._beacons.put(decode(Beacon, sample.payload.to_bytes(), key))
        except SchemaError as exc:
            self.bad.record("beacon announcement", exc)

    def _on_neighbour(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            robot_id = self.keys.parse(key).ids["robot"]
            if robot_id != self.config.id:
                self._neighbours.put((robot_id, decode(PoseBeacon, sample.payload.to_bytes(), key)))
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("neighbour pose", exc)

    def _on_status(self, query: zenoh.Query) -> None:
        reply(query, self.keys.robot_status(self.config.id), self.status())

    def _on_site_query(self, query: zenoh.Query) -> None:
        if self.sites is None:
            query.reply_err("place recognition is off: no sites map configured (sites.map=DIR)")
            return
        try:
            msg = self.sites.recognize(lost=self.beacon_lost())
        except SitesError as exc:
            query.reply_err(str(exc))
            return
        reply(query, self.keys.robot_site(self.config.id), msg)

    def _on_learn(self, query: zenoh.Query) -> None:
        """``robot/{id}/site/learn?name=NAME[;force=true|;add=true]``: the newest view becomes a site."""
        if self.sites is None:
            query.reply_err("place recognition is off: no sites map configured (sites.map=DIR)")
            return
        params = query.parameters
        name = params.get("name") or ""
        truthy = ("true", "1", "yes")
        try:
            msg = self.sites.learn(name, force=(params.get("force") or "").lower() in truthy,
                                   add=(params.get("add") or "").lower() in truthy)
        except SitesError as exc:
            query.reply_err(str(exc))
            return
        self.counters["sites_learned"] += 1
        self.publish_log("info", f"learned site {name} ({len(msg.templates)} templates, "
                                 f"{msg.references} reference(s))")
        reply(query, self.keys.robot_site_learn(self.config.id), msg)

    # --- the work ---------------------------------------------------------------------------------

    def step(self) -> None:
        """Wait for a frame until the next control tick at most, then do everything that is due."""
        wait = max(0.0, min(self.next_control - time.monotonic(), 0.05))
        frame = self.camera.read(wait)
        reading = self.motors.read_encoders()
        if reading is not None:
            self.odometry.update(reading)
        if frame is not None:
            self.process_frame(frame)
        for beacon in self._beacons.drain():
            self.apply_beacon(beacon)
        for cmd in self._commands.drain():
            self.apply_command(cmd)
        for robot_id, msg in self._neighbours.drain():
            if msg.beacon == self.beacon_id:
                self.neighbours[robot_id] = (msg.t, Pose2(msg.x, msg.y, msg.theta))
        now = time.monotonic()
        if self.mode == "manual" and now > self.manual_until:
            self.next_control = now  # commands stopped coming: stop now, not at the next tick
        if now >= self.next_control:
            self.control(now)
            # keep the period; after a stall, restart from now instead of bursting
            self.next_control = max(self.next_control + self.config.drive.control_period, now)
        if self.sites is not None and now >= self.next_site and self.beacon_lost():
            self.publish_site()
            self.next_site = now + self.config.sites.period
        if self.config.report_period > 0 and now >= self.next_report:
            self.report_state()
            self.next_report = now + self.config.report_period

    def beacon_lost(self) -> bool:
        """No accepted fix for longer than ``localization.max_fix_age`` (or never)."""
        return self.last_fix_t is None or (self.clock() - self.last_fix_t) * 1e-9 > self.config.localization.max_fix_age

    def publish_site(self) -> None:
        """Recognize the place from the newest frame and publish it on ``robot/{id}/site``."""
        if self.sites is None:
            return
        try:
            msg = self.sites.recognize(lost=True)
        except SitesError as exc:
            self.last_site_reason = str(exc)
            return
        self.counters["sites_published"] += 1
        self.pub_site.put(encode(msg))

    def estimate(self) -> Pose2 | None:
        """The filter's pose of R in B now (at the latest odometry), predicted up to date."""
        delta = self.filter_odom.inverse().compose(self.odometry.pose)
        self.filter.predict(delta)
        self.filter_odom = self.odometry.pose
        return self.filter.pose

    def process_frame(self, frame: Frame) -> PoseBeacon | None:
        """Locate the beacon in ``frame``, fuse the fix, publish the pose at the frame's time."""
        self.counters["frames"] += 1
        if self.sites is not None:
            self.sites.keep(frame)
        result = self.locator.locate(frame.image)
        self.estimate()
        # odometry from the frame's exposure to now: fixes are carried forward by it, and the
        # published pose is carried back by it to the exposure time
        odom_at = self.odometry.pose_at(frame.t_ns) or self.odometry.pose
        since_frame = odom_at.inverse().compose(self.odometry.pose)
        fixed = False
        if isinstance(result, BeaconFix):
            self.counters["fixes"] += 1
            cov = fix_covariance(result.quality, self.locator_footprint(), self.geometry.a,
                                 self.config.localization.fix_sigma_px)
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
        if age > self.config.localization.max_fix_age:
            self.counters["stale_not_published"] += 1
            return None  # never a stale pose: the robot does not know where it is any more
        pose = now_pose.compose(since_frame.inverse())
        self.seq += 1
        # a predicted pose is worth less the older its last fix
        decay = 1.0 if fixed else max(0.0, 1.0 - age / self.config.localization.max_fix_age)
        msg = PoseBeacon(
            t=frame.t_ns, beacon=self.beacon_id, x=pose.x, y=pose.y, theta=pose.theta, q=self.last_quality * decay,
            seq=self.seq, cov=[float(v) for v in self.filter.P.ravel()], fix=fixed, age=age,
            rate=self.fix_rate(frame.t_ns),
        )
        self.pub_pose.put(encode(msg))
        return msg

    def fix_rate(self, now_ns: int, window: float = 2.0) -> float:
        """Accepted fixes per second over the last ``window`` seconds."""
        recent = [t for t in self.fix_times if now_ns - t <= window * 1e9]
        return len(recent) / window

    def locator_footprint(self) -> float:
        """Ceiling metres per pixel near the optical axis."""
        k = self.upward.K
        return (self.ceiling - self.upward.h_cam) / float(np.sqrt(k[0, 0] * k[1, 1]))

    def apply_beacon(self, msg: Beacon) -> None:
        """Take a navigator's announcement; one that cannot be used is counted and the old beacon kept."""
        try:
            beacon_in_global = Pose2(*msg.pose)
            geometry = BeaconGeometry(msg.a, msg.b, msg.r)
            locator = None
            if (geometry, msg.ceiling) != (self.geometry, self.ceiling):
                locator = make_locator(self.config.localization.method, camera=self.upward, geometry=geometry,
                                       ceiling_height=msg.ceiling)
        except (ConfigError, ValueError) as exc:
            self.bad.record("beacon announcement", exc)
            return
        self.beacon_in_global = beacon_in_global
        if locator is not None:
            self.geometry, self.ceiling, self.locator = geometry, msg.ceiling, locator
            self.log.info("beacon %s: a=%.3f b=%.3f r=%.3f ceiling=%.2f",
                          self.beacon_id, msg.a, msg.b, msg.r, msg.ceiling)

    def apply_command(self, cmd: Command) -> None:
        self.counters["commands"] += 1
        now = time.monotonic()
        if cmd.kind == "stop":
            self.set_mode("stopped", "stop command")
            self.motors.stop()
        elif cmd.kind == "resume":
            self.set_mode("auto", "resume command")
        elif cmd.kind == "velocity":
            self.manual = self.limits.clamp(cmd.v or 0.0, cmd.w or 0.0)  # both present: Command.check
            self.manual_until = now + self.config.drive.cmd_timeout
            self.set_mode("manual", "velocity command")
        elif cmd.kind == "trajectory":
            self.start_trajectory(cmd)
        elif cmd.kind == "waypoint":
            goal = self.goal_from_command(cmd)
            if goal is None:
                return
            self.goal_in_beacon = goal
            self.set_mode("waypoint", f"waypoint ({goal[0]:.3f}, {goal[1]:.3f}) in the beacon frame")

    def start_trajectory(self, cmd: Command) -> None:
        """Plan the paper's straight, square or semicircle from the current pose, in B or G."""
        here = self.estimate()
        frame = "global" if cmd.frame in ("global", "world") else "beacon"
        if here is None:
            self.publish_log("warning", "trajectory refused: not localized")
            return
        if frame == "global":
            if self.beacon_in_global is None:
                self.publish_log("warning", "trajectory refused: no navigator announced the beacon's pose in G")
                return
            start = self.beacon_in_global.compose(here)
        else:
            start = here
        try:
            path = plan(cmd.shape or "square", cmd.size or 1.0, start, frame=frame, direction=cmd.direction or "left")
        except ConfigError as exc:
            self.publish_log("warning", f"trajectory refused: {exc}")
            return
        self.trajectory = TrajectoryRunner(path, limits=self.limits)
        self.trajectory_start = start
        self.set_mode("trajectory", f"{cmd.shape} of {cmd.size} m in the {frame} frame")

    def goal_from_command(self, cmd: Command) -> tuple[float, float] | None:
        if cmd.x is None or cmd.y is None:  # excluded by Command.check; narrows the types
            return None
        if cmd.frame == "beacon":
            return (cmd.x, cmd.y)
        if cmd.frame == "robot":
            here = self.estimate()
            if here is None:
                self.publish_log("warning", "waypoint in the robot frame refused: not localized yet")
                return None
            # relative to the robot's pose at the command's t (an observer's click refers to the frame
            # it saw): carried back from now by odometry while its history covers t, else now
            then = self.odometry.pose_at(cmd.t)
            if then is not None:
                here = here.compose(self.odometry.pose.inverse().compose(then))
            x, y = here.apply((cmd.x, cmd.y))
            return (float(x), float(y))
        if self.beacon_in_global is None:
            self.publish_log("warning", "waypoint in the global frame refused: no navigator announced the beacon")
            return None
        x, y = self.beacon_in_global.inverse().apply((cmd.x, cmd.y))
        return (float(x), float(y))

    def set_mode(self, mode: str, why: str) -> None:
        if mode != self.mode:
            self.publish_log("info", f"mode {self.mode} -> {mode} ({why})")
            self.mode = mode

    def control(self, now: float) -> None:
        here = self.estimate()
        if self.mode == "manual" and now > self.manual_until:
            self.set_mode("stopped", "velocity commands stopped")
        fix_age = None if self.last_fix_t is None else (self.clock() - self.last_fix_t) * 1e-9
        loc = self.config.localization
        if self.mode in ("waypoint", "trajectory") and (fix_age is None or fix_age > loc.max_fix_age):
            self.set_mode("stopped", f"localization lost (no fix for {loc.max_fix_age:.1f} s)")
        never_fixed_for = time.monotonic() - self.started if fix_age is None else 0.0
        if self.mode == "auto" and ((fix_age is not None and fix_age > loc.lost_after)
                                    or never_fixed_for > loc.lost_after):
            drive = Drive(0.0, 0.0, "lost")  # holds still until a fix comes back (it resumes by itself)
        elif self.mode == "auto":
            if self.config.behaviour == "wander":
                drive = self.wander.step(here, now)
            elif self.config.behaviour == "tour":
                drive = self.tour.step(here, now)
            else:
                drive = Drive(0.0, 0.0, "idle")
        elif self.mode == "manual":
            drive = Drive(*self.manual, "manual")
        elif self.mode == "trajectory" and self.trajectory is not None:
            pose = here
            if here is not None and self.trajectory.path.frame == "global" and self.beacon_in_global is not None:
                pose = self.beacon_in_global.compose(here)
            drive = self.trajectory.step(pose, now)
            if self.trajectory.done:
                self.set_mode("stopped", "trajectory done")
                drive = Drive(0.0, 0.0, "stopped")
        elif self.mode == "waypoint" and self.goal_in_beacon is not None and here is not None:
            drive = go_to(here, self.goal_in_beacon, self.config.goto)
            if drive.state == "arrived":
                self.set_mode("stopped", "waypoint reached")
        else:
            drive = Drive(0.0, 0.0, "stopped")
        if drive.state != self.behaviour_state and self.mode == "auto":
            self.publish_log("info", f"behaviour {self.behaviour_state or 'start'} -> {drive.state}")
        self.behaviour_state = drive.state
        v, w = self.limits.clamp(drive.v, drive.w)
        self.last_drive = Drive(v, w, drive.state)
        self.motors.set_wheel_speeds(*wheel_speeds(v, w, self.limits.wheel_base))
        sample = self.odometry.latest
        o = self.odometry.pose
        self.pub_odom.put(encode(Odom(
            t=sample.t_ns if sample else self.clock(), x=o.x, y=o.y, theta=o.theta,
            v=self.odometry.v, w=self.odometry.w,
        )))

    # --- reporting --------------------------------------------------------------------------------

    def report_state(self) -> None:
        """Publish the robot's internal state for the observer's overlay (robot.self_report)."""
        try:
            self._report_state()
        except (SwarmError, ValueError) as exc:  # e.g. a neighbour's or a goal's absurd coordinates
            self.bad.record("state report", exc)

    def _report_state(self) -> None:
        here = self.filter.pose
        fresh_ns = self.clock() - int(2e9)
        others = {rid: pose for rid, (t, pose) in self.neighbours.items() if t >= fresh_ns}
        goal_in_robot = None
        if self.mode == "waypoint" and self.goal_in_beacon is not None and here is not None:
            gx, gy = here.inverse().apply(self.goal_in_beacon)
            goal_in_robot = (float(gx), float(gy))
        self.viz.show("path", path_layer(self.last_drive, goal_in_robot, self.limits.wheel_base))
        if here is not None:
            self.viz.show("uncertainty", uncertainty_layer(here, self.filter.P))
            self.viz.show("neighbours", neighbours_layer(here, others))
        self.viz.symbol("mode", text=self.mode if self.mode != "auto" else self.behaviour_state or "auto")
        rate = self.fix_rate(self.clock())
        self.viz.symbol("fix-rate", gauge=min(rate, 10.0), lo=0.0, hi=10.0)

    def publish_log(self, level: str, text: str) -> None:
        self.log.log(logging.getLevelName(level.upper()), text)
        self.pub_log.put(encode(Log(t=self.clock(), level=level, text=text)))  # type: ignore[arg-type]

    def status(self) -> Status:
        now = self.clock()
        last_fix = None
        if self.last_fix_t is not None and self.last_fix_pose is not None:
            p = self.last_fix_pose
            last_fix = {"t": self.last_fix_t, "x": p.x, "y": p.y, "theta": p.theta, "q": self.last_quality,
                        "age": (now - self.last_fix_t) * 1e-9, "beacon": self.beacon_id,
                        "rate": self.fix_rate(now), "reason": self.last_reason}
        counters = dict(self.counters)
        counters["bad_input"] = self.bad.total
        counters["odometry_rejected"] = self.odometry.rejected
        for part, name in ((self.motors, "motors"), (self.camera, "camera")):
            more = getattr(part, "counters", None)  # the real drivers count their link events
            if callable(more):
                counters.update({f"{name}_{k}": int(v) for k, v in more().items()})
        return Status(
            t=now, id=self.config.id, role="robot", uptime=time.monotonic() - self.started,
            config=to_dict(self.config), last_fix=last_fix, counters=counters, mode=self.mode,
            host=host_name(), pid=os.getpid(),
        )
