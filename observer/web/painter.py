"""The page's frames drawn off the tracking loop.

Drawing the overlay and encoding the JPEG cost about as much as tracking a frame. Done in the
observer's loop they made tracking miss frames whenever someone watched the page on a busy
machine, and a blink code missed frames is a robot not identified. So the loop only hands the
newest frame over (``submit``) and a thread of the painter's own draws it; a frame that comes
while the last is still being drawn replaces the waiting one (``skipped``): the page shows the
newest frame it can, the tracker sees every frame it can.

    painter = Painter(draw)          # draw(job) draws and publishes one frame
    painter.submit(job)              # from the observer's loop: never blocks on drawing
    painter.wait_idle(1.0)           # tests: every submitted job drawn (or dropped for a newer one)
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Callable
from typing import Generic, TypeVar

J = TypeVar("J")


class Painter(Generic[J]):
    """One thread that runs ``draw`` on the newest submitted job, dropping those it had no time for."""

    def __init__(self, draw: Callable[[J], None], *, log: logging.Logger | None = None,
                 name: str = "page-painter") -> None:
        self._draw = draw
        self._log = log or logging.getLogger("observer.web.painter")
        self._cv = threading.Condition()
        self._job: J | None = None
        self._submitted = 0
        self._finished = 0  # jobs drawn or replaced, by submission count
        self._closing = False
        self.drawn = 0
        self.skipped = 0  # jobs replaced by a newer one before they were drawn
        self.failed = 0
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, job: J) -> None:
        """Draw ``job`` when the painter is free; a job still waiting is dropped for it."""
        with self._cv:
            if self._job is not None:
                self.skipped += 1
            self._job = job
            self._submitted += 1
            self._cv.notify_all()

    def wait_idle(self, timeout: float) -> bool:
        """True once every job submitted so far is drawn or replaced, False at ``timeout``."""
        with self._cv:
            return self._cv.wait_for(lambda: self._finished >= self._submitted, timeout)

    def close(self, timeout: float = 2.0) -> None:
        with self._cv:
            self._closing = True
            self._cv.notify_all()
        self._thread.join(timeout)

    def _run(self) -> None:
        while True:
            with self._cv:
                self._cv.wait_for(lambda: self._job is not None or self._closing)
                if self._closing:
                    return
                job, self._job, upto = self._job, None, self._submitted
            assert job is not None  # woken for a job, not for closing
            try:
                self._draw(job)
                self.drawn += 1
            except Exception:
                self.failed += 1
                if self.failed == 1:
                    self._log.exception("drawing the page's frame failed (counted; later failures are not logged)")
            with self._cv:
                self._finished = upto
                self._cv.notify_all()
