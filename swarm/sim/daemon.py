"""``swarm sim``: the simulated world on zenoh, in real time.

Every physics tick it applies the wheel commands received on ``sim/wheels/{id}``, advances the
robots, and publishes ``sim/truth/{id}`` and ``sim/encoders/{id}`` stamped with the tick's time;
at the camera rate it renders each robot's upward frame at that same instant and publishes it on
``sim/camera/{id}``, so a pose computed from a frame can be checked against truth at its ``t``.
With ``scene.fixtures`` the ceiling has the sites' fixtures (swarm.sim.ceilings), lit by
``scene.lighting``; ``sim/lighting?set=C3`` switches the lighting live (answers the lighting).
With ``overhead.enabled`` it also renders the observer's overhead camera (``OverheadFeed``) in a
thread of its own, on that camera's own clock, in the world of the ``overhead.*`` realism keys
(``profile``: realistic or ideal, swarm.sim.profiles): frames on ``sim/overhead/{oid}`` with ``t``
the exposure's start and ``seq`` the capture index (it jumps over a dropped frame, repeats for a
doubled one).
The lighting's effects (``scene.lamp_level``, ``failing_lamp``/``flicker``, ``day_swing``/``day_period``)
are drawn per frame (seeded) and each robot's camera has its own auto-exposure (``scene.auto_exposure``).
"""

from __future__ import annotations

import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import zenoh

from navigator.projector import WHITE, luma
from robot.motor_controller_sim import MotorControllerServer
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.config import checked
from swarm.core.daemon import Daemon
from swarm.core.errors import ConfigError, KeyExprError, SchemaError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.kinematics import body_speeds
from swarm.core.mailbox import Mailbox
from swarm.core.messages import Projection
from swarm.core.runtime import BadInput, reply
from swarm.core.schema import decode, encode
from swarm.core.sim_messages import CameraFrame, Encoders, SimLighting, Truth, WheelCommand
from swarm.sim.auto_exposure import AutoExposure
from swarm.sim.ceilings import CeilingScene, light_at, scene_for
from swarm.sim.config import SimConfig
from swarm.sim.lighting import lighting
from swarm.sim.overhead_feed import OverheadFeed
from swarm.sim.render import CeilingRenderer, RenderParams
from swarm.sim.world import Arena, World


def initial_poses(config: SimConfig) -> dict[str, Pose2]:
    """The first robots at ``robot_starts``; the others at seeded start poses within
    ``start_radius`` of the beacon origin, random headings (the same ones whatever the starts)."""
    rng = np.random.default_rng(config.seed)
    bx, by, _ = config.beacon.pose
    poses = {}
    for i, rid in enumerate(config.robots):
        radius = config.start_radius * math.sqrt(float(rng.uniform()))
        angle = float(rng.uniform(-math.pi, math.pi))
        heading = float(rng.uniform(-math.pi, math.pi))
        poses[rid] = Pose2(*config.robot_starts[i]) if i < len(config.robot_starts) else \
            Pose2(bx + radius * math.cos(angle), by + radius * math.sin(angle), heading)
    return poses


class SimDaemon(Daemon):
    """The simulated world in real time (the host's monotonic clock: it drives the motor controllers too)."""

    role = "sim"

    def __init__(
        self, *, session: zenoh.Session, config: SimConfig, camera_info: CameraInfo, keys: Keys,
        bad_input: BadInput, log: logging.Logger,
    ) -> None:
        super().__init__(session=session, keys=keys, id=config.id, bad_input=bad_input, log=log)
        self.config = checked(config, "SimConfig")
        arena = Arena(*config.arena)
        self.world = World(
            arena=arena, robots=initial_poses(config), wheel_base=config.wheel_base,
            motor_timeout=config.motor_timeout,
        )
        b = config.beacon
        wheel_rng = np.random.default_rng([config.seed, 29])
        starts = [b.pose, *config.navigator_starts]
        for nid, start in zip(config.navigators, starts):  # a mobile navigator's body starts where its beacon is
            e = config.navigator_wheel_error
            scale = (1.0 + float(wheel_rng.uniform(-e, e)), 1.0 + float(wheel_rng.uniform(-e, e)))
            self.world.add_body(nid, Pose2(*start), config.navigator_wheel_base, enc_scale=scale)
        self.renderer = CeilingRenderer(
            camera=UpwardCamera(camera_info, h_cam=config.h_cam), ceiling_height=config.ceiling,
            geometry=BeaconGeometry(b.a, b.b, b.r), beacon_in_world=Pose2(*b.pose),
            extent=config.arena, params=RenderParams(noise_sigma=config.noise_sigma), seed=config.seed,
            show_beacon=not config.navigators,  # a mobile navigator's is dark until its projector says
            projector=b.optics(),
        )
        self._projections: Mailbox[tuple[str, Projection]] = Mailbox(64)
        self.projections: dict[str, Projection] = {}  # each mobile navigator's projector's state
        self.scene: CeilingScene | None = None
        self.lighting = config.scene.lighting
        self._light_rng = np.random.default_rng(config.seed + 1)  # flicker, drawn per frame
        self._light_key: tuple[str, float, float, int, float] | None = None
        self._exposure: dict[str, AutoExposure] = {}
        if config.scene.fixtures:
            self.scene = scene_for(self.renderer)
            if config.scene.failing_lamp >= len(self.scene.lamps):
                raise ConfigError(f"scene.failing_lamp {config.scene.failing_lamp}: the ceiling has "
                                  f"{len(self.scene.lamps)} lamps (0..{len(self.scene.lamps) - 1}, or -1 for none)")
            self._light(0.0)
            if config.scene.auto_exposure:
                self._exposure = {rid: AutoExposure() for rid in config.robots}
        self._lightings: Mailbox[str] = Mailbox(4)
        self.overhead = (OverheadFeed(config, seed=config.seed, start=time.monotonic())
                         if config.overhead.enabled else None)
        self._wheels: Mailbox[tuple[str, WheelCommand]] = Mailbox(256)
        self.motor_server: MotorControllerServer | None = None
        self._world_lock = threading.Lock()  # the motor controllers' thread drives and reads the world too
        self._positions = {rid: (r.pose.x, r.pose.y) for rid, r in self.world.robots.items()}
        self.world_time = time.monotonic()
        self.frames = 0
        self.ticks = 0
        self.overhead_errors = 0  # captures lost to an exception in the overhead camera's thread
        self._last = self._next_tick = self._next_frame = 0.0

    def declare(self) -> None:
        k = self.keys
        self.pub_truth = {rid: self.declare_publisher(k.sim_truth(rid)) for rid in self.world.robots}
        self.pub_enc = {rid: self.declare_publisher(k.sim_encoders(rid)) for rid in self.world.robots}
        self.pub_cam = {rid: self.declare_publisher(k.sim_camera(rid)) for rid in self.config.robots}
        if self.overhead is not None:
            self.pub_overhead = self.declare_publisher(k.sim_overhead(self.config.overhead.id))
        self.declare_subscriber(k.pattern("sim_wheels"), self._on_wheels)
        for nid in self.config.navigators:
            self.declare_subscriber(k.sim_projector(nid), self._on_projection)
        self.declare_queryable(k.sim_lighting(), self._on_lighting, rate=(5.0, 5))
        if self.config.motor_ports:
            self.motor_server = MotorControllerServer(log=self.log)
            self.on_close(self.motor_server.close)
            for rid, port in zip(self.config.robots, self.config.motor_ports):
                on_wheels, read_encoders = self._controller_callbacks(rid)
                served = self.motor_server.serve(port, name=rid, timeout=0.3, on_wheels=on_wheels,
                                                 read_encoders=read_encoders)
                self.log.info("robot %s: motor controller on %s", rid, served.url)
            # its own thread: replies come at once, so the driver maps controller time to host time
            # within a fraction of a millisecond, and the fused pose inherits that timing
            self.motor_server.start()

    def status_fields(self) -> dict[str, Any]:
        c = self.config
        return {"config": {"robots": list(c.robots), "seed": c.seed, "profile": c.profile, "camera_hz": c.camera_hz},
                "counters": {"frames": self.frames, "ticks": self.ticks, "bad_input": self.bad.total,
                             **self._overhead_counters(), **self._controller_counters()},
                "mode": "running"}

    def farewell(self) -> str:
        return f"sim stopped after {self.ticks} ticks, {self.frames} frame sets"

    def _controller_counters(self) -> dict[str, int]:
        """Per simulated motor controller: its watchdog's trips and the longest gap between commands (ms)."""
        out: dict[str, int] = {}
        for served in self.motor_server.controllers if self.motor_server is not None else ():
            out[f"motor_{served.name}_watchdog_trips"] = served.device.watchdog_trips
            out[f"motor_{served.name}_max_gap_ms"] = round(served.device.max_gap * 1e3)
        return out

    def _overhead_counters(self) -> dict[str, int]:
        o = self.overhead
        if o is None:
            return {}
        return {"overhead_frames": o.frame, "overhead_dropped": o.dropped, "overhead_doubled": o.doubled,
                "overhead_errors": self.overhead_errors}

    def _controller_callbacks(
        self, robot_id: str
    ) -> tuple[Callable[[float, float], None], Callable[[], tuple[float, float]]]:
        """What a robot's simulated motor controller drives and reads: its wheels in the world."""
        robot = self.world.robots[robot_id]

        # The world is advanced to the moment of every command and reading, so the wheels' speeds
        # change exactly when commanded and an encoder reading is exact at its time stamp: with a
        # 48 mm wheel base, a millimetre of inconsistency is a degree of odometry heading.
        def on_wheels(left: float, right: float) -> None:
            with self._world_lock:
                now = time.monotonic()
                self._advance(now)
                self.world.command(robot_id, left, right, now)

        def read_encoders() -> tuple[float, float]:
            with self._world_lock:
                self._advance(time.monotonic())
                return robot.enc_left, robot.enc_right

        return on_wheels, read_encoders

    def _advance(self, now: float, max_dt: float = 0.1) -> None:
        """Integrate the world up to ``now`` (monotonic s); call with the world lock held."""
        dt = now - self.world_time
        if dt > 0:
            self.world.step(now, min(dt, max_dt))
            self.world_time = now

    def _on_lighting(self, query: zenoh.Query) -> None:
        """``sim/lighting`` answers the lighting; ``?set=C3`` switches to C3 from the next frame on."""
        wanted = query.parameters.get("set")
        name = self.lighting
        if wanted:
            if self.scene is None:
                query.reply_err("the sim's ceiling has no fixtures to light (scene.fixtures=true)")
                return
            try:
                light = lighting(wanted)
            except ConfigError as exc:
                query.reply_err(str(exc))
                return
            self._lightings.put(light.name)
            name = light.name
        reply(query, self.keys.sim_lighting(), SimLighting(t=time.time_ns(), lighting=name,
                                                          description=lighting(name).description))

    def set_lighting(self, name: str) -> None:
        """Light the ceiling with ``name`` (C1..C8) from the next frame on (in the render thread)."""
        if self.scene is not None and name != self.lighting:
            self.lighting = name
            self._light(time.monotonic() - self.started)
            self.log.info("lighting %s: %s", name, lighting(name).description)

    def _light(self, t_s: float) -> None:
        """The ceiling's texture under the lighting and its effects at ``t_s`` s since the start."""
        if self.scene is None:
            return
        c = self.config.scene
        state = light_at(self.lighting, t_s, self._light_rng, lamp_level=c.lamp_level, failing_lamp=c.failing_lamp,
                         flicker=c.flicker, day_swing=c.day_swing, day_period_s=c.day_period)
        if state.key() != self._light_key:
            self.renderer.set_texture(self.scene.texture(state))
            self._light_key = state.key()

    def _on_projection(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            self._projections.put((key, decode(Projection, sample.payload.to_bytes(), key)))
        except SchemaError as exc:
            self.bad.record("projection", exc)

    def project(self, navigator_poses: dict[str, Pose2]) -> None:
        """Light each mobile navigator's beacon above its body as its projector's newest state says
        (the first navigator's is the renderer's own beacon, the others' more beacons)."""
        for key, msg in self._projections.drain():
            nid = key.rsplit("/", 1)[-1]
            known = self.projections.get(nid)
            if known is None or msg.t >= known.t:
                self.projections[nid] = msg
        for i, nid in enumerate(self.config.navigators):
            p = self.projections.get(nid)
            if p is None:
                continue
            try:
                geometry = BeaconGeometry(p.a, p.b, p.r)
            except ConfigError as exc:
                self.bad.record("projection", exc)
                del self.projections[nid]
                continue
            # the robots' grey cameras see the light's luma
            colour = (p.colour[0], p.colour[1], p.colour[2]) if len(p.colour) == 3 else WHITE
            self.renderer.set_beacon(geometry, navigator_poses[nid], shown=p.on,
                                     brightness=p.brightness * luma(colour), name="" if i == 0 else nid)

    def _on_wheels(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            robot_id = self.keys.parse(key).ids["robot"]
            self._wheels.put((robot_id, decode(WheelCommand, sample.payload.to_bytes(), key)))
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("wheel command", exc)

    def tick(self, now: float, dt: float, t_ns: int, render: bool) -> None:
        """Advance the world to ``now``, apply wheel commands, publish truth, encoders and frames."""
        with self._world_lock:  # a snapshot at ``now``: the controllers' thread moves the world too
            self._advance(now, max_dt=dt)
            for robot_id, cmd in self._wheels.drain():
                if not self.world.command(robot_id, cmd.left, cmd.right, now):
                    self.bad.record("wheel command", KeyError(f"no simulated robot {robot_id!r}"))
            state = {rid: (r.pose, r.enc_left, r.enc_right, r.left, r.right) for rid, r in self.world.robots.items()}
        self.ticks += 1
        for rid, (p, enc_left, enc_right, _, _) in state.items():
            self.pub_truth[rid].put(encode(Truth(t=t_ns, x=p.x, y=p.y, theta=p.theta)))
            self.pub_enc[rid].put(encode(Encoders(t=t_ns, left=enc_left, right=enc_right)))
        for name in self._lightings.drain():
            self.set_lighting(name)
        if render:
            c = self.config
            self._light(now - self.started)
            if c.navigators:
                self.project({nid: state[nid][0] for nid in c.navigators})
            for rid, (p, _, _, left, right) in state.items():
                if rid in c.navigators:
                    continue  # a navigator's body has no upward camera
                v, w = body_speeds(left, right, c.wheel_base)
                ae = self._exposure.get(rid)
                image = self.renderer.render(p, velocity=(v, w), exposure=c.exposure, subframes=c.subframes,
                                             gain=1.0 if ae is None else ae.gain)
                if ae is not None:
                    ae.update(image)
                self.pub_cam[rid].put(encode(CameraFrame(
                    t=t_ns, seq=self.frames, width=image.shape[1], height=image.shape[0],
                    encoding="mono8", data=image.tobytes(),
                )))
            self.frames += 1
        self._positions = {rid: (p.x, p.y) for rid, (p, *_rest) in state.items() if rid not in self.config.navigators}

    def render_overhead(self) -> None:
        """The due capture of the overhead camera (LEDs blinking their codes), with the robots where
        they are at its exposure's start; published with ``t`` that instant, unless dropped."""
        if self.overhead is None:
            return
        with self._world_lock:
            now = time.monotonic()
            self._advance(now)
            positions = {rid: (r.pose.x, r.pose.y) for rid, r in self.world.robots.items()}
        t_ns = time.time_ns()
        seq, t_capture, images = self.overhead.capture(positions)
        t_ns -= round((now - t_capture) * 1e9)  # the exposure's start (we render a little after it)
        for image in images:
            self.pub_overhead.put(encode(CameraFrame(
                t=t_ns, seq=seq, width=image.shape[1], height=image.shape[0], encoding="bgr8", data=image.tobytes(),
            )))

    def run(self, stop: threading.Event) -> None:
        self.begin()
        camera = None
        if self.overhead is not None:  # its own thread, so its captures keep time while robot frames render
            camera = threading.Thread(target=self._overhead_loop, args=(stop,), name="sim-overhead", daemon=True)
            camera.start()
        try:
            with self.watching(stop):
                while not stop.is_set():
                    self.step(stop.wait)
                    self.beat()
        finally:
            stop.set()
            if camera is not None:
                camera.join(timeout=5.0)

    def begin(self) -> None:
        """The clocks start now: the first tick, frame and overhead capture are due at once."""
        self._last = self._next_tick = self._next_frame = time.monotonic()
        if self.overhead is not None:
            self.overhead.start = self._last

    def step(self, wait: Callable[[float], object] = time.sleep) -> None:
        """Wait (with ``wait``) for the next physics tick and do it (a camera frame set when one is due)."""
        wait(max(0.0, self._next_tick - time.monotonic()))
        now = time.monotonic()
        if now >= self._next_tick:
            render = now >= self._next_frame
            self.tick(now, min(now - self._last, 0.1), time.time_ns(), render)
            self._last = now
            self._next_tick = max(self._next_tick + 1.0 / self.config.physics_hz, now - 1.0 / self.config.physics_hz)
            if render:
                self._next_frame = max(self._next_frame + 1.0 / self.config.camera_hz, now)

    def _overhead_loop(self, stop: threading.Event) -> None:
        """The overhead camera's thread: each capture when it is due, until ``stop``. An error in a
        capture is logged and counted, and the camera goes on with the next one."""
        assert self.overhead is not None
        while not stop.is_set():
            stop.wait(max(0.0, self.overhead.due - time.monotonic()))
            if stop.is_set():
                return
            try:
                self.serve_overhead()
            except Exception:  # a daemon keeps running: the camera loses this capture, not the rest
                self.overhead_errors += 1
                self.log.exception("overhead capture failed (%d so far)", self.overhead_errors)
                stop.wait(1.0 / self.overhead.fps)

    def serve_overhead(self) -> None:
        """The overhead camera's capture, if one is due. The camera keeps its own clock: captures at
        start + k / fps (+ jitter); a late one is rendered late, and one more than a frame late is
        lost, as a busy camera loses it."""
        if self.overhead is None:
            return
        now = time.monotonic()
        if now < self.overhead.due:
            return
        while self.overhead.due < now - 1.0 / self.overhead.fps:
            self.overhead.skip()
        self.render_overhead()
