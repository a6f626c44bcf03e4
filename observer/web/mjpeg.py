"""The page's video: the latest augmented frame as a JPEG, and the MJPEG stream of them.

    frames = LatestFrame()
    frames.put(encode_jpeg(image, 80), t_ns, (width, height))   # the observer's thread, each frame
    for chunk in mjpeg_stream(frames): wfile.write(chunk)       # an HTTP thread per viewer

The stream is ``multipart/x-mixed-replace``; each part carries ``X-Frame-Time``, the frame's capture
time (ns since the epoch), so a client can measure the page's end-to-end delay (bench/page_delay.py).
"""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

U8Image = npt.NDArray[np.uint8]
BOUNDARY = "frame"
CONTENT_TYPE = f"multipart/x-mixed-replace; boundary={BOUNDARY}"


def encode_jpeg(image_bgr: U8Image, quality: int) -> bytes | None:
    """The image as a JPEG of this quality (0-100); None if OpenCV cannot encode it."""
    ok, buf = cv2.imencode(".jpg", image_bgr, [cv2.IMWRITE_JPEG_QUALITY, quality])
    return buf.tobytes() if ok else None


class LatestFrame:
    """The latest JPEG with its sequence number and capture time; viewers wait for the next one.

    Reading it marks the video as watched (``watched_within``): the observer draws the overlay only
    while someone is looking."""

    def __init__(self) -> None:
        self._cv = threading.Condition()
        self._jpeg: bytes | None = None
        self._seq = 0
        self._t_ns = 0
        self._size = (0, 0)
        self._last_view = 0.0  # time.monotonic() of the last read
        self._closing = False

    def put(self, jpeg: bytes, t_ns: int, size: tuple[int, int]) -> None:
        """A new frame: ``t_ns`` its capture time, ``size`` (width, height) in pixels."""
        with self._cv:
            self._jpeg, self._t_ns, self._size = jpeg, t_ns, size
            self._seq += 1
            self._cv.notify_all()

    def latest(self) -> tuple[int, bytes | None, int]:
        """(sequence number, JPEG or None, capture time in ns) of the latest frame."""
        self._last_view = time.monotonic()
        with self._cv:
            return self._seq, self._jpeg, self._t_ns

    def wait(self, after: int, timeout: float) -> tuple[int, bytes | None, int]:
        """The first frame newer than sequence number ``after`` (or the latest, at timeout or close)."""
        self._last_view = time.monotonic()
        with self._cv:
            self._cv.wait_for(lambda: self._seq != after or self._closing, timeout)
            return self._seq, self._jpeg, self._t_ns

    @property
    def size(self) -> tuple[int, int]:
        """(width, height) of the latest frame, (0, 0) before the first."""
        with self._cv:
            return self._size

    @property
    def has_frame(self) -> bool:
        with self._cv:
            return self._jpeg is not None

    def watched_within(self, seconds: float) -> bool:
        return time.monotonic() - self._last_view <= seconds

    @property
    def closing(self) -> bool:
        return self._closing

    def close(self) -> None:
        """Wake every waiting viewer: their streams end."""
        with self._cv:
            self._closing = True
            self._cv.notify_all()


def mjpeg_part(jpeg: bytes, t_ns: int) -> bytes:
    """One part of the stream: boundary, headers, the JPEG."""
    head = (f"--{BOUNDARY}\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n"
            f"X-Frame-Time: {t_ns}\r\n\r\n")
    return head.encode() + jpeg + b"\r\n"


def mjpeg_stream(frames: LatestFrame, poll_s: float = 0.5) -> Iterator[bytes]:
    """The stream's parts: the latest frame at once, then each newer one, until ``frames`` closes."""
    seq, jpeg, t_ns = frames.latest()
    sent = -1 if jpeg is not None else seq
    while not frames.closing:
        if seq == sent or jpeg is None:
            seq, jpeg, t_ns = frames.wait(sent, poll_s)
            continue
        yield mjpeg_part(jpeg, t_ns)
        sent = seq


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
