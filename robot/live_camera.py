"""A live camera: an OpenCV ``VideoCapture`` (device, stream, GStreamer pipeline) grabbed on its own thread.

Only the newest frame is kept. When it stops delivering frames for ``lost_after`` seconds
(unplugged, network down) it is reported, released and reopened with exponential backoff; a
device missing at start is retried the same way. Frames are stamped with the host clock when the
capture returned them, minus ``settings.latency``. The capture is injected (``open_capture``), so
tests drive a camera that disappears and comes back without hardware.
"""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from robot.capture_settings import CaptureSettings
from swarm.core.camera_feed import Frame
from swarm.core.mailbox import Mailbox

Clock = Callable[[], int]  # ns since the Unix epoch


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
