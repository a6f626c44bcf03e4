"""The robot daemon: camera -> beacon fix -> ``pose/beacon``; encoders -> ``odom``; ``cmd`` -> wheels.

Wiring only: the pose comes from ``robot.localizer.Localizer`` (fixes, odometry, filter, freshness)
and what the wheels do from ``robot.modes.ModeController`` (modes, command time-outs, behaviours),
both pure and on the daemon's injected clocks; the zenoh shell is ``swarm.core.daemon.Daemon``.

One thread owns the state: zenoh callbacks only post to mailboxes, ``step()`` does the work
(tests call it directly), ``run()`` loops until stopped. Motors are commanded every
``control_period``; a velocity command holds for ``cmd_timeout`` only, and the motor controller
itself stops when commands stop, so a dead daemon never leaves its wheels turning.

While the beacon is lost (no fix for ``localization.max_fix_age``), and a sites map is configured
(``sites.map``), the robot recognizes the place it is at from its upward camera and publishes it
on ``robot/{id}/site`` every ``sites.period``; ``robot/{id}/site`` answers a query at any time and
``robot/{id}/site/learn?name=NAME`` stores the current view as site NAME (robot.site_service).
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from collections.abc import Callable
from typing import Any

import zenoh

from robot.behaviour import Drive
from robot.config import RobotConfig
from robot.frame_hold import FrameHold
from robot.hardware import Camera, MotorController
from robot.localizer import Localizer
from robot.modes import ModeController
from robot.pose_out import BeaconPoses
from robot.router_link import RouterLink
from robot.self_report import show_state
from robot.site_route import RouteParams, SiteRoute
from robot.site_service import SiteService
from robot.viz import RobotViz
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.camera_feed import Frame
from swarm.core.config import checked, to_dict
from swarm.core.daemon import Daemon, Monotonic, WallClock
from swarm.core.errors import CommandRefused, ConfigError, KeyExprError, SchemaError, SitesError, SwarmError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.kinematics import DriveLimits, wheel_speeds
from swarm.core.mailbox import Mailbox
from swarm.core.messages import Beacon, Command, CommandAck, Log, Odom, PoseBeacon, Recall, TaskReport
from swarm.core.runtime import BadInput, flag, reply
from swarm.core.schema import decode, encode


class RobotDaemon(Daemon):
    role = "robot"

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
        clock: WallClock = time.time_ns,
        monotonic: Monotonic = time.monotonic,
        log: logging.Logger | None = None,
        router_link: Callable[[], bool] | None = None,
    ) -> None:
        super().__init__(session=session, keys=keys, id=config.id, bad_input=bad_input,
                         log=log or logging.getLogger(f"robot.{config.id}"), clock=clock, monotonic=monotonic)
        self.config = checked(config, "RobotConfig")
        self.camera = camera
        self.motors = motors
        self.linked = RouterLink(router_link, monotonic)  # does the session reach its router (asked twice a second)
        self.on_close(motors.close)  # last: after the undeclaring, camera and motors are released
        self.on_close(camera.close)
        d = config.drive
        self.limits = DriveLimits(wheel_base=d.wheel_base, v_max=d.v_max, w_max=d.w_max)
        self.upward = UpwardCamera(camera_info, h_cam=config.h_cam)
        self.counters: Counter[str] = Counter()
        self.localizer = Localizer(config=config, upward=self.upward, clock=clock, counters=self.counters)
        self.frame_hold = FrameHold(wait=config.localization.odometry_wait)
        self.modes = ModeController(config=config, limits=self.limits, monotonic=monotonic, say=self.publish_log)
        self.next_control = monotonic()
        self._commands: Mailbox[Command] = Mailbox(32)
        self._beacons: Mailbox[tuple[str, Beacon]] = Mailbox(32)  # (beacon id, announcement)
        self._neighbours: Mailbox[tuple[str, PoseBeacon]] = Mailbox(256)
        self._recalls: Mailbox[Recall] = Mailbox(16)
        self.neighbours: dict[str, tuple[int, Pose2]] = {}
        self.next_report = monotonic()
        self.sites = SiteService(config.sites, camera_name=config.id) if config.sites.map else None
        if self.sites is not None:
            self.on_close(self.sites.close)  # a reference being learned ends before camera and motors close
        self.next_site = monotonic()
        self.last_site_reason = ""

    @property
    def mode(self) -> str:
        return self.modes.mode

    @property
    def last_reason(self) -> str:
        """Why the last frame gave no fix ("" when it did)."""
        return self.localizer.last_reason

    # --- lifecycle ------------------------------------------------------------------------------

    def declare(self) -> None:
        rid, k = self.config.id, self.keys
        self.poses_out = BeaconPoses(self.session, k, rid)
        self.on_close(self.poses_out.close)
        self.pub_odom = self.declare_publisher(k.robot_odom(rid))
        self.pub_log = self.declare_publisher(k.robot_log(rid))
        self.pub_ack = self.declare_publisher(k.robot_ack(rid))
        self.pub_task = self.declare_publisher(k.robot_task(rid))
        self.declare_subscriber(k.robot_cmd(rid), self._on_cmd)
        self.declare_subscriber(k.pattern("beacon"), self._on_beacon)
        self.declare_subscriber(k.pattern("robot_pose_beacon"), self._on_neighbour)
        self.declare_subscriber(k.pattern("navigator_recall"), self._on_recall)
        self.viz = RobotViz(session=self.session, keys=k, robot_id=rid, clock=self.clock)
        self.on_close(self.viz.close)
        self.pub_site = self.declare_publisher(k.robot_site(rid))
        self.pub_pose_site = self.declare_publisher(k.robot_pose_site(rid))
        self.declare_queryable(k.robot_site(rid), self._on_site_query, rate=(5.0, 5))  # a recognition each
        self.declare_queryable(k.robot_site_learn(rid), self._on_learn, rate=(2.0, 4))  # a reference written each

    def on_started(self) -> None:
        for r in self.session.get(self.keys.pattern("beacon"), timeout=1.0):  # every navigator's beacon
            if r.ok is not None:
                self._on_beacon(r.ok)
        self.publish_log("info", f"robot {self.config.id} up: behaviour {self.config.behaviour}, "
                                 f"beacon {self.localizer.beacon_id}")

    def close(self) -> None:
        try:
            self.motors.stop()
        finally:
            super().close()

    # --- zenoh callbacks: post only ---------------------------------------------------------------

    def _on_cmd(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            self._commands.put(decode(Command, sample.payload.to_bytes(), key))
        except SchemaError as exc:
            self.bad.record("command", exc)

    def _on_beacon(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            beacon_id = self.keys.parse(key).ids["beacon"]
            self._beacons.put((beacon_id, decode(Beacon, sample.payload.to_bytes(), key)))
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("beacon announcement", exc)

    def _on_neighbour(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            robot_id = self.keys.parse(key).ids["robot"]
            if robot_id != self.config.id:
                self._neighbours.put((robot_id, decode(PoseBeacon, sample.payload.to_bytes(), key)))
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("neighbour pose", exc)

    def _on_recall(self, sample: zenoh.Sample) -> None:
        try:
            msg = decode(Recall, sample.payload.to_bytes(), str(sample.key_expr))
        except SchemaError as exc:
            self.bad.record("recall", exc)
            return
        if self.config.id in msg.robots:
            self._recalls.put(msg)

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
        try:
            msg = self.sites.learn(name, force=flag(params.get("force")), add=flag(params.get("add")))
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
        # a held frame waits for its encoder reading: look again soon
        poll = 0.01 if len(self.frame_hold) else 0.05
        frame = self.camera.read(max(0.0, min(self.next_control - self.monotonic(), poll)))
        reading = self.motors.read_encoders()
        if reading is not None:
            self.localizer.odometry_update(reading)
        latest = self.localizer.odometry.latest
        if frame is not None:
            self.frame_hold.put(frame, self.monotonic())
            if latest is None or latest.t_ns < frame.t_ns:
                self.motors.request_encoders()  # the reading that covers it, now rather than in up to 50 ms
        for held in self.frame_hold.ready(None if latest is None else latest.t_ns, self.monotonic()):
            self.process_frame(held)
        for beacon_id, beacon in self._beacons.drain():
            self.apply_beacon(beacon, beacon_id)
        for cmd in self._commands.drain():
            self.apply_command(cmd)
        here = (self.localizer.beacon_id, self.localizer.epoch)
        for recall in self._recalls.drain():  # from its beacon's navigator, of the epoch it is in
            if (recall.beacon, recall.epoch) == here:  # counted whether its behaviour takes it or not
                self.counters["recalls"] += 1
                self.modes.recall()
        for robot_id, msg in self._neighbours.drain():
            # in the same frame B as this robot's filter: the same beacon, and the same epoch of it
            if msg.beacon == self.localizer.beacon_id and msg.epoch == self.localizer.epoch:
                self.neighbours[robot_id] = (msg.t, Pose2(msg.x, msg.y, msg.theta))
        now = self.monotonic()
        if self.modes.manual_expired():
            self.next_control = now  # commands stopped coming: stop now, not at the next tick
        if now >= self.next_control:
            self.control()
            # keep the period; after a stall, restart from now instead of bursting
            self.next_control = max(self.next_control + self.config.drive.control_period, now)
        self.step_sites()
        if self.sites is not None and now >= self.next_site and self.beacon_lost():
            self.publish_site()
            self.next_site = now + self.config.sites.period
        if self.config.report_period > 0 and now >= self.next_report:
            self.report_state()
            self.next_report = now + self.config.report_period

    def beacon_lost(self) -> bool:
        """No accepted fix for longer than ``localization.max_fix_age`` (or never)."""
        return self.localizer.lost()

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

    def process_frame(self, frame: Frame) -> PoseBeacon | None:
        """Locate the beacon in ``frame``, fuse the fix, publish the pose at the frame's time."""
        if self.sites is not None:
            self.sites.keep(frame)
        msg = self.localizer.locate(frame)
        for change in self.localizer.frame_changes:
            self.modes.change_frame(change)
            self.neighbours.clear()  # their poses were in the old frame B
            self.publish_log("info", f"beacon frame now {self.localizer.beacon_id} epoch {self.localizer.epoch}")
        self.localizer.frame_changes.clear()
        if msg is not None:
            self.poses_out.put(msg)
        return msg

    def apply_beacon(self, msg: Beacon, beacon_id: str | None = None) -> None:
        """Take a navigator's announcement of ``beacon_id`` (default: the configured beacon); one that
        cannot be used is counted and the old beacon kept."""
        try:
            changed = self.localizer.apply_beacon(msg, beacon_id)
        except (ConfigError, ValueError) as exc:
            self.bad.record("beacon announcement", exc)
            return
        if changed:
            self.log.info("beacon %s epoch %d: a=%.3f b=%.3f r=%.3f ceiling=%.2f",
                          beacon_id or self.localizer.beacon_id, msg.epoch, msg.a, msg.b, msg.r, msg.ceiling)

    def apply_command(self, cmd: Command) -> None:
        """Apply a command; one that carries an ``id`` is acknowledged on ``robot/{id}/ack`` and in the log."""
        self.counters["commands"] += 1
        refused = ""
        try:
            if cmd.kind == "stop":
                self.modes.stop()
                self.motors.stop()
            elif cmd.kind == "resume":
                self.modes.resume()
            elif cmd.kind == "velocity":
                self.modes.velocity(cmd.v or 0.0, cmd.w or 0.0)  # both present: Command.check
            elif cmd.kind == "trajectory":
                self.modes.follow(cmd.shape or "square", cmd.size or 1.0, cmd.direction or "left",
                                  cmd.frame or "beacon", self.localizer.estimate(), self.localizer.beacon_in_global)
            elif cmd.kind == "waypoint":
                self.modes.go_to(self.localizer.goal_in_beacon(cmd))
            elif cmd.kind == "goto-site":
                self.modes.go_to_site(self._site_route(cmd.site or ""))
        except CommandRefused as exc:
            refused = str(exc)
            self.publish_log("warning", refused)
        if cmd.id is not None:
            self.pub_ack.put(encode(CommandAck(t=self.clock(), id=cmd.id, kind=cmd.kind,
                                               result="refused" if refused else "done", reason=refused)))
            if not refused and cmd.kind != "velocity":  # a teleoperator repeats velocities: not each logged
                self.publish_log("info", f"command {cmd.id} {cmd.kind}: done")

    def _site_route(self, goal: str) -> SiteRoute:
        """A goto-site from the site the robot's newest view shows; CommandRefused when it cannot go."""
        if self.sites is None:
            raise CommandRefused("goto-site: place recognition is off (no sites map: sites.map=DIR)")
        d = self.config.drive
        try:
            return self.sites.route_to(goal, self.monotonic(),
                                       RouteParams(period=d.control_period, speed=d.v_max, turn_rate=min(0.8, d.w_max)))
        except SitesError as exc:
            raise CommandRefused(f"goto-site {goal}: {exc}") from None

    def step_sites(self) -> None:
        """A goto-site under way gets its view when it wants one (SiteService.feed_route), a homing
        published on ``robot/{id}/pose/site``; a tour recording the map, each stop's site (record_tour)."""
        route, arrivals, self.modes.tour_arrivals = self.modes.route, self.modes.tour_arrivals, []
        if self.sites is None:
            return
        leg = self.sites.record_tour(arrivals, self.monotonic(), self.clock(), self.localizer.odometry.pose)
        if leg is not None:
            self.counters["tour_legs"] += 1
            self.publish_log("info", f"map: edge {leg.src} -> {leg.dst}, go-towards {leg.params}")
        if self.modes.mode != "site" or route is None:
            return
        homing = self.sites.feed_route(route, self.monotonic(), self.clock(), self.upward, self.localizer.ceiling,
                                       self.localizer.odometry.pose)
        if homing is not None:
            self.pub_pose_site.put(encode(homing))
            self.counters["site_homings"] += 1

    def control(self) -> Drive:
        """One control tick: the mode's drive to the wheels, the odometry and each task begun or ended published."""
        loc = self.localizer
        drive = self.modes.control(loc.estimate(), loc.fix_age(), loc.beacon_in_global, connected=self.linked(),
                                   odom=loc.odometry.pose)
        for task, state, reason in self.modes.task_reports:
            self.pub_task.put(encode(TaskReport(t=self.clock(), task=task, state=state, reason=reason)))  # type: ignore[arg-type]
        self.modes.task_reports.clear()
        self.motors.set_wheel_speeds(*wheel_speeds(drive.v, drive.w, self.limits.wheel_base))
        odometry = loc.odometry
        sample, o = odometry.latest, odometry.pose
        self.pub_odom.put(encode(Odom(
            t=sample.t_ns if sample else self.clock(), x=o.x, y=o.y, theta=o.theta, v=odometry.v, w=odometry.w,
        )))
        return drive

    # --- reporting --------------------------------------------------------------------------------

    def report_state(self) -> None:
        """Publish the robot's internal state for the observer's overlay (robot.self_report)."""
        try:
            show_state(self.viz, self.localizer, self.modes, self.neighbours, self.limits.wheel_base, self.clock())
        except (SwarmError, ValueError) as exc:  # e.g. a neighbour's or a goal's absurd coordinates
            self.bad.record("state report", exc)

    def publish_log(self, level: str, text: str) -> None:
        self.log.log(logging.getLevelName(level.upper()), text)
        self.pub_log.put(encode(Log(t=self.clock(), level=level, text=text)))  # type: ignore[arg-type]

    def status_fields(self) -> dict[str, Any]:
        counters = dict(self.counters)
        counters["bad_input"] = self.bad.total
        counters["odometry_rejected"] = self.localizer.odometry.rejected
        counters["frames_without_odometry"] = self.frame_hold.released_uncovered  # waited, then extrapolated
        counters["frames_dropped_held"] = self.frame_hold.dropped
        for part, name in ((self.motors, "motors"), (self.camera, "camera")):
            more = getattr(part, "counters", None)  # the real drivers count their link events
            if callable(more):
                counters.update({f"{name}_{k}": int(v) for k, v in more().items()})
        return {"config": to_dict(self.config), "last_fix": self.localizer.last_fix(), "counters": counters,
                "mode": self.modes.mode}
