"""Decoding a video ahead of its consumer, on a thread of its own.

    with FramesAhead(cap) as frames:           # cap: an opened cv2.VideoCapture
        for frame, pos_msec in frames:        # in order, every frame the video holds
            ...

OpenCV decodes without holding the GIL, so while the consumer tracks frame k (Python and small
numpy operations, holding it), frame k + 1 is decoded on another core: a video is processed at
the pace of the slower of the two, not of their sum. The queue is bounded (``depth`` frames),
so memory stays bounded when the consumer is the slower one. The reader owns the capture while
it runs: the container's time stamp (``CAP_PROP_POS_MSEC``) is read with each frame, and the
consumer must not touch ``cap`` until the context is left. An error while decoding is raised in
the consumer, at the frame it happened; leaving the context early (an exception, a stop) stops
the reader within one frame's decode (or 0.1 s when it waits on a full queue).
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Iterator
from types import TracebackType
from typing import Any, cast

POS_MSEC = 0  # cv2.CAP_PROP_POS_MSEC (cv2 is imported lazily by the commands)
_END = object()


class FramesAhead:
    """Iterates ``(frame, pos_msec)`` of an opened capture, decoded ahead (see the module docstring)."""

    def __init__(self, cap: Any, depth: int = 4) -> None:
        if depth < 1:
            raise ValueError(f"depth must be >= 1, got {depth}")
        self._cap = cap
        self._queue: queue.Queue[object] = queue.Queue(maxsize=depth)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="frames-ahead", daemon=True)
        self._ended = False

    def __enter__(self) -> FramesAhead:
        self._thread.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Stop the reader and wait for it (it finishes the frame it is decoding)."""
        self._stop.set()  # a reader waiting on a full queue sees it within its put's time-out
        if self._thread.ident is not None:
            self._thread.join()

    def _put(self, item: object) -> bool:
        while not self._stop.is_set():
            try:
                self._queue.put(item, timeout=0.1)
                return True
            except queue.Full:
                continue
        return False

    def _read(self) -> None:
        read, get = self._cap.read, self._cap.get
        try:
            while not self._stop.is_set():
                ok, frame = read()
                if not ok:
                    break
                if not self._put((frame, float(get(POS_MSEC)))):
                    return
        except BaseException as exc:  # handed to the consumer, raised there
            self._put(exc)
            return
        self._put(_END)

    def __iter__(self) -> Iterator[tuple[Any, float]]:
        if self._thread.ident is None or self._stop.is_set():
            raise RuntimeError("FramesAhead is iterated inside its `with` block")
        while not self._ended:
            item = self._queue.get()
            if item is _END:
                self._ended = True
                return
            if isinstance(item, BaseException):
                self._ended = True
                raise item
            yield cast("tuple[Any, float]", item)
