"""Recorded frames as a camera: a video file at its own frame rate, or the images of a folder in name order."""

from __future__ import annotations

import logging
import threading
import time
from collections.abc import Callable
from pathlib import Path

import cv2
import numpy as np

from robot.capture_settings import CaptureSettings
from robot.live_camera import Clock, to_mono
from swarm.core.camera_feed import Frame
from swarm.core.errors import ConfigError

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".pgm", ".ppm", ".webp")
DEFAULT_FOLDER_FPS = 10.0


class _Pacer:
    """Frames at ``fps`` (0: as fast as they are read), waiting on ``stop`` so close() interrupts;
    ``now`` is the monotonic clock in seconds (a parameter so tests can drive time)."""

    def __init__(self, fps: float, stop: threading.Event, now: Callable[[], float] = time.monotonic) -> None:
        self.period = 1.0 / fps if fps > 0 else 0.0
        self.stop = stop
        self.now = now
        self.next_due = now()

    def wait(self, timeout: float) -> bool:
        """Wait for the next frame's time; False if it is not due within ``timeout``."""
        delay = self.next_due - self.now()
        if delay > timeout:
            self.stop.wait(timeout)
            return False
        if delay > 0:
            self.stop.wait(delay)
        return not self.stop.is_set()

    def done(self) -> None:
        """A frame went out now: the next is due a period after this one's due time, or now if the
        reader is later than that (it catches up by one frame, never a burst, and never drifts slow)."""
        self.next_due = max(self.next_due + self.period, self.now())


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
