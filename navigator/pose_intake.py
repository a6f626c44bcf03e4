"""What a navigator takes in: its robots' beacon-frame poses (converted to G with their own epoch's
beacon pose), the robots' liveliness and their task reports, each decoded,
checked and applied to the swarm's table; a bad one is counted and dropped without touching it.

Pure but for the table's lock: the daemon publishes the global poses it returns.
"""

from __future__ import annotations

import logging
import math
import threading
from collections.abc import Sequence
from typing import TypeVar

from navigator.config import NavigatorConfig
from navigator.pose_conversion import pose_global_wire, rotate_covariance
from navigator.projected_beacon import ProjectedBeacon
from navigator.swarm_state import SwarmStateTable
from swarm.core.daemon import WallClock
from swarm.core.errors import KeyExprError, SchemaError
from swarm.core.geometry import Pose2, wrap_angle
from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon, TaskReport
from swarm.core.runtime import BadInput
from swarm.core.schema import Schema, decode

M = TypeVar("M", bound=Schema)


class PoseIntake:
    """Applies poses and liveliness to ``table`` (under ``lock``, which its readers take too)."""

    def __init__(self, *, config: NavigatorConfig, keys: Keys, beacon: ProjectedBeacon, table: SwarmStateTable,
                 bad: BadInput, log: logging.Logger, clock: WallClock) -> None:
        self.config, self.keys, self.beacon, self.table = config, keys, beacon, table
        self.bad, self.log, self.clock = bad, log, clock
        self.lock = threading.Lock()
        self.converted = 0
        self.ignored = 0  # another beacon's, or not newer than the robot's entry
        self.ignored_epoch = 0  # of an epoch forgotten or never announced
        self.tasks: dict[str, TaskReport] = {}  # each robot's newest task report (at most max_robots)
        self.rates: dict[str, float | None] = {}  # each robot's fixes per second, as its newest pose says

    def _too_new(self, what: str, key: str, t: int, now: int) -> bool:
        """``t`` stamped more than ``max_future`` ahead of the navigator's clock: refused and counted
        (one stamped 2^63-1 froze its robot's entry)."""
        if t <= now + int(self.config.max_future * 1e9):
            return False
        self.bad.record(what, SchemaError(key, "t", t, f"stamped {(t - now) * 1e-9:.3g} s ahead of the navigator's "
                                                       f"clock (at most {self.config.max_future:g} s)"))
        return True

    def _decoded(self, what: str, cls: type[M], key: str, payload: bytes) -> tuple[str, M] | None:
        """(the robot of ``key``, the message), or None when either is bad (counted as ``what``)."""
        try:
            return self.keys.parse(key).ids["robot"], decode(cls, payload, key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record(what, exc)
            return None

    def pose(self, key: str, payload: bytes) -> tuple[str, bytes] | None:
        """One robot's pose in B (``poses`` of one)."""
        out = self.poses([(key, payload)])
        return out[0] if out else None

    def poses(self, batch: Sequence[tuple[str, bytes]]) -> list[tuple[str, bytes]]:
        """Robots' poses in B as (key, payload), in arrival order: (the robot, its pose in G encoded,
        to publish) for each that is new. A pose is left out when it is bad (counted), of another
        beacon (the robot handed over), of an unknown epoch, or not newer than the robot's entry.

        The daemon calls it with each pose as it arrives (a batch of one); bench/scale.py feeds it
        batches. Each epoch's B in G (with its cosine and sine) is taken once per batch, the table
        under one hold of its lock, and each pose in G encoded straight from its values (the very
        bytes of ``encode(PoseGlobal(...))``, a test holds it)."""
        now = self.clock()
        accepted: list[tuple[str, PoseBeacon, tuple[float, float, float, float, float]]] = []
        frames: dict[int, tuple[float, float, float, float, float] | None] = {}
        for key, payload in batch:
            got = self._decoded("beacon-frame pose", PoseBeacon, key, payload)
            if got is None:
                continue
            robot_id, msg = got
            if msg.beacon != self.config.beacon_id:
                self.ignored += 1  # relative to another navigator's beacon: that navigator converts it
                with self.lock:
                    if self.table.hand_over(robot_id):
                        self.log.info("robot %s handed over to beacon %s", robot_id, msg.beacon)
                continue
            if self._too_new("beacon-frame pose", key, msg.t, now):
                continue
            if msg.epoch in frames:
                frame = frames[msg.epoch]
            else:
                epoch = self.beacon.epochs.get(msg.epoch)
                b = self.beacon.projected(epoch) if epoch is not None else None
                frame = frames[msg.epoch] = None if b is None else (b.x, b.y, b.theta, math.cos(b.theta),
                                                                    math.sin(b.theta))
            if frame is None:
                self.ignored_epoch += 1  # no beacon pose to convert with
                continue
            accepted.append((robot_id, msg, frame))
        out: list[tuple[str, bytes]] = []
        navigator = self.config.id
        with self.lock:
            for robot_id, msg, (bx, by, bth, c, s) in accepted:
                x, y = bx + c * msg.x - s * msg.y, by + s * msg.x + c * msg.y
                if not (math.isfinite(x) and math.isfinite(y)):  # within the schema's bounds, but not composable
                    self.bad.record("beacon-frame pose", ValueError(f"{robot_id}: pose in G not finite"))
                    continue
                theta = wrap_angle(bth + msg.theta)
                if not self.table.update_pose(robot_id, Pose2(x, y, theta), msg.t, msg.seq, msg.beacon, msg.age,
                                              received_ns=now):
                    self.ignored += 1
                    continue
                self.rates[robot_id] = msg.rate  # as many robots as the table holds
                cov = None if msg.cov is None else rotate_covariance(msg.cov, bth, c, s)
                out.append((robot_id, pose_global_wire(msg, x, y, theta, navigator, cov)))
        self.converted += len(out)
        return out

    def task(self, key: str, payload: bytes) -> None:
        """A robot's task report: the newest per robot is kept (for as many robots as the table holds)."""
        got = self._decoded("task report", TaskReport, key, payload)
        if got is None:
            return
        robot_id, msg = got
        if self._too_new("task report", key, msg.t, self.clock()):
            return
        known = self.tasks.get(robot_id)
        if known is None and len(self.tasks) >= self.config.max_robots:
            self.bad.record("task report", ValueError(f"{robot_id}: more than {self.config.max_robots} robots"))
            return
        if known is None or msg.t >= known.t:
            self.tasks[robot_id] = msg

    def tasks_done(self, since_ns: int) -> bool:
        """Every robot this navigator serves now (alive, under its beacon, not lost) reported its task
        done at ``since_ns`` or later, and it serves at least one."""
        served = [rid for rid, (_, _, lost) in self.served().items() if not lost]
        return bool(served) and all((m := self.tasks.get(rid)) is not None and m.state == "done" and m.t >= since_ns
                                    for rid in served)

    def served(self) -> dict[str, tuple[float, float, bool]]:
        """The robots this navigator serves (alive, under its beacon): their latest (x, y) in G and
        whether they are lost (no fresh pose)."""
        with self.lock:
            snap = self.table.snapshot(self.clock(), navigator=self.config.id, beacon=self.config.beacon_id,
                                       dropped={})
        return {rid: (r.x, r.y, r.lost) for rid, r in snap.robots.items() if r.x is not None and r.y is not None
                and r.alive}

    def served_count(self) -> int:
        """How many robots ``served`` would give, without building the snapshot (a mobile navigator
        with ``leave_empty`` asks at every control step)."""
        with self.lock:
            return sum(1 for e in self.table.entries.values() if e.pose is not None and e.alive)

    def forget(self, robot_id: str) -> None:
        """A robot the table forgot (lost for ``expire_after``): its task and fix rate go too."""
        self.tasks.pop(robot_id, None)
        self.rates.pop(robot_id, None)

    def alive(self, key: str, present: bool) -> None:
        """A robot's liveliness token appeared (``present``) or went."""
        try:
            robot_id = self.keys.parse(key).ids["id"]
        except KeyExprError as exc:
            self.bad.record("liveliness token", exc)
            return
        with self.lock:
            self.table.set_alive(robot_id, present, self.clock())
        self.log.info("robot %s %s", robot_id, "alive" if present else "lost (liveliness token gone)")
