"""Frames wait for the odometry that covers them. Pure (time is given).

A frame's fix is carried forward to now, and its pose back to the exposure, by the odometry
between the two (``robot.localizer``). When the newest encoder reading is older than the frame,
that odometry is an extrapolation along the last wheel speeds, wrong by whatever the wheels did
since: 50 ms of a turn started at 1.5 rad/s is 4 degrees. Encoders are read every 50 ms, frames
come at 30 Hz, and a busy machine delays either, so a frame is held until a reading at or after
its capture time has come, or for ``wait`` seconds at most (a controller that went silent must not
stop localization; then the extrapolation is the best there is).

    hold = FrameHold(wait=0.1)
    hold.put(frame, now)
    for frame in hold.ready(latest_odometry_t_ns, now): localizer.locate(frame)
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterator

from swarm.core.camera_feed import Frame


class FrameHold:
    """Frames in arrival order, each released once odometry covers it or it has waited ``wait`` s."""

    def __init__(self, *, wait: float, capacity: int = 8) -> None:
        self.wait = wait
        self._held: deque[tuple[Frame, float]] = deque()
        self.capacity = capacity
        self.released_uncovered = 0  # frames that went on without odometry covering them
        self.dropped = 0  # frames pushed out by newer ones (a stalled loop)

    def put(self, frame: Frame, now: float) -> None:
        """A frame arrived at ``now`` (monotonic s)."""
        if len(self._held) >= self.capacity:
            self._held.popleft()
            self.dropped += 1
        self._held.append((frame, now))

    def ready(self, odometry_t_ns: int | None, now: float) -> Iterator[Frame]:
        """The held frames that may go now, oldest first: covered by the odometry up to
        ``odometry_t_ns`` (the newest encoder reading's time, None before any), or waited long enough."""
        while self._held:
            frame, arrived = self._held[0]
            covered = odometry_t_ns is not None and odometry_t_ns >= frame.t_ns
            if not covered and now - arrived < self.wait:
                return
            self._held.popleft()
            if not covered:
                self.released_uncovered += 1
            yield frame

    def __len__(self) -> int:
        return len(self._held)
