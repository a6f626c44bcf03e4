"""``swarm observer run``: the live observer daemon.

Frames come from a camera port (the simulator's overhead camera on ``sim/overhead/{id}``, or an
OpenCV source); each goes through ``Observer.process`` at its capture time; every identified
robot is published on ``observer/{id}/track/{robot}`` (pixel and world position, heading or
nil). Robots' odometry (``robot/*/odom``) feeds the heading filter so heading holds through
turns in place. Holds ``alive/observer/{id}`` and serves ``observer/{id}/status``.
"""

from __future__ import annotations

import logging
import time
from collections import Counter
from dataclasses import dataclass
from typing import Any

import zenoh

from observer.observer import Observer, TrackReport
from observer.web import ObserverWeb
from swarm.core.camera_feed import ZenohCamera
from swarm.core.config import checked
from swarm.core.daemon import Daemon, Monotonic, WallClock
from swarm.core.errors import KeyExprError, SchemaError
from swarm.core.keys import Keys
from swarm.core.mailbox import Mailbox
from swarm.core.messages import Odom, Track
from swarm.core.runtime import BadInput
from swarm.core.schema import decode, encode


@dataclass(frozen=True)
class ObserverConfig:
    id: str = "o1"
    camera: str = "sim"  # "sim": the simulator's overhead camera; else an OpenCV source (device, file, URL)
    keys_file: str = ""  # the keys file: the robots' LED blink codes (conventions.md)
    homography_file: str = ""  # H_image_to_world of this camera (conventions.md)
    colours_file: str = ""  # a trained blue/green classifier (swarm observer calibrate-colors); empty: default
    camera_file: str = ""  # the camera's lens (camera_info YAML); empty: no distortion


class SimOverheadCamera(ZenohCamera):
    """The simulator's overhead camera as a camera port: BGR frames from ``sim/overhead/{id}``."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, observer_id: str, bad_input: BadInput) -> None:
        super().__init__(session=session, key=keys.sim_overhead(observer_id), bad_input=bad_input, keep=2,
                         colour=True, what="overhead frame")


class ObserverDaemon(Daemon):
    role = "observer"

    def __init__(self, *, session: zenoh.Session, config: ObserverConfig, camera: SimOverheadCamera,
                 observer: Observer, keys: Keys, bad_input: BadInput, log: logging.Logger,
                 web: ObserverWeb | None = None, clock: WallClock = time.time_ns,
                 monotonic: Monotonic = time.monotonic) -> None:
        super().__init__(session=session, keys=keys, id=config.id, bad_input=bad_input, log=log, clock=clock,
                         monotonic=monotonic)
        self.web = web
        self.config = checked(config, "ObserverConfig")
        self.camera = camera
        self.observer = observer
        self.on_close(camera.close)
        self.counters: Counter[str] = Counter()
        self.identified: dict[str, float] = {}  # robot -> seconds from the first frame to its first identification
        self._first_frame_t: float | None = None
        self._odom: Mailbox[tuple[str, Odom]] = Mailbox(1024)
        self._pubs: dict[str, zenoh.Publisher] = {}

    def declare(self) -> None:
        self.declare_subscriber(self.keys.pattern("robot_odom"), self._on_odom)
        self.on_close(self._pubs.clear)

    def close(self) -> None:
        try:
            if self.web is not None:
                self.web.close()  # first: its page may command robots through this session
        finally:
            super().close()

    def _on_odom(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            self._odom.put((self.keys.parse(key).ids["robot"], decode(Odom, sample.payload.to_bytes(), key)))
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("odometry", exc)

    def step(self) -> list[TrackReport]:
        frame = self.camera.read(0.1)
        for robot_id, odom in self._odom.drain():
            self.observer.feed_odometry(robot_id, odom.t * 1e-9, odom.theta, odom.w, odom.v)
        if frame is None:
            return []
        self.counters["frames"] += 1
        t = frame.t_ns * 1e-9
        if self._first_frame_t is None:
            self._first_frame_t = t
        reports = self.observer.process(frame.image, t)
        if self.web is not None:
            self.web.on_frame(frame.image, reports, frame.t_ns)
        for r in reports:
            if r.id is None:
                continue
            if r.id not in self.identified:
                self.identified[r.id] = t - self._first_frame_t
                self.log.info("identified %s at (%.2f, %.2f) m, %.1f s after the first frame", r.id, r.x, r.y,
                              self.identified[r.id])
            pub = self._pubs.get(r.id)
            if pub is None:
                pub = self._pubs[r.id] = self.declare_publisher(self.keys.observer_track(self.config.id, r.id))
            pub.put(encode(Track(t=frame.t_ns, u=r.u, v=r.v, x=r.x, y=r.y, theta=r.theta)))
            self.counters["tracks_published"] += 1
        return reports

    def status_fields(self) -> dict[str, Any]:
        stats = {k: int(v) for k, v in self.observer.stats().items() if isinstance(v, (int, float))}
        counters = {**stats, **self.counters, "bad_input": self.bad.total,
                    "frames_missed": self.camera.skipped}  # came while the loop was busy: never tracked
        if self.web is not None:
            counters.update(self.web.stats())
        c = self.config
        return {"config": {"camera": c.camera, "keys_file": c.keys_file, "camera_file": c.camera_file,
                           "homography_file": c.homography_file, "identified": sorted(self.identified),
                           "identified_after_s": {r: round(s, 3) for r, s in sorted(self.identified.items())}},
                "counters": counters, "mode": "tracking"}

    def farewell(self) -> str:
        return f"observer {self.id} stopped: {dict(self.counters)}"
