"""The observer's web page: the augmented video live, class toggles, and commands to robots.

    web = ObserverWeb(session=session, keys=keys, observer_id="o1", H_image_to_world=H, port=8080)
    web.start()                          # subscribes to robots' viz/symbol/log, serves HTTP
    web.on_frame(frame_bgr, reports)     # after each observer step: draws the overlay, keeps the JPEG
    web.close()

HTTP (loopback by default; ``port=0`` picks a free port, see ``web.port``):

- ``GET /``: the page (self-contained HTML).
- ``GET /stream.mjpg``: multipart/x-mixed-replace JPEG stream of the augmented frames.
- ``GET /frame.jpg``: the latest augmented frame.
- ``GET /state.json``: {robots: [{id, u, v, x, y, theta, t, log: [...]}], classes: {name: {visible,
  color, alpha}}, width, height, frames, bad_input}.
- ``POST /classes`` {layer, visible?, color?, alpha?}: change a class (takes effect next frame).
- ``POST /command`` {id, kind: "stop" | "resume"}: publish a Command on ``robot/{id}/cmd``.
- ``POST /waypoint`` {id, u, v}: the pixel goes to the world through H, then into the robot's own
  frame through its tracked pose and heading; a Command waypoint (frame "robot") is published and
  the answer is the acknowledgement {ok, x, y, frame}.
- ``POST /calibrate`` {points: [{u, v, x, y}, ...]}: H_image_to_world from N >= 4 clicked pixels
  and the world points (m) the user typed for them; used at once (tracks and identities carry
  over) and saved to the observer's homography file (the previous one kept as ``FILE.bak``).
  Answer: {ok, points, rms_m, max_m, rms_px, H, saved}.
- ``POST /adjust`` {origin: {u, v}, direction?: {u, v}}: the paper's click-and-drag adjustment: the
  clicked floor point becomes the world origin and the drag direction the world +x axis (a rigid
  change of the world frame). Answer and saving as for /calibrate.

Each MJPEG part carries ``X-Frame-Time`` (capture time of the frame, ns since the epoch) so a
client can measure the page's end-to-end video delay (bench/page_delay.py).

Errors are JSON {ok: false, error} with status 400 (bad request), 404 (unknown path) or 409
(the robot is not tracked, or has no heading yet).
"""

from __future__ import annotations

import json
import logging
import threading
import time
from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from http import HTTPStatus
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from typing import Any

import cv2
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
from swarm.camera import CameraInfo
from swarm.errors import ConfigError, KeyExprError, SchemaError
from swarm.keys import Keys, check_id
from swarm.messages import Command, Log, Symbol, Viz
from swarm.runtime import BadInput, msgpack_publisher
from swarm.schema import decode, encode

IDLE_AFTER_S = 3.0  # no viewer for this long: stop drawing the overlay (the poses are still kept)

U8Image = npt.NDArray[np.uint8]
FloatArray = npt.NDArray[np.float64]
MAX_BODY = 64 * 1024
LOG_LINES = 20
BOUNDARY = "frame"


@dataclass(frozen=True)
class _Pose:
    id: str
    u: float
    v: float
    x: float
    y: float
    theta: float | None
    t: float


class ObserverWeb:
    """The observer's HTTP server and overlay (see the module docstring)."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, observer_id: str, H_image_to_world: npt.ArrayLike,
                 host: str = "127.0.0.1", port: int = 8080, settings: OverlaySettings | None = None,
                 bad_input: BadInput | None = None, log: logging.Logger | None = None,
                 jpeg_quality: int = 80, homography_file: str | None = None,
                 on_homography: Callable[[FloatArray], None] | None = None, lens: CameraInfo | None = None) -> None:
        self.session = session
        self.keys = keys
        self.observer_id = check_id(observer_id, "observer id")
        self.H = check_homography(H_image_to_world, "H_image_to_world")
        self.lens = lens  # the camera's distortion: H is on undistorted pixels, the page shows the frames as seen
        self.homography_file = homography_file  # where a calibration from the page is saved
        self.on_homography = on_homography  # the tracker's setter: a calibration from the page is used at once
        self.host = host
        self._port = port
        self.settings = settings or OverlaySettings()
        self.log = log or logging.getLogger(f"observer.{observer_id}.web")
        self.bad = bad_input or BadInput(self.log)
        self.jpeg_quality = jpeg_quality
        self._lock = threading.Lock()
        self._frame_cv = threading.Condition(self._lock)
        self._viz: dict[tuple[str, str], Viz] = {}
        self._symbols: dict[tuple[str, str], Symbol] = {}
        self._logs: dict[str, deque[Log]] = {}
        self._poses: dict[str, _Pose] = {}
        self._history: dict[str, deque[tuple[float, float]]] = {}
        self._jpeg: bytes | None = None
        self._last_view = 0.0  # when a page last asked for video: the overlay is drawn only while watched
        self._seq = 0
        self._frame_t_ns = 0  # capture time of the latest JPEG's frame
        self._size = (0, 0)
        self._closing = False
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._pub_lock = threading.Lock()
        self._declared: list[zenoh.Subscriber[Any]] = []
        self._server: ThreadingHTTPServer | None = None
        self._thread: threading.Thread | None = None
        self.counters = {"frames": 0, "commands": 0, "waypoints": 0, "calibrations": 0}

    # --- lifecycle ------------------------------------------------------------------------------

    @property
    def port(self) -> int:
        """The port served (the one bound when started with port 0)."""
        return int(self._server.server_address[1]) if self._server is not None else self._port

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/"

    def start(self) -> None:
        k = self.keys
        try:
            server = ThreadingHTTPServer((self.host, self._port), _handler_class(self))
        except OSError as exc:
            raise ConfigError(f"--http {self.host}:{self._port}: cannot listen ({exc.strerror})") from None
        server.daemon_threads = True
        self._server = server
        for kind, callback in (("robot_viz", self._on_viz), ("robot_symbol", self._on_symbol),
                               ("robot_log", self._on_log)):
            self._declared.append(self.session.declare_subscriber(k.pattern(kind), callback))
        self._thread = threading.Thread(target=server.serve_forever, kwargs={"poll_interval": 0.1},
                                        name="observer-web", daemon=True)
        self._thread.start()
        self.log.info("observer page on %s", self.url)

    def close(self) -> None:
        with self._frame_cv:
            self._closing = True
            self._frame_cv.notify_all()
        for sub in reversed(self._declared):
            sub.undeclare()
        self._declared.clear()
        if self._server is not None:
            self._server.shutdown()
            self._server.server_close()
        if self._thread is not None:
            self._thread.join(2.0)
        with self._pub_lock:
            for pub in self._pubs.values():
                pub.undeclare()
            self._pubs.clear()

    # --- zenoh input ----------------------------------------------------------------------------

    def _on_viz(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            ids = self.keys.parse(key).ids
            msg = decode(Viz, sample.payload.to_bytes(), key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("viz", exc)
            return
        self.settings.register(ids["layer"])
        with self._lock:
            self._viz[(ids["robot"], ids["layer"])] = msg

    def _on_symbol(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            ids = self.keys.parse(key).ids
            msg = decode(Symbol, sample.payload.to_bytes(), key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("symbol", exc)
            return
        self.settings.register(ids["layer"])
        with self._lock:
            self._symbols[(ids["robot"], ids["layer"])] = msg

    def _on_log(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        try:
            robot = self.keys.parse(key).ids["robot"]
            msg = decode(Log, sample.payload.to_bytes(), key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record("log", exc)
            return
        with self._lock:
            self._logs.setdefault(robot, deque(maxlen=LOG_LINES)).append(msg)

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
            viz = dict(self._viz)
            symbols = dict(self._symbols)
            logs = {rid: list(lines) for rid, lines in self._logs.items()}
            history = {rid: list(h) for rid, h in self._history.items()}
        if self._jpeg is not None and time.monotonic() - self._last_view > IDLE_AFTER_S:
            return  # nobody is watching: keep the poses, skip the drawing and the JPEG
        shown = [r for r in reports if r.id is not None]
        with self._lock:
            H = self.H
        out = draw_overlay(frame_bgr, H_image_to_world=H, robots=shown, viz=viz, symbols=symbols, logs=logs,
                           settings=self.settings, history=history, lens=self.lens)
        ok, buf = cv2.imencode(".jpg", out, [cv2.IMWRITE_JPEG_QUALITY, self.jpeg_quality])
        if not ok:
            self.bad.record("frame", ValueError("cv2.imencode failed"))
            return
        with self._frame_cv:
            self._jpeg = buf.tobytes()
            self._frame_t_ns = t_ns
            self._seq += 1
            self._size = (int(out.shape[1]), int(out.shape[0]))
            self.counters["frames"] += 1
            self._frame_cv.notify_all()

    def latest_jpeg(self) -> tuple[int, bytes | None, int]:
        """(sequence number, JPEG or None, capture time in ns) of the latest augmented frame."""
        self._last_view = time.monotonic()
        with self._lock:
            return self._seq, self._jpeg, self._frame_t_ns

    def wait_frame(self, after: int, timeout: float) -> tuple[int, bytes | None, int]:
        """The first frame newer than sequence number ``after`` (or the latest, at timeout or close)."""
        self._last_view = time.monotonic()
        with self._frame_cv:
            self._frame_cv.wait_for(lambda: self._seq != after or self._closing, timeout)
            return self._seq, self._jpeg, self._frame_t_ns

    @property
    def closing(self) -> bool:
        return self._closing

    # --- state and commands ---------------------------------------------------------------------

    def state(self) -> dict[str, Any]:
        with self._lock:
            robots = [{"id": p.id, "u": p.u, "v": p.v, "x": p.x, "y": p.y, "theta": p.theta, "t": p.t,
                       "log": [{"t": m.t, "level": m.level, "text": m.text} for m in self._logs.get(p.id, ())]}
                      for p in sorted(self._poses.values(), key=lambda p: p.id)]
            names = class_names(self._viz, self._symbols)
            width, height = self._size
            frames = self.counters["frames"]
            H = self.H
        styles = self.settings.snapshot()
        classes = {n: styles[n].as_map() if n in styles else self.settings.get(n).as_map() for n in names}
        return {"robots": robots, "classes": classes, "width": width, "height": height, "frames": frames,
                "bad_input": self.bad.total, "H": H.tolist()}

    def set_class(self, body: dict[str, Any]) -> dict[str, Any]:
        layer = body.get("layer")
        if not isinstance(layer, str):
            raise ConfigError("layer must be a class name")
        color = body.get("color")
        if color is not None and not isinstance(color, str):
            raise ConfigError("color must be #rgb or #rrggbb")
        style = self.settings.set(layer, visible=body.get("visible"), color=color or None,
                                  alpha=body.get("alpha"), clear_color=color == "")
        return {"ok": True, "layer": layer, **style.as_map()}

    def _publish(self, robot: str, cmd: Command) -> None:
        key = self.keys.robot_cmd(robot)
        with self._pub_lock:
            pub = self._pubs.get(robot)
            if pub is None:
                pub = self._pubs[robot] = msgpack_publisher(self.session, key, block=True)
            pub.put(encode(cmd))

    def command(self, body: dict[str, Any]) -> dict[str, Any]:
        robot = _robot_id(body)
        kind = body.get("kind")
        if kind not in ("stop", "resume"):
            raise ConfigError(f"kind must be stop or resume, got {kind!r}")
        self._publish(robot, Command(t=time.time_ns(), kind=kind))
        self.counters["commands"] += 1
        self.log.info("sent %s to %s", kind, robot)
        return {"ok": True, "id": robot, "kind": kind}

    def waypoint(self, body: dict[str, Any]) -> dict[str, Any]:
        """Pixel (u, v) -> world through H -> the robot's frame through its tracked pose; publish."""
        robot = _robot_id(body)
        u, v = _number(body, "u"), _number(body, "v")
        with self._lock:
            pose = self._poses.get(robot)
            H = self.H
        if pose is None:
            raise LookupError(f"robot {robot} is not tracked")
        if pose.theta is None:
            raise LookupError(f"robot {robot} has no heading yet: move it a little first")
        world = ImagePlane(H_image_to_world=H, lens=self.lens).to_world(np.array([[u, v]]))
        if not np.all(np.isfinite(world)):
            raise ConfigError(f"pixel ({u}, {v}) is on the horizon of the floor plane")
        local = world_to_robot(world, (pose.x, pose.y, pose.theta))[0]
        x, y = float(local[0]), float(local[1])
        try:
            cmd = Command(t=int(pose.t * 1e9), kind="waypoint", x=x, y=y, frame="robot")
            cmd.check(self.keys.robot_cmd(robot))
        except SchemaError as exc:
            raise ConfigError(str(exc)) from None
        if not (abs(x) < 1e4 and abs(y) < 1e4):
            raise ConfigError(f"waypoint ({x:.1f}, {y:.1f}) m is too far")
        self._publish(robot, cmd)
        self.counters["waypoints"] += 1
        self.log.info("sent waypoint (%.3f, %.3f) m in %s's frame", x, y, robot)
        return {"ok": True, "id": robot, "x": x, "y": y, "frame": "robot",
                "world": [float(world[0, 0]), float(world[0, 1])]}


    # --- H_image_to_world from the page ---------------------------------------------------------

    def calibrate(self, body: dict[str, Any]) -> dict[str, Any]:
        """H from >= 4 clicked pixels and their typed world points; used at once and saved."""
        points = body.get("points")
        if not isinstance(points, list) or not all(isinstance(p, dict) for p in points):
            raise ConfigError("points must be a list of {u, v, x, y} (pixels and metres)")
        if len(points) > 1000:
            raise ConfigError(f"at most 1000 points, got {len(points)}")
        img = np.array([[_number(p, "u"), _number(p, "v")] for p in points]).reshape(-1, 2)
        if self.lens is not None:  # clicked on the frames as seen; H is on undistorted pixels
            img = ImagePlane(H_image_to_world=np.eye(3), lens=self.lens).undistort(img)
        wld = np.array([[_number(p, "x"), _number(p, "y")] for p in points]).reshape(-1, 2)
        H = calibrate_homography(img, wld)
        err_m, err_px = calibration_errors(H, img, wld)
        saved = self._use_homography(H)
        self.log.info("H_image_to_world calibrated from %d points on the page: rms %.4f m", len(img),
                      float(np.sqrt(np.mean(err_m**2))))
        return {"ok": True, "points": len(img), "rms_m": float(np.sqrt(np.mean(err_m**2))),
                "max_m": float(err_m.max()), "rms_px": float(np.sqrt(np.mean(err_px**2))), "H": H.tolist(),
                "saved": saved}

    def adjust(self, body: dict[str, Any]) -> dict[str, Any]:
        """The clicked floor point becomes the world origin, the drag direction +x; used and saved."""
        origin, direction = body.get("origin"), body.get("direction")
        if not isinstance(origin, dict):
            raise ConfigError("origin must be {u, v} (pixels)")
        if direction is not None and not isinstance(direction, dict):
            raise ConfigError("direction must be {u, v} (pixels) or absent")
        o = (_number(origin, "u"), _number(origin, "v"))
        d = None if direction is None else (_number(direction, "u"), _number(direction, "v"))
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
            raise ConfigError("the clicked point is on the horizon of the floor plane")
        H = adjust_world_frame(H_old, o, d)
        saved = self._use_homography(H)
        self.log.info("world frame adjusted from the page: origin at pixel (%.0f, %.0f)", *o)
        return {"ok": True, "H": H.tolist(), "saved": saved}

    def _use_homography(self, H: FloatArray) -> str | None:
        H = check_homography(H, "H_image_to_world")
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
            raise ConfigError(f"the calibration is in use but could not be saved: {exc}") from None
        return self.homography_file


def read_mjpeg_part(stream: Any) -> tuple[dict[str, str], bytes] | None:
    """One part of ``/stream.mjpg`` from a file-like HTTP body: its headers (names lower-cased:
    content-type, content-length, x-frame-time) and its JPEG; None at the end of the stream.
    ValueError if what comes is not a part of this stream."""
    line = stream.readline()
    while line in (b"\r\n", b"\n"):
        line = stream.readline()
    if not line:
        return None
    if not line.startswith(f"--{BOUNDARY}".encode()):
        raise ValueError(f"not an MJPEG part boundary: {line[:40]!r}")
    headers: dict[str, str] = {}
    while True:
        line = stream.readline()
        if line in (b"\r\n", b"\n", b""):
            break
        name, _, value = line.decode().partition(":")
        headers[name.strip().lower()] = value.strip()
    return headers, bytes(stream.read(int(headers["content-length"])))


def parse_http_address(text: str) -> tuple[str, int]:
    """``HOST:PORT`` or ``PORT`` (host 127.0.0.1: loopback by default) for ``--http``; ConfigError if malformed."""
    host, sep, port = text.rpartition(":")
    if not sep:
        host, port = "127.0.0.1", text
    host = host.strip("[]") or "127.0.0.1"
    if not port.isdigit() or not 0 <= int(port) <= 65535:
        raise ConfigError(f"--http {text!r}: expected HOST:PORT, for example 127.0.0.1:8080")
    return host, int(port)


def _robot_id(body: dict[str, Any]) -> str:
    robot = body.get("id")
    try:
        return check_id(robot, "robot id")  # type: ignore[arg-type]
    except KeyExprError as exc:
        raise ConfigError(str(exc)) from None


def _number(body: dict[str, Any], name: str) -> float:
    value = body.get(name)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
        raise ConfigError(f"{name} must be a finite number, got {value!r}")
    return float(value)


def _handler_class(web: ObserverWeb) -> type[BaseHTTPRequestHandler]:
    class Handler(BaseHTTPRequestHandler):
        server_version = "swarm-observer"
        protocol_version = "HTTP/1.1"

        def log_message(self, format: str, *args: Any) -> None:
            web.log.debug("http %s " + format, self.address_string(), *args)

        def _send(self, status: int, body: bytes, ctype: str) -> None:
            self.send_response(status)
            self.send_header("Content-Type", ctype)
            self.send_header("Content-Length", str(len(body)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(body)

        def _json(self, status: int, doc: dict[str, Any]) -> None:
            self._send(status, json.dumps(doc, separators=(",", ":")).encode(), "application/json")

        def do_GET(self) -> None:
            path = self.path.split("?", 1)[0]
            if path in ("/", "/index.html"):
                self._send(HTTPStatus.OK, PAGE.encode(), "text/html; charset=utf-8")
            elif path == "/state.json":
                self._json(HTTPStatus.OK, web.state())
            elif path == "/frame.jpg":
                _, jpeg, _ = web.latest_jpeg()
                if jpeg is None:
                    self._json(HTTPStatus.SERVICE_UNAVAILABLE, {"ok": False, "error": "no frame yet"})
                else:
                    self._send(HTTPStatus.OK, jpeg, "image/jpeg")
            elif path == "/stream.mjpg":
                self._stream()
            else:
                self._json(HTTPStatus.NOT_FOUND, {"ok": False, "error": f"no such page {path}"})

        def _stream(self) -> None:
            self.send_response(HTTPStatus.OK)
            self.send_header("Content-Type", f"multipart/x-mixed-replace; boundary={BOUNDARY}")
            self.send_header("Cache-Control", "no-store")
            self.send_header("Connection", "close")
            self.end_headers()
            self.close_connection = True
            seq, jpeg, t_ns = web.latest_jpeg()
            sent = -1 if jpeg is not None else seq
            try:
                while not web.closing:
                    if seq == sent or jpeg is None:
                        seq, jpeg, t_ns = web.wait_frame(sent, 0.5)
                        continue
                    head = (f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n"
                            f"X-Frame-Time: {t_ns}\r\n\r\n")
                    self.wfile.write(head.encode() + jpeg + b"\r\n")
                    self.wfile.flush()
                    sent = seq
            except (BrokenPipeError, ConnectionResetError, TimeoutError):
                return

        def do_POST(self) -> None:
            path = self.path.split("?", 1)[0]
            actions = {"/classes": web.set_class, "/command": web.command, "/waypoint": web.waypoint,
                       "/calibrate": web.calibrate, "/adjust": web.adjust}
            action = actions.get(path)
            if action is None:
                self._json(HTTPStatus.NOT_FOUND, {"ok": False, "error": f"no such action {path}"})
                return
            try:
                length = int(self.headers.get("Content-Length", "0"))
            except ValueError:
                length = -1
            if not 0 <= length <= MAX_BODY:
                self.close_connection = True
                self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": "a JSON body of at most 64 KiB"})
                return
            try:
                body = json.loads(self.rfile.read(length) or b"{}")
                if not isinstance(body, dict):
                    raise ConfigError("the body must be a JSON object")
                self._json(HTTPStatus.OK, action(body))
            except (ValueError, ConfigError) as exc:  # json.JSONDecodeError is a ValueError
                web.bad.record(f"http {path}", exc)
                self._json(HTTPStatus.BAD_REQUEST, {"ok": False, "error": str(exc)})
            except LookupError as exc:
                self._json(HTTPStatus.CONFLICT, {"ok": False, "error": str(exc.args[0])})

    return Handler


PAGE = """<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>swarm observer</title>
<meta name="viewport" content="width=device-width, initial-scale=1">
<style>
body{margin:0;font:14px system-ui,sans-serif;background:#111;color:#ddd;display:flex;gap:12px;padding:12px}
#view{position:relative;display:inline-block;line-height:0}
#video{max-width:min(75vw,1280px);display:block;user-select:none;-webkit-user-drag:none}
#ui{position:absolute;left:0;top:0;width:100%;height:100%;cursor:crosshair}
#side{min-width:260px;max-width:340px}
h2{font-size:15px;margin:4px 0 8px}
.cls{display:flex;align-items:center;gap:6px;margin:3px 0}
.cls label{flex:1;overflow:hidden;text-overflow:ellipsis}
#tip{position:fixed;pointer-events:none;background:#000d;border:1px solid #555;padding:6px;
 font:12px monospace;white-space:pre;display:none;max-width:480px;z-index:2}
#ack{margin-top:10px;font:12px monospace;white-space:pre-wrap;color:#9f9}
.err{color:#f99!important}
small{color:#888}
button{background:#333;color:#ddd;border:1px solid #666;padding:3px 8px;margin:2px 2px 2px 0}
button.on{background:#664;border-color:#cc6}
#calTable input{width:56px}
#calTable td{padding:1px 3px;font:12px monospace}
</style></head><body>
<div id="view"><img id="video" src="stream.mjpg" alt="augmented video"><canvas id="ui"></canvas></div>
<div id="side">
<h2>Classes</h2><div id="classes"></div>
<p><small>Hover a robot: its recent messages. Click a robot: stop / resume.
Drag from a robot to a floor point: send it a waypoint (in its own frame).</small></p>
<h2>Calibrate H (image to world)</h2>
<div><button id="calPick">Pick points</button><button id="calFit" disabled>Fit H</button>
<button id="calClear">Clear</button>
<button id="calOrigin">Set origin</button></div>
<table id="calTable"></table>
<p><small>Pick points: click 4 or more floor points whose world position you know, type their x, y (m),
then Fit H. Set origin: click the new world origin and drag towards +x. Used at once and saved.</small></p>
<div id="ack"></div>
</div>
<div id="tip"></div>
<script>
"use strict";
const video=document.getElementById("video"),ui=document.getElementById("ui"),ctx=ui.getContext("2d");
const tip=document.getElementById("tip"),ack=document.getElementById("ack");
const classesDiv=document.getElementById("classes");
let state={robots:[],classes:{},width:0,height:0};const stopped=new Set();let drag=null;const PICK=18;
let calMode=null;const calPts=[];const calTable=document.getElementById("calTable");
const calPick=document.getElementById("calPick"),calFit=document.getElementById("calFit");
const calOrigin=document.getElementById("calOrigin");
function setCalMode(m){calMode=calMode===m?null:m;calPick.classList.toggle("on",calMode==="points");
 calOrigin.classList.toggle("on",calMode==="origin")}
function renderCal(){calTable.innerHTML="";calPts.forEach((c,i)=>{const tr=document.createElement("tr");
 tr.innerHTML="<td>"+(i+1)+"</td><td>("+c.u.toFixed(0)+", "+c.v.toFixed(0)+") px</td>"+
  '<td>x <input class="calx" type="number" step="0.01"></td><td>y <input class="caly" type="number" step="0.01"></td>';
 const[x,y]=tr.querySelectorAll("input");x.value=c.x;y.value=c.y;x.oninput=()=>{c.x=x.value};y.oninput=()=>{c.y=y.value};
 calTable.appendChild(tr)});calFit.disabled=calPts.length<4}
calPick.onclick=()=>setCalMode("points");calOrigin.onclick=()=>setCalMode("origin");
document.getElementById("calClear").onclick=()=>{calPts.length=0;renderCal()};
calFit.onclick=async()=>{const pts=calPts.map(c=>({u:c.u,v:c.v,x:parseFloat(c.x),y:parseFloat(c.y)}));
 const doc=await post("calibrate",{points:pts});if(doc.ok){calPts.length=0;renderCal();if(calMode)setCalMode(calMode)}};
function scale(){return state.width&&video.clientWidth?state.width/video.clientWidth:1}
function toPx(ev){const r=ui.getBoundingClientRect(),s=scale();return{u:(ev.clientX-r.left)*s,v:(ev.clientY-r.top)*s}}
function pick(p){let best=null,bd=PICK*scale();for(const r of state.robots){const d=Math.hypot(r.u-p.u,r.v-p.v);
 if(d<bd){bd=d;best=r}}return best}
async function post(path,body){const res=await fetch(path,{method:"POST",headers:{"Content-Type":"application/json"},
 body:JSON.stringify(body)});const doc=await res.json();ack.className=doc.ok?"":"err";
 ack.textContent=path+" "+JSON.stringify(doc,null,1);return doc}
function renderClasses(){for(const[name,c]of Object.entries(state.classes)){let row=document.getElementById("c_"+name);
 if(!row){row=document.createElement("div");row.className="cls";row.id="c_"+name;
  row.innerHTML='<input type="checkbox"><label></label><input type="color" title="colour override">'+
   '<input type="range" min="0" max="1" step="0.05" title="opacity" style="width:70px">';
  row.querySelector("label").textContent=name;const[cb,,col,al]=row.children;
  cb.onchange=()=>post("classes",{layer:name,visible:cb.checked});
  col.oninput=()=>post("classes",{layer:name,color:col.value});
  al.onchange=()=>post("classes",{layer:name,alpha:parseFloat(al.value)});
  row.ondblclick=()=>post("classes",{layer:name,color:""});classesDiv.appendChild(row)}
 const[cb,,col,al]=row.children;if(document.activeElement!==cb)cb.checked=c.visible;
 if(c.color&&document.activeElement!==col)col.value=c.color.length===4?"#"+[...c.color.slice(1)].map(x=>x+x).join(""):c.color;
 if(document.activeElement!==al)al.value=c.alpha}}
async function poll(){try{const res=await fetch("state.json",{cache:"no-store"});state=await res.json();renderClasses()}
 catch(e){}setTimeout(poll,250)}
function drawUi(){ui.width=video.clientWidth;ui.height=video.clientHeight;ctx.clearRect(0,0,ui.width,ui.height);
 const s=scale();ctx.fillStyle="#0ff";ctx.strokeStyle="#0ff";ctx.lineWidth=1;ctx.font="12px monospace";
 calPts.forEach((c,i)=>{const x=c.u/s,y=c.v/s;ctx.beginPath();ctx.moveTo(x-6,y);ctx.lineTo(x+6,y);ctx.moveTo(x,y-6);
  ctx.lineTo(x,y+6);ctx.stroke();ctx.fillText(String(i+1),x+5,y-5)});
 for(const r of state.robots){if(stopped.has(r.id)){ctx.strokeStyle="#f44";ctx.lineWidth=2;
  ctx.strokeRect(r.u/s-14,r.v/s-14,28,28)}}
 if(drag&&drag.to){ctx.strokeStyle="#ff0";ctx.lineWidth=2;ctx.setLineDash([6,4]);ctx.beginPath();
  ctx.moveTo(drag.robot.u/s,drag.robot.v/s);ctx.lineTo(drag.to.u/s,drag.to.v/s);ctx.stroke();ctx.setLineDash([])}
 requestAnimationFrame(drawUi)}
ui.addEventListener("mousemove",ev=>{const p=toPx(ev);if(drag){drag.to=p;tip.style.display="none";return}
 const r=pick(p);if(!r){tip.style.display="none";return}
 const th=r.theta===null?"?":(r.theta*180/Math.PI).toFixed(0)+" deg";
 tip.textContent=r.id+"  ("+(r.x*100).toFixed(0)+", "+(r.y*100).toFixed(0)+") cm  heading "+th+
  (stopped.has(r.id)?"  [stopped]":"")+"\\n"+
  (r.log.slice(-10).map(l=>l.level+": "+l.text).join("\\n")||"(no messages)");
 tip.style.left=(ev.clientX+16)+"px";tip.style.top=(ev.clientY+16)+"px";tip.style.display="block"});
ui.addEventListener("mouseleave",()=>{tip.style.display="none"});
ui.addEventListener("mousedown",ev=>{const p=toPx(ev);
 if(calMode==="points"){calPts.push({u:p.u,v:p.v,x:"",y:""});renderCal();ev.preventDefault();return}
 if(calMode==="origin"){drag={origin:true,robot:{u:p.u,v:p.v},from:p,to:null};ev.preventDefault();return}
 const r=pick(p);if(r){drag={robot:r,from:p,to:null};ev.preventDefault()}});
window.addEventListener("mouseup",async ev=>{if(!drag)return;const d=drag;drag=null;const p=toPx(ev);
 if(d.origin){const moved=Math.hypot(p.u-d.from.u,p.v-d.from.v)>=6*scale();
  const o={u:d.from.u,v:d.from.v};
  const doc=await post("adjust",moved?{origin:o,direction:{u:p.u,v:p.v}}:{origin:o});
  if(doc.ok)setCalMode("origin");return}
 if(Math.hypot(p.u-d.from.u,p.v-d.from.v)<6*scale()){const kind=stopped.has(d.robot.id)?"resume":"stop";
  const doc=await post("command",{id:d.robot.id,kind});
  if(doc.ok){if(kind==="stop")stopped.add(d.robot.id);else stopped.delete(d.robot.id)}}
 else{await post("waypoint",{id:d.robot.id,u:p.u,v:p.v})}});
poll();drawUi();
</script></body></html>
"""
