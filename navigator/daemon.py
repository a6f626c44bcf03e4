"""The navigator daemon: ``beacon/{bid}`` announcements, beacon-frame -> global poses, ``state``.

Callbacks only post raw events to a mailbox with one bounded queue per robot key
(``FairMailbox``: a robot that floods its own key drops only its own poses); ``step()`` decodes,
validates and applies them on the daemon's own thread, so a malformed payload is counted and
dropped without touching the state. A pose stamped more than ``max_future`` seconds ahead of the
navigator's clock is refused and counted (one stamped 2^63-1 froze its robot's entry); robots
lost for ``expire_after`` seconds are forgotten. Conversion (conventions.md): T_GR = T_GB * T_BR.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import zenoh

from navigator.config import NavigatorConfig
from navigator.swarm_state import SwarmStateTable
from swarm.core.beacon import BeaconGeometry
from swarm.core.config import checked, to_dict
from swarm.core.daemon import Daemon, Monotonic, WallClock
from swarm.core.errors import KeyExprError, SchemaError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.mailbox import FairMailbox, Mailbox
from swarm.core.messages import Beacon, PoseBeacon, PoseGlobal, SwarmState
from swarm.core.runtime import BadInput, reply
from swarm.core.schema import decode, encode

POSES_PER_ROBOT = 64  # queued per robot between steps: a robot flooding its key drops its own oldest


def rotate_covariance(cov_in_beacon: list[float], phi: float) -> list[float]:
    """A pose covariance (3x3 row-major) of (x, y, theta) in B, expressed in G (B turned by phi in G)."""
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = rot @ np.array(cov_in_beacon).reshape(3, 3) @ rot.T
    return [float(v) for v in out.ravel()]


@dataclass(frozen=True)
class Event:
    kind: str  # "pose" or "alive"
    key: str
    payload: bytes = b""
    present: bool = True  # for "alive": PUT (True) or DELETE (False)


class NavigatorDaemon(Daemon):
    role = "navigator"

    def __init__(
        self, *, session: zenoh.Session, config: NavigatorConfig, keys: Keys, bad_input: BadInput,
        log: logging.Logger, clock: WallClock = time.time_ns, monotonic: Monotonic = time.monotonic,
    ) -> None:
        BeaconGeometry(config.a, config.b, config.r)  # validates the geometry
        super().__init__(session=session, keys=keys, id=config.id, bad_input=bad_input, log=log, clock=clock,
                         monotonic=monotonic)
        self.config = checked(config, "NavigatorConfig")
        self.beacon_in_global = Pose2(*config.beacon_pose)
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

    def declare(self) -> None:
        k, c = self.keys, self.config
        self.pub_beacon = self.declare_publisher(k.beacon(c.beacon_id))
        self.declare_queryable(k.beacon(c.beacon_id), self._on_beacon_query)
        self.declare_queryable(k.state(), self._on_state_query)
        self.declare_subscriber(k.pattern("robot_pose_beacon"), self._on_pose)
        self.declare_liveliness_subscriber(k.pattern("alive", role="robot"), self._on_alive, history=True)
        self.on_close(self._pub_global.clear)

    # --- callbacks: post only ---------------------------------------------------------------------

    def _on_pose(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        self._events.put(key, Event("pose", key, sample.payload.to_bytes()))

    def _on_alive(self, sample: zenoh.Sample) -> None:
        self._liveliness.put(Event("alive", str(sample.key_expr), present=sample.kind == zenoh.SampleKind.PUT))

    def _on_state_query(self, query: zenoh.Query) -> None:
        reply(query, self.keys.state(), self.state())

    def _on_beacon_query(self, query: zenoh.Query) -> None:
        reply(query, self.keys.beacon(self.config.beacon_id), self.beacon_message())

    # --- the work ---------------------------------------------------------------------------------

    def step(self) -> None:
        wait = max(0.0, min(self.next_announce - self.monotonic(), 0.1))
        self._events.wait(wait)
        events = self._liveliness.drain() + self._events.drain()
        for ev in events:
            if ev.kind == "pose":
                self.apply_pose(ev.key, ev.payload)
            else:
                self.apply_alive(ev.key, ev.present)
        if self.monotonic() >= self.next_announce:
            self.pub_beacon.put(encode(self.beacon_message()))
            self.next_announce = self.monotonic() + self.config.announce_period
            with self._lock:
                gone = self.table.expire(self.clock())
            for rid in gone:
                self.log.info("robot %s forgotten: lost for over %.0f s", rid, self.config.expire_after)

    def apply_pose(self, key: str, payload: bytes) -> PoseGlobal | None:
        try:
            robot_id = self.keys.parse(key).ids["robot"]
            msg = decode(PoseBeacon, payload, key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("beacon-frame pose", exc)
            return None
        if msg.beacon != self.config.beacon_id:
            self.ignored += 1  # relative to another navigator's beacon: that navigator converts it
            return None
        now = self.clock()
        if msg.t > now + int(self.config.max_future * 1e9):
            self.bad.record("beacon-frame pose", SchemaError(
                key, "t", msg.t, f"stamped {(msg.t - now) * 1e-9:.3g} s ahead of the navigator's clock "
                                 f"(at most {self.config.max_future:g} s)"))
            return None
        try:
            robot_in_global = self.beacon_in_global.compose(Pose2(msg.x, msg.y, msg.theta))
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
            cov=None if msg.cov is None else rotate_covariance(msg.cov, self.beacon_in_global.theta),
            fix=msg.fix, age=msg.age,
        )
        pub = self._pub_global.get(robot_id)
        if pub is None:
            pub = self._pub_global[robot_id] = self.declare_publisher(self.keys.robot_pose_global(robot_id))
        pub.put(encode(out))
        self.converted += 1
        return out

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

    def beacon_message(self) -> Beacon:
        c = self.config
        return Beacon(t=self.clock(), ceiling=c.ceiling, a=c.a, b=c.b, r=c.r, pose=list(c.beacon_pose))

    def state(self) -> SwarmState:
        with self._lock:
            return self.table.snapshot(
                self.clock(), navigator=self.config.id, beacon=self.config.beacon_id, dropped=self.bad.snapshot()
            )

    def status_fields(self) -> dict[str, Any]:
        counters = {"converted": self.converted, "ignored": self.ignored, "bad_input": self.bad.total,
                    "mailbox_dropped": self._events.dropped,
                    "robots_refused": self._events.refused + self.table.refused}
        return {"config": to_dict(self.config), "counters": counters, "mode": "serving"}
