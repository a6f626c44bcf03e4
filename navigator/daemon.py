"""The navigator daemon: ``beacon/{bid}`` announcements, beacon-frame -> global poses, ``state``.

Callbacks only post raw events to a mailbox with one bounded queue per robot key
(``FairMailbox``: a robot that floods its own key drops only its own poses); ``step()`` decodes,
validates and applies them on the daemon's own thread, so a malformed payload is counted and
dropped without touching the state. A pose stamped more than ``max_future`` seconds ahead of the
navigator's clock is refused and counted (one stamped 2^63-1 froze its robot's entry); robots
lost for ``expire_after`` seconds are forgotten. Conversion (conventions.md): T_GR = T_GB * T_BR,
with T_GB the pose's own epoch's (``swarm.core.beacon_epochs``): a pose of an epoch it no longer
knows is ignored and counted, never converted with another epoch's beacon pose.

A mobile navigator (``motion.kind: sim``) also has a body (``navigator.body``), a projector
(``navigator.projector``) and an external fix, and relocates along its plan
(``navigator.relocation``): the announcement of the epoch's end, the dark drive, the settle, the
projection of the next epoch from where it believes it stands.
"""

from __future__ import annotations

import dataclasses
import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from navigator.beacon_area import area_in_global, area_outline_in_beacon, polygon_wkt
from navigator.beacon_shape import AdaptiveParams, adaptive_scale, scaled, schedule
from navigator.body import NavigatorBody
from navigator.config import NavigatorConfig
from navigator.external_fix import ExternalFix
from navigator.keystone import beacon_as_projected
from navigator.projector import NoProjector, Projector, Shown
from navigator.relocation import Phase, Relocation, RelocationParams, Stop
from navigator.state_query import StateQuery
from navigator.swarm_state import SwarmStateTable
from swarm.core.beacon import BeaconGeometry
from swarm.core.beacon_epochs import Epoch, EpochHistory
from swarm.core.camera import CameraInfo, UpwardCamera, load_camera_info
from swarm.core.config import checked, to_dict
from swarm.core.daemon import Daemon, Monotonic, WallClock
from swarm.core.errors import ConfigError, KeyExprError, SchemaError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.mailbox import FairMailbox, Mailbox
from swarm.core.messages import Beacon, NavigatorPlan, PoseBeacon, PoseGlobal, SwarmState, Viz, VizItem
from swarm.core.runtime import BadInput, reply
from swarm.core.schema import decode, encode

POSES_PER_ROBOT = 64  # queued per robot between steps: a robot flooding its key drops its own oldest


def rotate_covariance(cov_in_beacon: list[float], phi: float) -> list[float]:
    """A pose covariance (3x3 row-major) of (x, y, theta) in B, expressed in G (B turned by phi in G)."""
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = rot @ np.array(cov_in_beacon).reshape(3, 3) @ rot.T
    return [float(v) for v in out.ravel()]


@dataclass
class Reshape:
    """A change asked by a query (of the projected beacon on ``navigator/{id}/beacon``, or a ``plan``
    on ``navigator/{id}/plan``), taken and answered by the daemon's thread."""

    values: dict[str, float]
    plan: NavigatorPlan | None = None
    error: str = ""
    done: threading.Event = dataclasses.field(default_factory=threading.Event)


@dataclass(frozen=True)
class Event:
    kind: str  # "pose", "global" (another navigator's) or "alive"
    key: str
    payload: bytes = b""
    present: bool = True  # for "alive": PUT (True) or DELETE (False)


class NavigatorDaemon(Daemon):
    role = "navigator"

    def __init__(
        self, *, session: zenoh.Session, config: NavigatorConfig, keys: Keys, bad_input: BadInput,
        log: logging.Logger, clock: WallClock = time.time_ns, monotonic: Monotonic = time.monotonic,
        body: NavigatorBody | None = None, projector: Projector | None = None, fixes: ExternalFix | None = None,
    ) -> None:
        self.base_geometry = BeaconGeometry(config.a, config.b, config.r)  # validates the geometry
        self.geometry = self.base_geometry  # projected now (a change switches it at its epoch's end)
        self.brightness = config.projector.brightness
        self.scale = 1.0  # of base_geometry
        super().__init__(session=session, keys=keys, id=config.id, bad_input=bad_input, log=log, clock=clock,
                         monotonic=monotonic)
        self.config = checked(config, "NavigatorConfig")
        self.body, self.fixes = body, fixes
        self.projector: Projector = projector or NoProjector()
        m = config.motion
        stops = [Stop(Pose2(x, y, phi), dwell) for x, y, phi, dwell in m.plan]
        self.relocation = Relocation(stops, RelocationParams(m.notice, m.settle, m.move_timeout, m.loop), monotonic())
        first = stops[0].beacon_in_global if stops else Pose2(*config.beacon_pose)
        self.epochs = EpochHistory()
        self.epochs.record(Epoch(0, first, since=clock() if body is not None else None, geometry=self.geometry,
                                 ceiling=config.ceiling))
        self._switch: tuple[float, Shown] | None = None  # (monotonic s, what to show then): a change under way
        self._reshapes: Mailbox[Reshape] = Mailbox(8)
        self.pending_plan: NavigatorPlan | None = None  # taken once it serves (not mid-move)
        self.plans = 0
        self.upward = UpwardCamera(load_camera_info(config.coverage_camera) if config.coverage_camera
                                   else CameraInfo.reference())  # the robots' camera, for the area drawn
        self._outlines: dict[tuple[BeaconGeometry, float], Any] = {}
        self.reshaped = 0
        self.arrived = False
        self.relocations = 0
        self.table = SwarmStateTable(stale_after=config.stale_after, expire_after=config.expire_after,
                                     max_robots=config.max_robots)
        self._events: FairMailbox[Event] = FairMailbox(per_source=POSES_PER_ROBOT, max_sources=config.max_robots)
        # its own, never full in practice: a dropped DELETE would be a robot never marked lost
        self._liveliness: Mailbox[Event] = Mailbox(1 << 20)
        self._lock = threading.Lock()
        self._pub_global: dict[str, zenoh.Publisher] = {}
        self.next_announce = monotonic()
        self.converted = 0
        self.ignored = 0
        self.ignored_epoch = 0

    def declare(self) -> None:
        k, c = self.keys, self.config
        self.pub_beacon = self.declare_publisher(k.beacon(c.beacon_id))
        self.pub_area = self.declare_publisher(k.navigator_viz(c.id, "beacon_area"))
        self.declare_queryable(k.beacon(c.beacon_id), self._on_beacon_query)
        self.declare_queryable(k.state(), self._on_state_query)
        self.declare_queryable(k.navigator_beacon(c.id), self._on_reshape_query, rate=(2.0, 4))
        self.declare_subscriber(k.pattern("robot_pose_beacon"), self._on_pose)
        # the other navigators' robots (not its own publications)
        self.declare_subscriber(k.pattern("robot_pose_global"), self._on_global, remote_only=True)
        self.declare_liveliness_subscriber(k.pattern("alive", role="robot"), self._on_alive, history=True)
        self.on_close(self._pub_global.clear)
        self.on_close(self.projector.close)
        if self.fixes is not None:
            self.on_close(self.fixes.close)
        if self.body is not None:
            self.on_close(self.body.stop)
            self.declare_queryable(k.navigator_plan(c.id), self._on_plan, rate=(1.0, 3))
        self.projector.show(Shown(True, self.geometry, self.brightness))

    # --- callbacks: post only ---------------------------------------------------------------------

    def _on_pose(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        self._events.put(key, Event("pose", key, sample.payload.to_bytes()))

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

    def _on_global(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        self._events.put(key, Event("global", key, sample.payload.to_bytes()))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        self._liveliness.put(Event("alive", str(sample.key_expr), present=sample.kind == zenoh.SampleKind.PUT))

    def _on_state_query(self, query: zenoh.Query) -> None:
        """``state``, or ``state?robots=r1,r2`` / ``?within=x0,y0,x1,y1`` for a part (navigator.state_query)."""
        params = query.parameters
        try:
            asked = StateQuery.parse(params.get("robots"), params.get("within"))
        except ValueError as exc:
            self.bad.record("state query", exc)
            query.reply_err(f"{self.keys.state()}: {exc}")
            return
        reply(query, self.keys.state(), asked.select(self.state()))

    def _on_beacon_query(self, query: zenoh.Query) -> None:
        reply(query, self.keys.beacon(self.config.beacon_id), self.beacon_message())

    def _on_reshape_query(self, query: zenoh.Query) -> None:
        """``navigator/{id}/beacon?scale=S`` or ``?a=A;b=B;r=R`` and/or ``brightness=X``: change the projected
        beacon (a new epoch, docs/navigator.md); no parameter: the beacon now. Answers the new epoch's
        announcement once the daemon's thread has scheduled it (an error reply says why not)."""
        params = query.parameters
        wanted = {k: params.get(k) for k in ("scale", "a", "b", "r", "brightness") if params.get(k)}
        if not wanted:
            reply(query, self.keys.navigator_beacon(self.config.id), self.beacon_message())
            return
        try:
            values = {k: float(v) for k, v in wanted.items() if v is not None}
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

    @property
    def beacon_in_global(self) -> Pose2:
        """B in G of the current epoch."""
        latest = self.epochs.latest
        assert latest is not None  # epoch 0 is recorded at construction
        return latest.beacon_in_global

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
        if self._switch is not None and self.monotonic() >= self._switch[0]:
            self.projector.show(self._switch[1])
            self.geometry, self.brightness = self._switch[1].geometry, self._switch[1].brightness
            self._switch = None
        if self.body is not None:
            self.move()
        events = self._liveliness.drain() + self._events.drain()
        for ev in events:
            if ev.kind == "pose":
                self.apply_pose(ev.key, ev.payload)
            elif ev.kind == "global":
                self.apply_foreign(ev.key, ev.payload)
            else:
                self.apply_alive(ev.key, ev.present)
        if self.monotonic() >= self.next_announce:
            self.announce()
            self.adapt()
            with self._lock:
                gone = self.table.expire(self.clock())
            for rid in gone:
                self.log.info("robot %s forgotten: lost for over %.0f s", rid, self.config.expire_after)

    def move(self) -> None:
        """A mobile navigator's control step: odometry and fixes in, the plan's phase, the wheels."""
        body = self.body
        assert body is not None
        body.update()
        standing = self.relocation.phase is not Phase.MOVING
        for t_ns, fix in self.fixes.drain() if self.fixes is not None else ():
            body.external_fix(fix, t_ns, standing)
        if self.pending_plan is not None and self._switch is None and self.relocation.phase in (Phase.SERVING,
                                                                                                Phase.DONE):
            self.take_plan(self.pending_plan)
            self.pending_plan = None
        # a change of size under way finishes first (its next epoch is announced already)
        change = self.relocation.step(self.monotonic(), self.arrived) if self._switch is None else None
        if change is not None:
            self.apply_change(change.kind, timed_out=change.timed_out)
        goal = self.relocation.goal
        if goal is not None:
            self.arrived = body.drive_to(goal.beacon_in_global)
        else:
            body.stop()  # standing: zero speeds, every step (the controller's watchdog wants them)
        self.projector.refresh(self.monotonic())

    def take_plan(self, plan: NavigatorPlan) -> None:
        """Drive the plan's stops from where it stands: the current place first, for no dwell."""
        m = self.config.motion
        here = Stop(self.beacon_in_global, 0.0)
        stops = [here, *(Stop(Pose2(x, y, phi), dwell) for x, y, phi, dwell in plan.stops)]
        self.relocation = Relocation(stops, RelocationParams(m.notice, m.settle, m.move_timeout, plan.loop),
                                     self.monotonic(), wrap_to=1)
        self.plans += 1
        self.log.info("plan %d: %d stop(s)%s", self.plans, len(plan.stops), ", looping" if plan.loop else "")

    def apply_change(self, kind: str, *, timed_out: bool = False) -> None:
        """A relocation's change of phase: announce, dark, settle, project (navigator.relocation)."""
        current = self.epochs.latest
        assert current is not None and self.body is not None
        brightness = self.brightness
        if kind == "announce":
            until = self.clock() + int(self.config.motion.notice * 1e9)
            self.epochs.record(dataclasses.replace(current, until=until))
            self.log.info("relocation announced: epoch %d ends in %.1f s", current.number, self.config.motion.notice)
            self.announce()
        elif kind == "dark":
            self.projector.show(Shown(False, self.geometry, brightness))
            self.arrived = False
            self.log.info("beacon dark: driving to stop %d", self.relocation.index)
        elif kind == "settle":
            self.body.stop()
            self.body.begin_stand()
            if timed_out:
                self.log.warning("stop %d not reached in %.0f s: settling where it is", self.relocation.index,
                                 self.config.motion.move_timeout)
        elif kind == "project":
            pose = self.body.pose
            self.epochs.record(Epoch(current.number + 1, pose, since=self.clock(), geometry=self.geometry,
                                     ceiling=self.config.ceiling))
            self.projector.show(Shown(True, self.geometry, brightness))
            self.relocations += 1
            self.log.info("epoch %d: beacon at (%.3f, %.3f, %.4f) in G", current.number + 1, pose.x, pose.y, pose.theta)
            self.announce()

    def apply_reshape(self, values: dict[str, float]) -> str:
        """Schedule a change of the projected beacon (``scale`` of the configured one, or ``a``, ``b``,
        ``r``; ``brightness``): "" when scheduled, else why not."""
        if isinstance(self.projector, NoProjector):
            return "the beacon is not this navigator's to change (projector.output none)"
        if self._switch is not None or not self.relocation.projecting or self.relocation.phase is Phase.ANNOUNCED:
            return f"the beacon is changing already ({self.relocation.phase.value}): ask again once it serves"
        g, scale = self.geometry, self.scale
        try:
            if "scale" in values:
                scale = values["scale"]
                g = scaled(self.base_geometry, scale)
            elif {"a", "b", "r"} & values.keys():
                g = BeaconGeometry(values.get("a", g.a), values.get("b", g.b), values.get("r", g.r))
                scale = g.a / self.base_geometry.a
        except ConfigError as exc:
            return str(exc)
        brightness = values.get("brightness", self.brightness)
        if not 0.0 <= brightness <= 1.0:
            return f"brightness must be within [0, 1], got {brightness:g}"
        if (g, brightness) == (self.geometry, self.brightness):
            return ""
        self.reshape(g, brightness, scale)
        return ""

    def reshape(self, geometry: BeaconGeometry, brightness: float, scale: float) -> None:
        """The current epoch ends ``projector.notice`` s from now, the projector switches then, and the
        next epoch (same place, this geometry) begins ``projector.latency`` s later: both announced now."""
        current = self.epochs.latest
        assert current is not None
        p = self.config.projector
        when = schedule(self.clock(), p.notice, p.latency)
        self.epochs.record(dataclasses.replace(current, until=when.until))
        self.announce(self.epochs.get(current.number))
        self.epochs.record(Epoch(current.number + 1, current.beacon_in_global, since=when.since, geometry=geometry,
                                 ceiling=self.config.ceiling))
        self.announce()
        self._switch = (self.monotonic() + p.notice, Shown(True, geometry, brightness))
        self.scale = scale
        self.reshaped += 1
        self.log.info("beacon %s: epoch %d from %.1f s: a=%.3f b=%.3f r=%.3f brightness %.2f", self.config.beacon_id,
                      current.number + 1, p.notice + p.latency, geometry.a, geometry.b, geometry.r, brightness)

    def adapt(self) -> None:
        """The adaptive policy (``adaptive.*``), at each announcement: the robots' distances from B's origin."""
        a = self.config.adaptive
        if a.far <= 0 or self._switch is not None or self.relocation.phase not in (Phase.SERVING, Phase.DONE):
            return
        to_beacon = self.beacon_in_global.inverse()
        with self._lock:
            snap = self.table.snapshot(self.clock(), navigator=self.config.id, beacon=self.config.beacon_id,
                                      dropped={})
        distances = []
        for r in snap.robots.values():
            if not r.lost and r.x is not None and r.y is not None:
                bx, by = to_beacon.apply((r.x, r.y))
                distances.append(math.hypot(float(bx), float(by)))
        scale = adaptive_scale(distances, self.scale, AdaptiveParams(a.far, a.near, a.scale))
        if scale is not None:
            self.reshape(scaled(self.base_geometry, scale), self.brightness, scale)

    def announce(self, epoch: Epoch | None = None) -> None:
        self.pub_beacon.put(encode(self.beacon_message(epoch)))
        if epoch is None:
            self.next_announce = self.monotonic() + self.config.announce_period
            self.pub_area.put(encode(self.area_viz()))

    def area_viz(self) -> Viz:
        """The beacon's effective area and its disks' triangle in G (nothing while the beacon is dark),
        for the observer's page; the outline is computed once per geometry."""
        e = self.epochs.latest
        assert e is not None
        now = self.clock()
        if not e.projected_at(now):
            return Viz(t=now, frame="world", items=[])
        geometry = e.geometry or self.base_geometry
        key = (geometry, self.config.ceiling)
        outline = self._outlines.get(key)
        if outline is None:
            if len(self._outlines) >= 8:
                self._outlines.clear()
            outline = self._outlines[key] = area_outline_in_beacon(self.upward, geometry, self.config.ceiling)
        label = f"{self.config.beacon_id} epoch {e.number}"
        where = self.projected(e)
        disks = where.apply(geometry.points_in_beacon())
        return Viz(t=now, frame="world", items=[
            VizItem(wkt=polygon_wkt(area_in_global(outline, where)), label=label,
                    style={"color": "#4da3ff", "alpha": 0.5}),
            VizItem(wkt=polygon_wkt(disks), style={"color": "#4da3ff"}),
        ])

    def apply_pose(self, key: str, payload: bytes) -> PoseGlobal | None:
        try:
            robot_id = self.keys.parse(key).ids["robot"]
            msg = decode(PoseBeacon, payload, key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("beacon-frame pose", exc)
            return None
        if msg.beacon != self.config.beacon_id:
            self.ignored += 1  # relative to another navigator's beacon: that navigator converts it
            with self._lock:
                if self.table.hand_over(robot_id):
                    self.log.info("robot %s handed over to beacon %s", robot_id, msg.beacon)
            return None
        now = self.clock()
        if msg.t > now + int(self.config.max_future * 1e9):
            self.bad.record("beacon-frame pose", SchemaError(
                key, "t", msg.t, f"stamped {(msg.t - now) * 1e-9:.3g} s ahead of the navigator's clock "
                                 f"(at most {self.config.max_future:g} s)"))
            return None
        epoch = self.epochs.get(msg.epoch)
        if epoch is None:
            self.ignored_epoch += 1  # an epoch forgotten (or never announced): no beacon pose to convert with
            return None
        beacon_in_global = self.projected(epoch)
        try:
            robot_in_global = beacon_in_global.compose(Pose2(msg.x, msg.y, msg.theta))
        except ValueError as exc:  # within the schema's bounds, but not a pose that composes
            self.bad.record("beacon-frame pose", exc)
            return None
        with self._lock:
            fresh = self.table.update_pose(robot_id, robot_in_global, msg.t, msg.seq, msg.beacon, msg.age,
                                           received_ns=now)
        if not fresh:
            self.ignored += 1
            return None
        out = PoseGlobal(
            t=msg.t, x=robot_in_global.x, y=robot_in_global.y, theta=robot_in_global.theta,
            beacon=msg.beacon, navigator=self.config.id, seq=msg.seq,
            cov=None if msg.cov is None else rotate_covariance(msg.cov, beacon_in_global.theta),
            fix=msg.fix, age=msg.age, epoch=msg.epoch,
        )
        pub = self._pub_global.get(robot_id)
        if pub is None:
            pub = self._pub_global[robot_id] = self.declare_publisher(self.keys.robot_pose_global(robot_id))
        pub.put(encode(out))
        self.converted += 1
        return out

    def apply_foreign(self, key: str, payload: bytes) -> None:
        """Another navigator's global pose: its robot, listed in this navigator's answers too."""
        try:
            robot_id = self.keys.parse(key).ids["robot"]
            msg = decode(PoseGlobal, payload, key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("global pose", exc)
            return
        if msg.navigator == self.config.id:
            return  # its own
        now = self.clock()
        if msg.t > now + int(self.config.max_future * 1e9):
            self.bad.record("global pose", SchemaError(key, "t", msg.t, "stamped ahead of the navigator's clock"))
            return
        with self._lock:
            self.table.update_foreign(robot_id, Pose2(msg.x, msg.y, msg.theta), msg.t, msg.seq, msg.beacon,
                                      msg.navigator, msg.age, received_ns=now)

    def apply_alive(self, key: str, present: bool) -> None:
        try:
            robot_id = self.keys.parse(key).ids["id"]
        except KeyExprError as exc:
            self.bad.record("liveliness token", exc)
            return
        with self._lock:
            self.table.set_alive(robot_id, present, self.clock())
        self.log.info("robot %s %s", robot_id, "alive" if present else "lost (liveliness token gone)")

    # --- answers ----------------------------------------------------------------------------------

    def projected(self, e: Epoch) -> Pose2:
        """B in G as epoch ``e``'s beacon really lands: the projector's calibrated keystone
        (``navigator.keystone``) applied to where the navigator projects it from."""
        p = self.config.projector
        return beacon_as_projected(e.geometry or self.base_geometry, e.beacon_in_global, self.config.ceiling,
                                   lens_height=p.lens_height, tilt_x=p.tilt_x, tilt_y=p.tilt_y)

    def beacon_message(self, epoch: Epoch | None = None) -> Beacon:
        """The announcement of ``epoch`` (default: the latest), where its beacon lands."""
        c, e = self.config, epoch or self.epochs.latest
        assert e is not None
        g = e.geometry or self.base_geometry
        return Beacon(t=self.clock(), ceiling=c.ceiling, a=g.a, b=g.b, r=g.r, pose=list(self.projected(e).as_tuple()),
                      epoch=e.number, since=e.since, until=e.until, navigator=c.id)

    def state(self) -> SwarmState:
        with self._lock:
            return self.table.snapshot(
                self.clock(), navigator=self.config.id, beacon=self.config.beacon_id, dropped=self.bad.snapshot()
            )

    def status_fields(self) -> dict[str, Any]:
        counters = {"converted": self.converted, "ignored": self.ignored, "bad_input": self.bad.total,
                    "mailbox_dropped": self._events.dropped,
                    "robots_refused": self._events.refused + self.table.refused, "ignored_epoch": self.ignored_epoch,
                    "relocations": self.relocations, "reshaped": self.reshaped,
                    "handed_over": self.table.handed_over, "plans": self.plans}
        if self.body is not None:
            counters["external_fixes"] = self.body.fixes
        e = self.epochs.latest
        assert e is not None
        phase = self.relocation.phase
        return {"config": to_dict(self.config), "counters": counters,
                "mode": "serving" if phase is Phase.DONE else phase.value,
                "beacon": {"id": self.config.beacon_id, "epoch": e.number, "pose": list(self.projected(e).as_tuple()),
                           "since": e.since, "until": e.until, "scale": self.scale, "brightness": self.brightness}}
