"""The navigator daemon: ``beacon/{bid}`` announcements, beacon-frame -> global poses, ``state``.

Beacon-frame poses (every robot's, or with ``pose_key: beacon`` only its own beacon's:
docs/navigator.md "Scale") are taken on their subscriber's thread as they come, a key at most
``max_pose_rate`` per second (``navigator.pose_gate``: a flooder loses only its own excess; a
hand-off of each pose to the loop's thread cost more than the work). Every other callback only
posts to a mailbox with one bounded queue per key (``FairMailbox``); ``step()`` decodes,
validates and applies those on its own thread. A malformed payload is counted and dropped. A
pose stamped over ``max_future`` s ahead of the navigator's clock is refused and counted (one
stamped 2^63-1 froze its robot's entry); robots lost for ``expire_after`` s are forgotten.
Conversion (conventions.md): T_GR = T_GB * T_BR, with T_GB the pose's own epoch's
(``swarm.core.beacon_epochs``): a pose of an epoch it no longer knows is ignored and counted.

A mobile navigator (``motion.kind: sim``) also has a body (``navigator.body``), a projector
(``navigator.projector``) and an external fix, and relocates along its plan
(``navigator.relocation``): the announcement of the epoch's end, the dark drive, the settle, the
projection of the next epoch from where it believes it stands.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any

import zenoh

from navigator.beacon_shape import AdaptiveParams, adaptive_brightness, adaptive_scale, scaled
from navigator.body import NavigatorBody
from navigator.config import NavigatorConfig
from navigator.external_fix import ExternalFix
from navigator.global_out import GlobalPoses
from navigator.inbox import Event, Reshape
from navigator.pose_gate import PoseGate
from navigator.pose_intake import PoseIntake
from navigator.projected_beacon import ProjectedBeacon
from navigator.projector import Colour, NoProjector, Projector
from navigator.relocation import Phase, Relocation, RelocationParams, Stop
from navigator.state_service import StateService
from navigator.swarm_state import SwarmStateTable
from swarm.core.beacon import BeaconGeometry
from swarm.core.beacon_epochs import Epoch
from swarm.core.camera import CameraInfo, UpwardCamera, load_camera_info
from swarm.core.config import checked, to_dict
from swarm.core.daemon import Daemon, Monotonic, WallClock
from swarm.core.errors import ConfigError, SchemaError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.mailbox import FairMailbox, Mailbox
from swarm.core.messages import Beacon, NavigatorPlan, Recall, SwarmState
from swarm.core.runtime import BadInput, reply
from swarm.core.schema import decode, encode

EVENTS_PER_KEY = 64  # queued per key between steps: a key flooded drops its own oldest
POSE_BURST = 64  # poses a robot key may send at once beyond its rate (what a queue of 64 took before)


class NavigatorDaemon(Daemon):
    role = "navigator"

    def __init__(
        self, *, session: zenoh.Session, config: NavigatorConfig, keys: Keys, bad_input: BadInput,
        log: logging.Logger, clock: WallClock = time.time_ns, monotonic: Monotonic = time.monotonic,
        body: NavigatorBody | None = None, projector: Projector | None = None, fixes: ExternalFix | None = None,
        out_session: zenoh.Session | None = None,
    ) -> None:
        m = config.motion
        stops = [Stop(Pose2(x, y, phi), dwell) for x, y, phi, dwell in m.plan]
        first = stops[0].beacon_in_global if stops else Pose2(*config.beacon_pose)
        self.beacon = ProjectedBeacon(config, projector or NoProjector(), first,  # validates the geometry
                                      since=clock() if body is not None else None)
        super().__init__(session=session, keys=keys, id=config.id, bad_input=bad_input, log=log, clock=clock,
                         monotonic=monotonic)
        self.config = checked(config, "NavigatorConfig")
        self.body, self.fixes = body, fixes
        self.relocation = Relocation(stops, RelocationParams(m.notice, m.settle, m.move_timeout, m.loop, m.wait_tasks,
                                                             m.leave_empty), monotonic())
        self._reshapes: Mailbox[Reshape] = Mailbox(8)
        self.pending_plan: NavigatorPlan | None = None  # taken once it serves (not mid-move)
        self.upward = UpwardCamera(load_camera_info(config.coverage_camera) if config.coverage_camera
                                   else CameraInfo.reference())  # the robots' camera, for the area drawn
        self.arrived, self.relocations, self.plans = False, 0, 0
        self.moved_on = {"tasks": 0, "empty": 0}  # stops left before the dwell: the robots' tasks done, gone
        self.recalled = 0  # robots named in recalls (each announcement names those still outside)
        self.table = SwarmStateTable(stale_after=config.stale_after, expire_after=config.expire_after,
                                     max_robots=config.max_robots)
        self._events: FairMailbox[Event] = FairMailbox(per_source=EVENTS_PER_KEY, max_sources=config.max_robots)
        self.gate = PoseGate(rate=config.max_pose_rate, burst=POSE_BURST, max_keys=config.max_robots, clock=monotonic)
        # its own, never full in practice: a dropped DELETE would be a robot never marked lost
        self._liveliness: Mailbox[Event] = Mailbox(1 << 20)
        self.intake = PoseIntake(config=self.config, keys=keys, beacon=self.beacon, table=self.table, bad=self.bad,
                                 log=log, clock=clock)
        self.global_out = GlobalPoses(out_session or session, keys, owned=out_session is not None)
        self.next_announce = monotonic()
        self.answers = StateService(session, keys, config.id, self.state, self.bad, config.peer_timeout)

    def declare(self) -> None:
        k, c = self.keys, self.config
        self.on_close(self.global_out.close)
        self.pub_beacon = self.declare_publisher(k.beacon(c.beacon_id))
        self.pub_area = self.declare_publisher(k.navigator_viz(c.id, "beacon_area"))
        self.pub_recall = self.declare_publisher(k.navigator_recall(c.id))
        self.declare_queryable(k.beacon(c.beacon_id), self._on_beacon_query)
        self.declare_queryable(k.state(), self.answers.on_state, complete=True)  # the whole swarm: one answer will do
        self.declare_queryable(k.navigator_served(c.id), self.answers.on_served, rate=(50.0, 20))
        self.declare_queryable(k.navigator_beacon(c.id), self._on_reshape_query, rate=(2.0, 4))
        self.declare_subscriber(k.pattern("robot_pose_in", beacon=c.beacon_id) if c.pose_key == "beacon"
                                else k.pattern("robot_pose_beacon"), self._on_pose)
        self.declare_liveliness_subscriber(k.pattern("alive", role="robot"), self._on_alive, history=True)
        self.declare_subscriber(k.pattern("robot_task"), self._on_task)
        self.on_close(self.beacon.projector.close)
        if self.fixes is not None:
            self.on_close(self.fixes.close)
        if self.body is not None:
            self.on_close(self.body.stop)
            self.declare_queryable(k.navigator_plan(c.id), self._on_plan, rate=(1.0, 3))
        self.beacon.show(True)

    # --- callbacks: post only ---------------------------------------------------------------------

    def _on_pose(self, sample: zenoh.Sample) -> None:
        """Converted and published here, as it comes (the module's docstring says why)."""
        key = str(sample.key_expr)
        if self.gate.admit(key):
            self.apply_poses([(key, sample.payload.to_bytes())])

    def _on_plan(self, query: zenoh.Query) -> None:
        """``navigator/{id}/plan`` with a ``NavigatorPlan`` as the query's payload (``swarm plan``): the
        daemon takes it once it serves (at once, or after the move under way); answers its status."""
        key = self.keys.navigator_plan(self.config.id)
        payload = query.payload
        if payload is None:
            query.reply_err(f"{key}: the plan goes in the query's payload (swarm plan {self.config.id} PLAN.yaml)")
            return
        try:
            plan = decode(NavigatorPlan, payload.to_bytes(), key)
        except SchemaError as exc:
            self.bad.record("plan", exc)
            query.reply_err(str(exc))
            return
        request = Reshape({}, plan=plan)
        self._reshapes.put(request)
        if not request.done.wait(2.0):
            query.reply_err("the navigator did not take the plan within 2 s (busy)")
        else:
            reply(query, key, self.status())

    def _on_task(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        self._events.put(key, Event("task", key, sample.payload.to_bytes()))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        self._liveliness.put(Event("alive", str(sample.key_expr), present=sample.kind == zenoh.SampleKind.PUT))

    def _on_beacon_query(self, query: zenoh.Query) -> None:
        reply(query, self.keys.beacon(self.config.beacon_id), self.beacon_message())

    def _on_reshape_query(self, query: zenoh.Query) -> None:
        """``navigator/{id}/beacon?scale=S`` or ``?a=A;b=B;r=R`` and/or ``brightness=X``, ``colour=R,G,B``:
        change the projected beacon (a new epoch, docs/navigator.md); no parameter: the beacon now.
        Answers the new epoch's announcement once the daemon's thread has scheduled it (an error reply
        says why not)."""
        params = query.parameters
        wanted = {k: params.get(k) for k in ("scale", "a", "b", "r", "brightness", "colour") if params.get(k)}
        if not wanted:
            reply(query, self.keys.navigator_beacon(self.config.id), self.beacon_message())
            return
        try:
            rgb = (wanted.pop("colour") or "").split(",") if "colour" in wanted else []
            if rgb and len(rgb) != 3:
                raise ValueError("colour=R,G,B")
            values = {k: float(v) for k, v in [*wanted.items(), *zip(("red", "green", "blue"), rgb)] if v is not None}
            if not all(math.isfinite(v) for v in values.values()):
                raise ValueError("not finite")
        except ValueError:
            query.reply_err(f"navigator/{self.config.id}/beacon: parameters must be numbers, got {wanted}")
            return
        request = Reshape(values)
        self._reshapes.put(request)
        if not request.done.wait(2.0):
            query.reply_err("the navigator did not take the change within 2 s (busy)")
        elif request.error:
            query.reply_err(request.error)
        else:
            reply(query, self.keys.navigator_beacon(self.config.id), self.beacon_message())

    # --- the work ---------------------------------------------------------------------------------

    def step(self) -> None:
        # a mobile navigator drives at 20 Hz at least (its motor controller's watchdog wants commands)
        period = 0.05 if self.body is not None else 0.1
        wait = max(0.0, min(self.next_announce - self.monotonic(), period))
        self._events.wait(wait)
        for request in self._reshapes.drain():
            if request.plan is not None:
                self.pending_plan = request.plan  # the newest wins; taken once it serves
            else:
                request.error = self.apply_reshape(request.values)
            request.done.set()
        self.beacon.switch_if_due(self.monotonic())
        if self.body is not None:
            self.move()
        for ev in self._liveliness.drain() + self._events.drain():
            if ev.kind == "task":
                self.intake.task(ev.key, ev.payload)
            else:
                self.intake.alive(ev.key, ev.present)
        if self.monotonic() >= self.next_announce:
            self.announce()
            self.adapt()
            with self.intake.lock:
                gone = self.table.expire(self.clock())
            for rid in gone:
                self.intake.forget(rid)
                self.gate.forget(self.pose_key(rid))
                self.log.info("robot %s forgotten: lost for over %.0f s", rid, self.config.expire_after)

    def move(self) -> None:
        """A mobile navigator's control step: odometry and fixes in, the plan's phase, the wheels."""
        body = self.body
        assert body is not None
        body.update()
        standing = self.relocation.phase is not Phase.MOVING
        for t_ns, fix in self.fixes.drain() if self.fixes is not None else ():
            body.external_fix(fix, t_ns, standing)
        if self.pending_plan is not None and not self.beacon.changing and self.relocation.phase in (Phase.SERVING,
                                                                                                Phase.DONE):
            self.take_plan(self.pending_plan)
            self.pending_plan = None
        # a change of size under way finishes first (its next epoch is announced already)
        r = self.relocation
        serving = r.phase is Phase.SERVING and not self.beacon.changing
        done = r.params.wait_tasks and serving and self.intake.tasks_done(self.beacon.latest.since or 0)
        served = self.intake.served_count() if serving and r.params.leave_empty > 0 else None
        change = None if self.beacon.changing else r.step(self.monotonic(), self.arrived, done, served)
        if change is not None:
            if change.early:
                self.moved_on[change.early] += 1
                self.log.info("stop %d: %s: moving on", r.index, change.why)
            self.apply_change(change.kind, timed_out=change.timed_out)
        goal = self.relocation.goal
        if goal is not None:
            self.arrived = body.drive_to(goal.beacon_in_global)
        else:
            body.stop()  # standing: zero speeds, every step (the controller's watchdog wants them)
        self.beacon.projector.refresh(self.monotonic())

    def take_plan(self, plan: NavigatorPlan) -> None:
        """Drive the plan's stops from where it stands: the current place first, for no dwell."""
        m = self.config.motion
        here = Stop(self.beacon.beacon_in_global, 0.0)
        stops = [here, *(Stop(Pose2(x, y, phi), dwell) for x, y, phi, dwell in plan.stops)]
        self.relocation = Relocation(stops, RelocationParams(m.notice, m.settle, m.move_timeout, plan.loop,
                                                             plan.wait_tasks, plan.leave_empty),
                                     self.monotonic(), wrap_to=1)
        self.plans += 1
        self.log.info("plan %d: %d stop(s)%s", self.plans, len(plan.stops), ", looping" if plan.loop else "")

    def apply_change(self, kind: str, *, timed_out: bool = False) -> None:
        """A relocation's change of phase: announce, dark, settle, project (navigator.relocation)."""
        assert self.body is not None
        m = self.config.motion
        if kind == "announce":
            ending = self.beacon.end_at(self.clock() + int(m.notice * 1e9))
            self.log.info("relocation announced: epoch %d ends in %.1f s", ending.number, m.notice)
            self.announce()
        elif kind == "dark":
            self.beacon.show(False)
            self.arrived = False
            self.log.info("beacon dark: driving to stop %d", self.relocation.index)
        elif kind == "settle":
            self.body.stop()
            self.body.begin_stand()
            if timed_out:
                self.log.warning("stop %d not reached in %.0f s: settling where it is", self.relocation.index,
                                 m.move_timeout)
        elif kind == "project":
            pose = self.body.pose
            e = self.beacon.begin(pose, self.clock())
            self.beacon.show(True)
            self.relocations += 1
            self.log.info("epoch %d: beacon at (%.3f, %.3f, %.4f) in G", e.number, pose.x, pose.y, pose.theta)
            self.announce()

    def apply_reshape(self, values: dict[str, float]) -> str:
        """Schedule a change of the projected beacon (``scale`` of the configured one, or ``a``, ``b``,
        ``r``; ``brightness``): "" when scheduled (or nothing to change), else why not."""
        if isinstance(self.beacon.projector, NoProjector):
            return "the beacon is not this navigator's to change (projector.output none)"
        if self.beacon.changing or not self.relocation.projecting or self.relocation.phase is Phase.ANNOUNCED:
            return f"the beacon is changing already ({self.relocation.phase.value}): ask again once it serves"
        try:
            g, brightness, scale, colour = self.beacon.requested(values)
        except ConfigError as exc:
            return str(exc)
        if (g, brightness, colour) != (self.beacon.geometry, self.beacon.brightness, self.beacon.colour):
            self.reshape(g, brightness, scale, colour)
        return ""

    def reshape(self, geometry: BeaconGeometry, brightness: float, scale: float, colour: Colour | None = None) -> None:
        """A change of the beacon (ProjectedBeacon.reshape), both epochs announced now."""
        ending, following = self.beacon.reshape(geometry, brightness, scale, self.clock(), self.monotonic(), colour)
        self.announce(ending)
        self.announce()
        p = self.config.projector
        self.log.info("beacon %s: epoch %d from %.1f s: a=%.3f b=%.3f r=%.3f brightness %.2f", self.config.beacon_id,
                      following.number, p.notice + p.latency, geometry.a, geometry.b, geometry.r, brightness)

    def adapt(self) -> None:
        """The adaptive policy (``adaptive.*``), at each announcement: the robots' fix rates (brightness)
        and distances from B's origin (size)."""
        a, b = self.config.adaptive, self.beacon
        if b.changing or self.relocation.phase not in (Phase.SERVING, Phase.DONE) or isinstance(b.projector,
                                                                                                NoProjector):
            return  # a painted beacon is not its to change
        served = self.intake.served()
        fresh = {rid: (x, y) for rid, (x, y, lost) in served.items() if not lost}
        brightness = adaptive_brightness([self.intake.rates.get(rid) if rid in fresh else None for rid in served],
                                         b.brightness, a.fix_rate, a.brightness_step)
        if brightness is not None:  # against room light: fewer than half its robots fix often enough
            self.reshape(b.geometry, brightness, b.scale)
            return
        if a.far <= 0:
            return
        to_beacon = self.beacon.beacon_in_global.inverse()
        distances = []
        for x, y in fresh.values():
            bx, by = to_beacon.apply((x, y))
            distances.append(math.hypot(float(bx), float(by)))
        scale = adaptive_scale(distances, self.beacon.scale, AdaptiveParams(a.far, a.near, a.scale))
        if scale is not None:
            self.reshape(scaled(self.beacon.base, scale), self.beacon.brightness, scale)

    def announce(self, epoch: Epoch | None = None) -> None:
        self.pub_beacon.put(encode(self.beacon_message(epoch)))
        if epoch is None:
            self.next_announce = self.monotonic() + self.config.announce_period
            self.pub_area.put(encode(self.beacon.area_viz(self.clock(), self.upward)))
            if self.config.recall and self.beacon.latest.projected_at(self.clock()):
                served = self.intake.served()
                where = [(x, y) for x, y, _ in served.values()]
                out = [rid for rid, inside in zip(served, self.beacon.inside(where, self.upward)) if not inside]
                if out:  # sent back towards the area (robot.modes.recall: those running their own behaviour)
                    self.pub_recall.put(encode(Recall(t=self.clock(), beacon=self.config.beacon_id,
                                                      epoch=self.beacon.latest.number, robots=sorted(out))))
                    self.recalled += len(out)

    def apply_poses(self, batch: list[tuple[str, bytes]]) -> int:
        """Robots' beacon-frame poses (PoseIntake.poses), each new one's pose in G published; how many."""
        out = self.intake.poses(batch)
        for robot_id, wire in out:
            self.global_out.put(robot_id, wire)
        return len(out)

    # --- answers ----------------------------------------------------------------------------------

    def pose_key(self, robot_id: str) -> str:
        c = self.config
        return self.keys.robot_pose_in(robot_id, c.beacon_id) if c.pose_key == "beacon" \
            else self.keys.robot_pose_beacon(robot_id)

    def beacon_message(self, epoch: Epoch | None = None) -> Beacon:
        """The announcement of ``epoch`` (default: the latest), where its beacon lands."""
        return self.beacon.message(self.clock(), epoch)

    def state(self) -> SwarmState:
        with self.intake.lock:
            return self.table.snapshot(
                self.clock(), navigator=self.config.id, beacon=self.config.beacon_id, dropped=self.bad.snapshot()
            )

    def status_fields(self) -> dict[str, Any]:
        i = self.intake
        counters = {"converted": i.converted, "ignored": i.ignored, "bad_input": self.bad.total,
                    "mailbox_dropped": self._events.dropped + self.gate.flooded,
                    "robots_refused": self._events.refused + self.gate.refused_keys + self.table.refused,
                    "ignored_epoch": i.ignored_epoch, "relocations": self.relocations, "reshaped": self.beacon.reshaped,
                    "handed_over": self.table.handed_over, "plans": self.plans, "recalled": self.recalled,
                    **{f"moved_on_{why}": n for why, n in self.moved_on.items()}}
        if self.body is not None:
            counters["external_fixes"] = self.body.fixes
        b, e = self.beacon, self.beacon.latest
        phase = self.relocation.phase
        return {"config": to_dict(self.config), "counters": counters,
                "mode": "serving" if phase is Phase.DONE else phase.value,
                "beacon": {"id": self.config.beacon_id, "epoch": e.number, "pose": list(b.projected(e).as_tuple()),
                           "since": e.since, "until": e.until, "scale": b.scale, "brightness": b.brightness}}
