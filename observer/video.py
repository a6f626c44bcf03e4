"""The offline observer over a video file (``swarm observe``): frames decoded (ahead, on a thread of
their own, or in turn), timed by the container's stamps or their index, run through an
``Observer``, the contract's TRACKS.jsonl lines written, and the annotated video drawn.
"""

from __future__ import annotations

import contextlib
import math
import os
import threading
import time
from collections import deque
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import IO, Any

os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")  # FFmpeg's own complaints: open_video's errors say it
import cv2
import numpy as np
import numpy.typing as npt

from observer.frames_ahead import POS_MSEC, FramesAhead
from observer.observer import Observer, TrackReport
from observer.overlay import OverlaySettings, draw_overlay
from swarm.core.camera import CameraInfo
from swarm.core.errors import ConfigError
from swarm.core.progress import Progress


@dataclass
class ObserveSummary:
    frames: int = 0
    seconds: float = 0.0
    lines: int = 0
    identified: set[str] = field(default_factory=set)

    @property
    def fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else 0.0


def track_line(frame: int, r: TrackReport) -> str:
    """The contract's JSON line for one identified robot in one frame (ids need no escaping)."""
    return (f'{{"frame":{frame},"id":"{r.id}","u":{r.u:.3f},"v":{r.v:.3f},'
            f'"x":{r.x:.5f},"y":{r.y:.5f}}}\n')


def open_video(path: str) -> tuple[object, float, int, tuple[int, int]]:
    """An opened cv2.VideoCapture with its fps, frame count and size; ConfigError if unreadable."""
    if not os.path.isfile(path):
        raise ConfigError(f"{path}: no such video file")
    cap = cv2.VideoCapture(path)
    if not cap.isOpened():
        raise ConfigError(f"{path}: cannot read video (not a video file OpenCV can decode)")
    width, height = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH)), int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
    if width <= 0 or height <= 0:
        cap.release()
        raise ConfigError(f"{path}: cannot read video (no frame size)")
    return cap, float(cap.get(cv2.CAP_PROP_FPS) or 0.0), int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0), (width, height)


class Annotator:
    """Draws each frame of ``--annotated``: the observer's overlay (id labels, headings, the world
    frame's axes, each robot's track history) plus a grey ring on every unidentified light."""

    def __init__(self, H_image_to_world: npt.ArrayLike, history_length: int = 60,
                 lens: CameraInfo | None = None) -> None:
        self.H = H_image_to_world
        self.lens = lens
        self.settings = OverlaySettings(history_length=history_length)
        self._history: dict[str, deque[tuple[float, float]]] = {}

    def __call__(self, frame: npt.NDArray[np.uint8], reports: list[TrackReport]) -> npt.NDArray[np.uint8]:
        for r in reports:
            if r.id is not None:
                self._history.setdefault(r.id, deque(maxlen=self.settings.history_length)).append((r.u, r.v))
        shown = [r for r in reports if r.id is not None]
        out = draw_overlay(frame, H_image_to_world=self.H, robots=shown, settings=self.settings,
                           history={rid: list(h) for rid, h in self._history.items()}, lens=self.lens)
        for r in reports:
            if r.id is None:
                cv2.circle(out, (round(r.u), round(r.v)), 6, (128, 128, 128), 1, cv2.LINE_AA)
        return out


class VideoClock:
    """Capture times of a video's frames (s): the container's time stamps where it has them (a gap
    in them is frames the camera dropped), else frame index / fps. A stamp that is missing, not
    finite or not after the previous one falls back to the index, kept after the last good stamp."""

    def __init__(self, fps: float) -> None:
        self.fps = fps
        self._last: float | None = None
        self.stamped = 0  # frames timed by the container

    def time(self, index: int, pos_msec: float) -> float:
        by_index = index / self.fps
        t = pos_msec / 1e3
        if index > 0 and math.isfinite(t) and t > 0 and (self._last is None or t > self._last):
            self._last = t
            self.stamped += 1
            return t
        t = by_index if self._last is None else max(by_index, self._last + 1.0 / self.fps)
        self._last = t
        return t


@contextlib.contextmanager
def _frames_in_turn(cap: object) -> Iterator[Iterator[tuple[Any, float]]]:
    """``(frame, pos_msec)`` of an opened capture, each decoded when asked for (as FramesAhead yields them)."""
    def frames() -> Iterator[tuple[Any, float]]:
        while True:
            ok, frame = cap.read()  # type: ignore[attr-defined]
            if not ok:
                return
            yield frame, float(cap.get(POS_MSEC))  # type: ignore[attr-defined]

    yield frames()


@contextlib.contextmanager
def _opencv_threads(n: int | None) -> Iterator[None]:
    """OpenCV's own worker threads limited to ``n`` (None: left as they are) while inside, then restored.

    With frames decoded ahead, the reader thread keeps a core busy; the per-frame OpenCV calls of the
    observer (a grey conversion of the frame, thresholds and contours of small windows) are too small
    to gain from OpenCV's worker pool, which only competes with the reader for the cores. Measured on
    2 cores, realistic 8 robots: Observer.process 1.53 ms a frame with one OpenCV thread, 1.84 ms with
    the pool, the pipeline 0.52-0.54 x the floor instead of 0.45-0.46 (outputs identical)."""
    if n is None:
        yield
        return
    before = cv2.getNumThreads()
    cv2.setNumThreads(n)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def observe_video(cap: object, observer: Observer, out: IO[str], *, fps: float, stop: threading.Event | None = None,
                  progress: Progress | None = None, annotated: object | None = None,
                  annotate: Annotator | None = None, ahead: bool = True) -> ObserveSummary:
    """Run ``observer`` over every frame of an opened cv2.VideoCapture; write the contract's lines to ``out``.

    Frames are decoded ahead on another thread (``FramesAhead``), so decoding overlaps tracking;
    ``ahead=False`` decodes each frame in turn on this one (what one core gives).
    ``annotated``: an opened cv2.VideoWriter that gets every frame as drawn by ``annotate``.
    The summary's ``seconds`` include decoding, tracking and writing.
    """
    summary = ObserveSummary()
    clock = VideoClock(fps)
    write = out.write
    start = time.perf_counter()
    frame_no = 0
    with _opencv_threads(1 if ahead else None), FramesAhead(cap) if ahead else _frames_in_turn(cap) as frames:
        for frame, pos_msec in frames:
            if stop is not None and stop.is_set():
                break
            reports = observer.process(frame, clock.time(frame_no, pos_msec))
            for r in reports:
                if r.identified:
                    write(track_line(frame_no, r))
                    summary.lines += 1
                    summary.identified.add(str(r.id))
            if annotated is not None:
                drawn = annotate(frame, reports) if annotate is not None else frame
                annotated.write(drawn)  # type: ignore[attr-defined]
            frame_no += 1
            if progress is not None:
                progress.step()
    summary.frames = frame_no
    summary.seconds = time.perf_counter() - start
    return summary
