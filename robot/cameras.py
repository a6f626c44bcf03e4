"""Real cameras behind the ``Camera`` port: OpenCV live captures, a video file, an image folder.

``open_camera(spec)`` picks one from a source string (``RobotConfig.camera``)::

    0, 2                      device index (cv2.VideoCapture(index))
    /dev/video2               device path (V4L2 on Linux)
    rtsp://host/stream        network stream (FFmpeg); also rtsps, rtmp, http(s), udp, tcp, srt
    gst:v4l2src ! ... ! appsink   a GStreamer pipeline (needs an OpenCV built with GStreamer)
    file:clip.mp4             a video file, replayed at its own frame rate (a bare file path too)
    folder:/path/to/frames    the images of a folder in name order, at 10 fps (a bare folder path too)

Options follow a ``#``: ``0#width=640&height=480&fps=30&exposure=-6`` (``exposure=auto`` for
automatic; a number is the backend's CAP_PROP_EXPOSURE unit, for V4L2 100 us steps), ``fourcc=MJPG``,
``grey=0`` (keep colour), ``latency=0.02`` (seconds subtracted from the stamp), ``loop=1`` (file and
folder), ``fps=0`` (file and folder: no pacing). Options in the spec win over keyword arguments.

A live camera is read on its own thread; only the newest frame is kept. When it stops
delivering frames for ``lost_after`` seconds (unplugged, network down) it is reported, released
and reopened with exponential backoff; a device missing at start is retried the same way.
Frames are stamped with the host clock when the capture returned them, minus ``latency``.
"""

from __future__ import annotations

import logging
import math
import os
import sys
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from robot.hardware import Camera
from swarm.core.camera_feed import Frame
from swarm.core.errors import ConfigError
from swarm.core.mailbox import Mailbox

Clock = Callable[[], int]  # ns since the Unix epoch
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")
URL_SCHEMES = ("rtsp", "rtsps", "rtmp", "http", "https", "udp", "tcp", "srt")
DEFAULT_FOLDER_FPS = 10.0


class Capture(Protocol):
    """What the cameras use of a cv2.VideoCapture."""

    def isOpened(self) -> bool: ...  # OpenCV's name

    def read(self) -> tuple[bool, Any]: ...

    def set(self, prop: int, value: float) -> bool: ...

    def get(self, prop: int) -> float: ...

    def release(self) -> None: ...


OpenCapture = Callable[[int | str, int], Capture]


def open_videocapture(source: int | str, api: int) -> Capture:
    cap: Capture = cv2.VideoCapture(source, api)
    return cap


@dataclass(frozen=True)
class CaptureSettings:
    """Requested capture properties; None leaves the driver's default."""

    width: int | None = None
    height: int | None = None
    fps: float | None = None
    exposure: float | str | None = None  # "auto", or the backend's CAP_PROP_EXPOSURE value
    fourcc: str | None = None  # e.g. "MJPG": many USB cameras reach full rate only compressed
    grey: bool = True  # the beacon locators take mono8
    latency: float = 0.0  # s from exposure to read() returning, subtracted from the stamp
    loop: bool = False  # file and folder: start again at the end

    def __post_init__(self) -> None:
        for name in ("width", "height"):
            value = getattr(self, name)
            if value is not None and value <= 0:
                raise ConfigError(f"camera {name} must be a positive number of pixels, got {value}")
        if self.fps is not None and (not math.isfinite(self.fps) or self.fps < 0):
            raise ConfigError(f"camera fps must be >= 0, got {self.fps}")
        if isinstance(self.exposure, str) and self.exposure != "auto":
            raise ConfigError(f"camera exposure must be 'auto' or a number, got {self.exposure!r}")
        if self.fourcc is not None and len(self.fourcc) != 4:
            raise ConfigError(f"camera fourcc must be 4 characters (e.g. MJPG), got {self.fourcc!r}")
        if not (math.isfinite(self.latency) and self.latency >= 0):
            raise ConfigError(f"camera latency must be >= 0 s, got {self.latency}")


def to_mono(image: npt.NDArray[np.uint8], grey: bool) -> npt.NDArray[np.uint8]:
    if grey and image.ndim == 3:
        return np.asarray(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), dtype=np.uint8)
    return image


class OpenCVCamera:
    """A live ``cv2.VideoCapture`` source, grabbed on a thread, reopened with backoff when lost."""

    def __init__(
        self,
        source: int | str,
        *,
        api: int = cv2.CAP_ANY,
        settings: CaptureSettings | None = None,
        lost_after: float = 1.0,
        backoff_min: float = 0.5,
        backoff_max: float = 5.0,
        clock: Clock = time.time_ns,
        open_capture: OpenCapture = open_videocapture,
        log: logging.Logger | None = None,
    ) -> None:
        self.source = source
        self.api = api
        self.settings = settings or CaptureSettings()
        self.lost_after = lost_after
        self.backoff_min = backoff_min
        self.backoff_max = max(backoff_max, backoff_min)
        self.clock = clock
        self.log = log or logging.getLogger("robot.cameras")
        self._open_capture = open_capture
        self._frames: Mailbox[Frame] = Mailbox(1)
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self.counts = {"frames": 0, "read_failures": 0, "open_failures": 0, "losses": 0, "reconnects": 0}
        self.backoffs: list[float] = []  # the waits between failed opens (for status and tests)
        self._available = False
        self._thread = threading.Thread(target=self._run, name=f"camera {source}", daemon=True)
        self._thread.start()

    @property
    def available(self) -> bool:
        """True while the capture is open and delivering frames."""
        with self._lock:
            return self._available

    def counters(self) -> dict[str, int]:
        with self._lock:
            return {**self.counts, "skipped": self._frames.dropped}

    def read(self, timeout: float) -> Frame | None:
        return self._frames.get(timeout)

    def close(self) -> None:
        self._stop.set()
        self._thread.join(5.0)

    def _bump(self, name: str) -> None:
        with self._lock:
            self.counts[name] += 1

    def _open(self) -> Capture | None:
        try:
            cap = self._open_capture(self.source, self.api)
        except cv2.error as exc:
            self.log.debug("camera %s: %s", self.source, exc)
            return None
        if not cap.isOpened():
            cap.release()
            return None
        configure(cap, self.settings, self.log, str(self.source))
        return cap

    def _run(self) -> None:
        backoff = self.backoff_min
        cap: Capture | None = None
        seq = 0
        ever_opened = False
        failures = 0
        last_ok = time.monotonic()
        while not self._stop.is_set():
            if cap is None:
                cap = self._open()
                if cap is None:
                    self._bump("open_failures")
                    level = logging.WARNING if failures == 0 else logging.DEBUG  # one warning per outage
                    self.log.log(level, "camera %s cannot be opened; retrying with backoff", self.source)
                    failures += 1
                    with self._lock:
                        self.backoffs.append(backoff)
                    self._stop.wait(backoff)
                    backoff = min(backoff * 2.0, self.backoff_max)
                    continue
                if ever_opened:
                    self._bump("reconnects")
                    self.log.info("camera %s is back", self.source)
                ever_opened = True
                failures = 0
                backoff = self.backoff_min
                last_ok = time.monotonic()
            try:
                ok, image = cap.read()
            except cv2.error:
                ok, image = False, None
            stamp = self.clock() - round(self.settings.latency * 1e9)
            now = time.monotonic()
            if ok and image is not None:
                last_ok = now
                with self._lock:
                    self.counts["frames"] += 1
                    self._available = True
                self._frames.put(Frame(image=to_mono(np.asarray(image, dtype=np.uint8), self.settings.grey),
                                       t_ns=stamp, seq=seq))
                seq += 1
                continue
            self._bump("read_failures")
            if now - last_ok > self.lost_after:
                self._bump("losses")
                with self._lock:
                    self._available = False
                self.log.warning("camera %s lost: no frame for %.1f s; reopening", self.source, self.lost_after)
                cap.release()
                cap = None
                failures = 1  # the warning above covers this outage
                self._stop.wait(backoff)
                continue
            self._stop.wait(0.01)  # a failing read may return at once: do not spin
        if cap is not None:
            cap.release()


def configure(cap: Capture, s: CaptureSettings, log: logging.Logger, name: str) -> None:
    """Apply the requested properties and log what the driver actually took."""
    if s.fourcc is not None:
        cap.set(cv2.CAP_PROP_FOURCC, cv2.VideoWriter.fourcc(*s.fourcc))
    if s.width is not None:
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, s.width)
    if s.height is not None:
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, s.height)
    if s.fps is not None and s.fps > 0:
        cap.set(cv2.CAP_PROP_FPS, s.fps)
    if s.exposure is not None:
        backend = getattr(cap, "getBackendName", lambda: "")()
        v4l2 = backend == "V4L2"  # V4L2 takes 1 (manual) / 3 (auto); the others 0.25 / 0.75
        if s.exposure == "auto":
            cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, 3 if v4l2 else 0.75)
        else:
            cap.set(cv2.CAP_PROP_AUTO_EXPOSURE, 1 if v4l2 else 0.25)
            if not cap.set(cv2.CAP_PROP_EXPOSURE, float(s.exposure)):
                log.warning("camera %s did not take exposure %s", name, s.exposure)
    width, height = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    fps = cap.get(cv2.CAP_PROP_FPS)
    log.info("camera %s open: %dx%d at %.1f fps", name, width, height, fps)
    if (s.width and width and width != s.width) or (s.height and height and height != s.height):
        log.warning("camera %s gives %dx%d, not the %sx%s asked for: the camera file must match what it gives",
                    name, width, height, s.width, s.height)


class _Pacer:
    """Frames at ``fps`` (0: as fast as they are read), waiting on ``stop`` so close() interrupts."""

    def __init__(self, fps: float, stop: threading.Event) -> None:
        self.period = 1.0 / fps if fps > 0 else 0.0
        self.stop = stop
        self.next_due = time.monotonic()

    def wait(self, timeout: float) -> bool:
        """Wait for the next frame's time; False if it is not due within ``timeout``."""
        delay = self.next_due - time.monotonic()
        if delay > timeout:
            self.stop.wait(timeout)
            return False
        if delay > 0:
            self.stop.wait(delay)
        return not self.stop.is_set()

    def done(self) -> None:
        self.next_due = max(self.next_due + self.period, time.monotonic() - self.period)


class VideoFileCamera:
    """A video file as a camera, replayed at its own frame rate (or ``settings.fps``; 0: unpaced)."""

    def __init__(self, path: str | Path, *, settings: CaptureSettings | None = None, clock: Clock = time.time_ns,
                 log: logging.Logger | None = None) -> None:
        self.path = Path(path)
        self.settings = settings or CaptureSettings()
        self.clock = clock
        self.log = log or logging.getLogger("robot.cameras")
        if not self.path.is_file():
            raise ConfigError(f"camera video file {self.path}: no such file")
        self._cap = cv2.VideoCapture(str(self.path))
        if not self._cap.isOpened():
            raise ConfigError(f"camera video file {self.path}: OpenCV cannot decode it")
        own = self._cap.get(cv2.CAP_PROP_FPS)
        fps = self.settings.fps if self.settings.fps is not None else (own if own > 0 else 30.0)
        self._stop = threading.Event()
        self._pacer = _Pacer(fps, self._stop)
        self.seq = 0
        self.finished = False

    def read(self, timeout: float) -> Frame | None:
        if self.finished:
            self._stop.wait(timeout)  # the caller loops on read(): do not make it spin
            return None
        if not self._pacer.wait(timeout):
            return None
        ok, image = self._cap.read()
        if not ok and self.settings.loop and self.seq > 0:
            self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)
            ok, image = self._cap.read()
        if not ok or image is None:
            self.finished = True
            self.log.info("camera %s: end of video after %d frames", self.path, self.seq)
            return None
        self._pacer.done()
        frame = Frame(image=to_mono(np.asarray(image, dtype=np.uint8), self.settings.grey),
                      t_ns=self.clock() - round(self.settings.latency * 1e9), seq=self.seq)
        self.seq += 1
        return frame

    def close(self) -> None:
        self._stop.set()
        self._cap.release()


class ImageFolderCamera:
    """The images of a folder, in name order, as a camera at ``settings.fps`` (default 10; 0: unpaced).

    Unreadable files are skipped and counted (``unreadable``).
    """

    def __init__(self, folder: str | Path, *, settings: CaptureSettings | None = None, clock: Clock = time.time_ns,
                 log: logging.Logger | None = None) -> None:
        self.folder = Path(folder)
        self.settings = settings or CaptureSettings()
        self.clock = clock
        self.log = log or logging.getLogger("robot.cameras")
        if not self.folder.is_dir():
            raise ConfigError(f"camera image folder {self.folder}: no such folder")
        self.files = sorted(p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
        if not self.files:
            raise ConfigError(f"camera image folder {self.folder}: no images ({', '.join(IMAGE_SUFFIXES)})")
        fps = self.settings.fps if self.settings.fps is not None else DEFAULT_FOLDER_FPS
        self._stop = threading.Event()
        self._pacer = _Pacer(fps, self._stop)
        self._index = 0
        self.seq = 0
        self.unreadable = 0
        self.finished = False

    def read(self, timeout: float) -> Frame | None:
        if not self.finished and not self._pacer.wait(timeout):
            return None
        while not self.finished:
            if self._index >= len(self.files):
                if not self.settings.loop or self.seq == 0:
                    self.finished = True
                    self.log.info("camera %s: end of folder after %d frames", self.folder, self.seq)
                    break
                self._index = 0
            path = self.files[self._index]
            self._index += 1
            image = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE if self.settings.grey else cv2.IMREAD_COLOR)
            if image is None:
                self.unreadable += 1
                self.log.warning("camera %s: cannot read %s, skipped", self.folder, path.name)
                continue
            self._pacer.done()
            stamp = self.clock() - round(self.settings.latency * 1e9)
            frame = Frame(image=np.asarray(image, dtype=np.uint8), t_ns=stamp, seq=self.seq)
            self.seq += 1
            return frame
        self._stop.wait(timeout)
        return None

    def close(self) -> None:
        self._stop.set()


# --- the factory -------------------------------------------------------------------------------


@dataclass(frozen=True)
class CameraSpec:
    """A parsed camera source: ``kind`` is device, url, gst, file or folder."""

    kind: str
    target: int | str
    options: dict[str, str] = field(default_factory=dict)


OPTION_KEYS = ("width", "height", "fps", "exposure", "fourcc", "grey", "latency", "loop")


def parse_camera_spec(spec: str) -> CameraSpec:
    """Split a source string into kind, target and ``#key=value&...`` options; ConfigError if bad."""
    text, _, opts = spec.strip().partition("#")
    options: dict[str, str] = {}
    for item in filter(None, opts.split("&")):
        key, eq, value = item.partition("=")
        if not eq or key not in OPTION_KEYS:
            raise ConfigError(f"camera {spec!r}: bad option {item!r} (options: {', '.join(OPTION_KEYS)}, "
                              "as #key=value&key=value)")
        options[key] = value
    if not text:
        raise ConfigError("camera source is empty (e.g. 0, /dev/video0, rtsp://..., file:clip.mp4, folder:DIR)")
    if text == "sim":
        raise ConfigError("camera 'sim' is the simulator's frames: it comes with the robot daemon's zenoh session "
                          "(robot.sim_hardware), not from open_camera")
    scheme, colon, rest = text.partition(":")
    if colon and scheme in ("file", "folder", "gst"):
        if not rest:
            raise ConfigError(f"camera {spec!r}: nothing after {scheme}:")
        return CameraSpec(scheme, rest, options)
    if colon and rest.startswith("//") and scheme.lower() in URL_SCHEMES:
        return CameraSpec("url", text, options)
    if text.isdigit():
        return CameraSpec("device", int(text), options)
    if text.startswith("/dev/"):
        return CameraSpec("device", text, options)
    if os.path.isdir(text):
        return CameraSpec("folder", text, options)
    if os.path.isfile(text):
        return CameraSpec("file", text, options)
    raise ConfigError(f"camera source {spec!r}: not a device index, /dev path, stream URL "
                      f"({', '.join(URL_SCHEMES)}), existing file or folder, gst:, file: or folder: source")


def _settings(spec: CameraSpec, base: CaptureSettings) -> CaptureSettings:
    o = spec.options
    changes: dict[str, Any] = {}
    try:
        for key in ("width", "height"):
            if key in o:
                changes[key] = int(o[key])
        for key in ("fps", "latency"):
            if key in o:
                changes[key] = float(o[key])
        for key in ("grey", "loop"):
            if key in o:
                if o[key] not in ("0", "1", "true", "false"):
                    raise ValueError(f"{key} must be 0 or 1")
                changes[key] = o[key] in ("1", "true")
        if "exposure" in o:
            changes["exposure"] = "auto" if o["exposure"] == "auto" else float(o["exposure"])
        if "fourcc" in o:
            changes["fourcc"] = o["fourcc"]
    except ValueError as exc:
        raise ConfigError(f"camera options {o}: {exc}") from None
    return replace(base, **changes)


def open_camera(
    spec: str,
    *,
    width: int | None = None,
    height: int | None = None,
    fps: float | None = None,
    exposure: float | str | None = None,
    grey: bool = True,
    clock: Clock = time.time_ns,
    log: logging.Logger | None = None,
    lost_after: float = 1.0,
    backoff_min: float = 0.5,
    backoff_max: float = 5.0,
    open_capture: OpenCapture = open_videocapture,
) -> Camera:
    """The camera a source string names (module docstring); ConfigError for a bad or unusable one."""
    parsed = parse_camera_spec(spec)
    settings = _settings(parsed, CaptureSettings(width=width, height=height, fps=fps, exposure=exposure, grey=grey))
    if parsed.kind == "file":
        return VideoFileCamera(str(parsed.target), settings=settings, clock=clock, log=log)
    if parsed.kind == "folder":
        return ImageFolderCamera(str(parsed.target), settings=settings, clock=clock, log=log)
    api = cv2.CAP_ANY
    if parsed.kind == "gst":
        if not cv2.videoio_registry.hasBackend(cv2.CAP_GSTREAMER):
            raise ConfigError(f"camera {spec!r}: this OpenCV build has no GStreamer backend (the PyPI wheels have "
                              "none); use a device index, path or URL, or an OpenCV built with GStreamer")
        api = cv2.CAP_GSTREAMER
    elif parsed.kind == "url":
        api = cv2.CAP_FFMPEG
    elif isinstance(parsed.target, str) and sys.platform.startswith("linux"):
        api = cv2.CAP_V4L2
    return OpenCVCamera(parsed.target, api=api, settings=settings, lost_after=lost_after, backoff_min=backoff_min,
                        backoff_max=backoff_max, clock=clock, open_capture=open_capture, log=log)
