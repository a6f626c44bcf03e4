"""Wheel odometry from cumulative encoder readings, with exact arc integration. Pure.

The odometry frame O is the robot's pose at its first reading. A reading that goes back in time,
or implies a wheel speed beyond ``max_wheel_speed``, is rejected (counted) and resynchronises
the reference, so a glitch costs one interval instead of a jump in the pose.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

from robot.hardware import EncoderReading
from swarm.core.geometry import Pose2, interpolate_pose
from swarm.core.kinematics import body_speeds, integrate_arc


@dataclass(frozen=True)
class OdomSample:
    t_ns: int
    pose: Pose2  # robot in O
    v: float
    w: float


class Odometry:
    def __init__(self, *, wheel_base: float, max_wheel_speed: float = 1.0, history: int = 64) -> None:
        self.wheel_base = wheel_base
        self.max_wheel_speed = max_wheel_speed
        self.pose = Pose2()
        self.v = 0.0
        self.w = 0.0
        self.rejected = 0
        self._last: EncoderReading | None = None
        self._history: deque[OdomSample] = deque(maxlen=history)

    def update(self, reading: EncoderReading) -> bool:
        """Integrate a new reading; False if it was not newer or was implausible."""
        last = self._last
        if last is None:
            self._last = reading
            self._history.append(OdomSample(reading.t_ns, self.pose, 0.0, 0.0))
            return True
        if reading.t_ns <= last.t_ns:
            return False
        dt = (reading.t_ns - last.t_ns) * 1e-9
        d_left, d_right = reading.left - last.left, reading.right - last.right
        self._last = reading
        if max(abs(d_left), abs(d_right)) > self.max_wheel_speed * dt + 1e-3:
            self.rejected += 1
            return False
        self.pose = integrate_arc(self.pose, d_left, d_right, self.wheel_base)
        self.v, self.w = body_speeds(d_left / dt, d_right / dt, self.wheel_base)
        self._history.append(OdomSample(reading.t_ns, self.pose, self.v, self.w))
        return True

    @property
    def latest(self) -> OdomSample | None:
        return self._history[-1] if self._history else None

    def pose_at(self, t_ns: int, max_extrapolation: float = 0.25) -> Pose2 | None:
        """The odometry pose at ``t_ns``: interpolated in the recent history, or extrapolated along
        the last (v, w) up to ``max_extrapolation`` s past the last reading (a frame often comes
        between two encoder readings: with a 48 mm wheel base, 50 ms of turning is degrees).
        None when outside."""
        hist = self._history
        if not hist or t_ns < hist[0].t_ns:
            return None
        if t_ns >= hist[-1].t_ns:
            last = hist[-1]
            dt = (t_ns - last.t_ns) * 1e-9
            if dt > max_extrapolation:
                return None
            half = last.w * self.wheel_base / 2.0
            return integrate_arc(last.pose, (last.v - half) * dt, (last.v + half) * dt, self.wheel_base)
        for older, newer in zip(list(hist)[:-1], list(hist)[1:]):
            if older.t_ns <= t_ns <= newer.t_ns:
                return interpolate_pose(older.pose, older.t_ns, newer.pose, newer.t_ns, t_ns)
        return hist[-1].pose
