"""observer.web.painter: the page's frames drawn in a thread of their own, the newest first."""

from __future__ import annotations

import threading

from observer.web.painter import Painter


def test_the_newest_job_is_drawn_and_the_ones_it_replaced_are_counted() -> None:
    started, release = threading.Event(), threading.Event()
    drawn: list[int] = []

    def draw(job: int) -> None:
        if job == 0:
            started.set()
            release.wait(5.0)  # the first frame takes long to draw
        drawn.append(job)

    painter = Painter(draw)
    try:
        painter.submit(0)
        assert started.wait(5.0)
        for job in (1, 2, 3):  # meanwhile the loop goes on: submit never waits for the drawing
            painter.submit(job)
        assert not painter.wait_idle(0.05)
        release.set()
        assert painter.wait_idle(5.0)
        assert drawn == [0, 3]  # 1 and 2 were replaced while 0 was being drawn
        assert painter.skipped == 2 and painter.drawn == 2
    finally:
        painter.close()


def test_a_failing_draw_is_counted_and_the_painter_goes_on() -> None:
    drawn: list[int] = []

    def draw(job: int) -> None:
        if job < 0:
            raise ValueError("a frame that cannot be drawn")
        drawn.append(job)

    painter = Painter(draw)
    try:
        painter.submit(-1)
        assert painter.wait_idle(5.0)
        painter.submit(7)
        assert painter.wait_idle(5.0)
        assert drawn == [7] and painter.failed == 1
    finally:
        painter.close()
