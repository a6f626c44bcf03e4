"""``ObserverWeb``: the observer's page put together. It keeps the tracked poses and the homography,
draws the overlay on each frame while someone watches (in the painter's thread, ``painter``, so
that drawing never slows tracking), routes the HTTP requests (``handle``) and
applies the page's actions; the parts are the zenoh cache (``cache``), the JPEG and MJPEG path
(``mjpeg``), the typed actions (``actions``), the HTTP server (``server``) and the page's files
(``assets``, ``static/``). The URLs and their JSON are in ``observer.web``'s docstring.
"""

from __future__ import annotations

import logging
import ssl
import threading
import time
from collections import deque
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from typing import Any

import numpy as np
import numpy.typing as npt
import zenoh

from observer.homography import (
    adjust_world_frame,
    apply_homography,
    calibrate_homography,
    calibration_errors,
    check_homography,
    save_homography,
)
from observer.image_plane import ImagePlane
from observer.observer import TrackReport
from observer.overlay import OverlaySettings, class_names, draw_overlay, world_to_robot
from observer.web.actions import Action, AdjustFrame, Calibrate, SendCommand, SendWaypoint, SetClass, parse_action
from observer.web.assets import load_static
from observer.web.auth import PageAuth
from observer.web.cache import CommandSender, RobotCache
from observer.web.errors import (
    ConflictError,
    ForbiddenError,
    MediaTypeError,
    NotFoundError,
    PageError,
    RequestError,
    UnansweredError,
    UnauthorizedError,
)
from observer.web.mjpeg import CONTENT_TYPE, LatestFrame, encode_jpeg, mjpeg_stream
from observer.web.painter import Painter
from observer.web.server import HttpServer, Request, Response, json_response
from swarm.core.camera import CameraInfo
from swarm.core.errors import ConfigError, SchemaError
from swarm.core.keys import Keys, check_id
from swarm.core.messages import Command, CommandAck
from swarm.core.runtime import BadInput

IDLE_AFTER_S = 3.0  # no viewer for this long: stop drawing the overlay (the poses are still kept)

U8Image = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class _Pose:
    id: str
    u: float
    v: float
    x: float
    y: float
    theta: float | None
    t: float


@dataclass(frozen=True)
class _Paint:
    """What the painter draws one frame from."""

    frame_bgr: U8Image
    reports: list[TrackReport]
    history: dict[str, list[tuple[float, float]]]
    H: FloatArray
    t_ns: int


class ObserverWeb:
    """The observer's HTTP page and overlay (see ``observer.web``)."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, observer_id: str, H_image_to_world: npt.ArrayLike,
                 host: str = "127.0.0.1", port: int = 8080, settings: OverlaySettings | None = None,
                 bad_input: BadInput | None = None, log: logging.Logger | None = None,
                 jpeg_quality: int = 80, homography_file: str | None = None,
                 on_homography: Callable[[FloatArray], None] | None = None, lens: CameraInfo | None = None,
                 names: Iterable[str] = (), auth: PageAuth | None = None, commands: bool = False,
                 tls: ssl.SSLContext | None = None) -> None:
        self.keys = keys
        self.commands = commands  # may the page command robots and change H (stop, resume, waypoints, calibration)
        self.observer_id = check_id(observer_id, "observer id")
        self.H = check_homography(H_image_to_world, "H_image_to_world")
        self.lens = lens  # the camera's distortion: H is on undistorted pixels, the page shows the frames as seen
        self.homography_file = homography_file  # where a calibration from the page is saved
        self.on_homography = on_homography  # the tracker's setter: a calibration from the page is used at once
        self.settings = settings or OverlaySettings()
        self.log = log or logging.getLogger(f"observer.{observer_id}.web")
        self.bad = bad_input or BadInput(self.log)
        self.jpeg_quality = jpeg_quality
        self.cache = RobotCache(session=session, keys=keys, bad_input=self.bad, on_class=self.settings.register)
        self.sender = CommandSender(session=session, keys=keys)
        self.frames = LatestFrame()
        self.painter: Painter[_Paint] = Painter(self._paint, log=self.log)  # the overlay, off the tracking loop
        self._static = load_static()
        self.server = HttpServer(handle=self.handle, on_refused=self._refused, host=host, port=port, log=self.log,
                                 names=names,  # the other names it is reached by, for the Host check
                                 auth=auth, login_page=self._static["/login"][0], tls=tls)
        self._lock = threading.Lock()  # H, the poses and their history, the counters
        self._poses: dict[str, _Pose] = {}
        self._history: dict[str, deque[tuple[float, float]]] = {}
        self.counters = {"frames": 0, "commands": 0, "waypoints": 0, "calibrations": 0}

    # --- lifecycle ------------------------------------------------------------------------------

    @property
    def port(self) -> int:
        """The port served (the one bound when started with port 0)."""
        return self.server.port

    @property
    def url(self) -> str:
        return self.server.url

    def start(self) -> None:
        self.server.start()
        self.cache.start()
        self.log.info("observer page on %s", self.url)

    def close(self) -> None:
        self.painter.close()
        self.frames.close()  # ends the streams, so the server's shutdown does not wait for them
        self.cache.close()
        self.server.close()
        self.sender.close()

    # --- frames ---------------------------------------------------------------------------------

    def on_frame(self, frame_bgr: U8Image, reports: Sequence[TrackReport], t_ns: int | None = None) -> None:
        """Draw the overlay on this frame with these reports and keep it as the latest JPEG.

        ``t_ns``: the frame's capture time (ns since the epoch); default: now."""
        t_ns = time.time_ns() if t_ns is None else t_ns
        with self._lock:
            for r in reports:
                if r.id is None:
                    continue
                self._poses[r.id] = _Pose(r.id, r.u, r.v, r.x, r.y, r.theta, r.t)
                self._history.setdefault(r.id, deque(maxlen=self.settings.history_length)).append((r.u, r.v))
            history = {rid: list(h) for rid, h in self._history.items()}
            H = self.H
        if self.frames.has_frame and not self.frames.watched_within(IDLE_AFTER_S):
            return  # nobody is watching: keep the poses, skip the drawing and the JPEG
        self.painter.submit(_Paint(frame_bgr, [r for r in reports if r.id is not None], history, H, t_ns))

    def stats(self) -> dict[str, int]:
        """The page's counters for the observer's status: frames drawn and skipped, connections."""
        with self._lock:
            drawn = self.counters["frames"]
        return {"page_frames": drawn, "page_frames_skipped": self.painter.skipped,
                "page_connections": self.server.open_connections, "page_busy_refused": self.server.busy_refused,
                "page_tls_refused": self.server.tls_refused}

    def wait_drawn(self, timeout: float = 5.0) -> bool:
        """True once every frame handed to ``on_frame`` so far is drawn (or replaced by a newer one)."""
        return self.painter.wait_idle(timeout)

    def _paint(self, job: _Paint) -> None:
        """Draw one frame's overlay and publish its JPEG (the painter's thread)."""
        seen = self.cache.snapshot()
        out = draw_overlay(job.frame_bgr, H_image_to_world=job.H, robots=job.reports, viz=seen.viz,
                           symbols=seen.symbols, logs=seen.logs, settings=self.settings, history=job.history,
                           lens=self.lens)
        jpeg = encode_jpeg(out, self.jpeg_quality)
        if jpeg is None:
            self.bad.record("frame", ValueError("cv2.imencode failed"))
            return
        with self._lock:
            self.counters["frames"] += 1
        self.frames.put(jpeg, job.t_ns, (int(out.shape[1]), int(out.shape[0])))

    # --- HTTP -----------------------------------------------------------------------------------

    def handle(self, request: Request) -> Response:
        """The answer to one request; PageError for a refusal (the server turns it into JSON)."""
        if request.method == "POST":
            return json_response(self.apply(parse_action(request.path, request.body)))
        static = self._static.get(request.path)
        if static is not None:
            return Response(body=static[0], content_type=static[1])
        if request.path == "/state.json":
            return json_response(self.state())
        if request.path == "/frame.jpg":
            _, jpeg, _ = self.frames.latest()
            if jpeg is None:
                return json_response({"ok": False, "error": "no frame yet"}, HTTPStatus.SERVICE_UNAVAILABLE)
            return Response(body=jpeg, content_type="image/jpeg")
        if request.path == "/stream.mjpg":
            return Response(content_type=CONTENT_TYPE, stream=mjpeg_stream(self.frames))
        raise NotFoundError(f"no such page {request.path}")

    def _refused(self, request: Request, exc: PageError) -> None:
        # bad input, or a request the page does not serve to that client; a 404 or 409 is neither
        if isinstance(exc, (RequestError, ForbiddenError, MediaTypeError, UnauthorizedError)):
            self.bad.record(f"http {request.path}", exc)

    def state(self) -> dict[str, Any]:
        seen = self.cache.snapshot()
        with self._lock:
            robots = [{"id": p.id, "u": p.u, "v": p.v, "x": p.x, "y": p.y, "theta": p.theta, "t": p.t,
                       "log": [{"t": m.t, "level": m.level, "text": m.text} for m in seen.logs.get(p.id, ())]}
                      for p in sorted(self._poses.values(), key=lambda p: p.id)]
            frames = self.counters["frames"]
            H = self.H
        width, height = self.frames.size
        styles = self.settings.snapshot()
        classes = {n: styles[n].as_map() if n in styles else self.settings.get(n).as_map()
                   for n in class_names(seen.viz, seen.symbols)}
        return {"robots": robots, "classes": classes, "width": width, "height": height, "frames": frames,
                "frames_skipped": self.painter.skipped,
                "bad_input": self.bad.total, "H": H.tolist(), "commands": self.commands}

    # --- the page's actions ---------------------------------------------------------------------

    def apply(self, action: Action) -> dict[str, Any]:
        """Do what the page asked; the JSON answer. Commands and calibrations exist only when the
        page may give them (``commands``): NotFoundError otherwise."""
        if not self.commands and isinstance(action, (SendCommand, SendWaypoint, Calibrate, AdjustFrame)):
            raise NotFoundError("this page gives no commands and no calibrations (swarm observer run --http-commands)")
        match action:
            case SetClass():
                return self.set_class(action)
            case SendCommand():
                return self.command(action)
            case SendWaypoint():
                return self.waypoint(action)
            case Calibrate():
                return self.calibrate(action)
            case AdjustFrame():
                return self.adjust(action)
        raise TypeError(f"not an action: {action!r}")

    def set_class(self, a: SetClass) -> dict[str, Any]:
        try:
            style = self.settings.set(a.layer, visible=a.visible, color=a.color, alpha=a.alpha,
                                      clear_color=a.clear_color)
        except ConfigError as exc:  # actions.parse_set_class checks the same: kept in case they part
            raise RequestError(exc) from None
        return {"ok": True, "layer": a.layer, **style.as_map()}

    def command(self, a: SendCommand) -> dict[str, Any]:
        ack = self.sender.send(a.robot, Command(t=time.time_ns(), kind=a.kind))
        with self._lock:
            self.counters["commands"] += 1
        self.log.info("sent %s to %s: %s", a.kind, a.robot, "not acknowledged" if ack is None else ack.result)
        return {"ok": True, "id": a.robot, "kind": a.kind, **self._acknowledged(a.robot, a.kind, ack)}

    def _acknowledged(self, robot: str, kind: str, ack: CommandAck | None) -> dict[str, Any]:
        """The robot's answer for the page; UnansweredError when it gave none, ConflictError when it refused."""
        if ack is None:
            raise UnansweredError(f"robot {robot}: {kind} sent but not acknowledged in "
                                  f"{self.sender.ack_timeout_s:g} s (is it running and reachable?)")
        if ack.result != "done":
            raise ConflictError(f"robot {robot} refused {kind}: {ack.reason}")
        return {"ack": ack.id}

    def waypoint(self, a: SendWaypoint) -> dict[str, Any]:
        """Pixel (u, v) -> world through H -> the robot's frame through its tracked pose; publish."""
        with self._lock:
            pose = self._poses.get(a.robot)
            H = self.H
        if pose is None:
            raise ConflictError(f"robot {a.robot} is not tracked")
        if pose.theta is None:
            raise ConflictError(f"robot {a.robot} has no heading yet: move it a little first")
        world = ImagePlane(H_image_to_world=H, lens=self.lens).to_world(np.array([[a.u, a.v]]))
        if not np.all(np.isfinite(world)):
            raise RequestError(f"pixel ({a.u}, {a.v}) is on the horizon of the floor plane")
        local = world_to_robot(world, (pose.x, pose.y, pose.theta))[0]
        x, y = float(local[0]), float(local[1])
        try:
            cmd = Command(t=int(pose.t * 1e9), kind="waypoint", x=x, y=y, frame="robot")
            cmd.check(self.keys.robot_cmd(a.robot))
        except SchemaError as exc:
            raise RequestError(exc) from None
        if not (abs(x) < 1e4 and abs(y) < 1e4):
            raise RequestError(f"waypoint ({x:.1f}, {y:.1f}) m is too far")
        ack = self.sender.send(a.robot, cmd)
        with self._lock:
            self.counters["waypoints"] += 1
        self.log.info("sent waypoint (%.3f, %.3f) m in %s's frame", x, y, a.robot)
        return {"ok": True, "id": a.robot, "x": x, "y": y, "frame": "robot",
                "world": [float(world[0, 0]), float(world[0, 1])], **self._acknowledged(a.robot, "waypoint", ack)}

    def calibrate(self, a: Calibrate) -> dict[str, Any]:
        """H from >= 4 clicked pixels and their typed world points; used at once and saved."""
        img = a.image_px
        if self.lens is not None:  # clicked on the frames as seen; H is on undistorted pixels
            img = ImagePlane(H_image_to_world=np.eye(3), lens=self.lens).undistort(img)
        try:
            H = calibrate_homography(img, a.world_m)
        except ConfigError as exc:  # points on a line, a degenerate layout
            raise RequestError(exc) from None
        err_m, err_px = calibration_errors(H, img, a.world_m)
        saved = self._use_homography(H)
        rms_m = float(np.sqrt(np.mean(err_m**2)))
        self.log.info("H_image_to_world calibrated from %d points on the page: rms %.4f m", len(img), rms_m)
        return {"ok": True, "points": len(img), "rms_m": rms_m, "max_m": float(err_m.max()),
                "rms_px": float(np.sqrt(np.mean(err_px**2))), "H": H.tolist(), "saved": saved}

    def adjust(self, a: AdjustFrame) -> dict[str, Any]:
        """The clicked floor point becomes the world origin, the drag direction +x; used and saved."""
        o, d = a.origin_px, a.direction_px
        if self.lens is not None:  # clicked on the frames as seen; H is on undistorted pixels
            undistort = ImagePlane(H_image_to_world=np.eye(3), lens=self.lens).undistort
            uo = undistort([o])[0]
            o = (float(uo[0]), float(uo[1]))
            if d is not None:
                ud = undistort([d])[0]
                d = (float(ud[0]), float(ud[1]))
        with self._lock:
            H_old = self.H
        if not np.all(np.isfinite(apply_homography(H_old, np.array([o, d or o])))):
            raise RequestError("the clicked point is on the horizon of the floor plane")
        try:
            H = adjust_world_frame(H_old, o, d)
        except ConfigError as exc:  # the drag ended where it started
            raise RequestError(exc) from None
        saved = self._use_homography(H)
        self.log.info("world frame adjusted from the page: origin at pixel (%.0f, %.0f)", *o)
        return {"ok": True, "H": H.tolist(), "saved": saved}

    def _use_homography(self, H: FloatArray) -> str | None:
        try:
            H = check_homography(H, "H_image_to_world")
        except ConfigError as exc:
            raise RequestError(exc) from None
        with self._lock:
            self.H = H
            self._history.clear()  # pixels stay right, but the world frame of old positions changed
            self.counters["calibrations"] += 1
        if self.on_homography is not None:
            self.on_homography(H)
        if not self.homography_file:
            return None
        try:
            save_homography(self.homography_file, H, keep_previous=True)
        except ConfigError as exc:
            raise PageError(f"the calibration is in use but could not be saved: {exc}") from None
        return self.homography_file
