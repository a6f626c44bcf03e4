"""The paper's moving experiments as runnable trajectories: straight, square, semicircle. Pure.

Duan et al. 2023, section 4.4: a robot drives a straight line and a square (commands every
0.2 s, up to 120 mm/s and 42 deg/s), and five robots drive semicircles. ``plan(shape, size,
start)`` lays the path out from a start pose, in the frame that pose is in (beacon or global):

- ``straight``: ``size`` metres ahead along the start heading;
- ``square``: sides of ``size`` metres, turning on the spot at each corner (left by default),
  back to the start pose, heading included;
- ``semicircle``: half a circle of diameter ``size`` metres, curving left by default.

``TrajectoryRunner.step(pose, now)`` follows the path closed-loop from the pose estimate in that
same frame and returns the ``Drive`` (v, w, state) to command for the next control period:
pure pursuit along lines and arcs, turning on the spot at corners, speeds sized so that one
period never overshoots a segment's end, clamped to the ``DriveLimits`` (curvature kept).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from robot.behaviour import Drive
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2, angle_diff, wrap_angle
from swarm.core.kinematics import DriveLimits

SHAPES = ("straight", "square", "semicircle")
Point = tuple[float, float]


@dataclass(frozen=True)
class Line:
    start: Point
    end: Point

    @property
    def length(self) -> float:
        return math.dist(self.start, self.end)

    def point_at(self, s: float) -> Point:
        """The point ``s`` metres from the start along the line (beyond the end: its extension)."""
        (x0, y0), (x1, y1) = self.start, self.end
        ux, uy = (x1 - x0) / self.length, (y1 - y0) / self.length
        return (x0 + ux * s, y0 + uy * s)


@dataclass(frozen=True)
class Arc:
    """A circular arc: ``center``, ``radius``, the start point's polar angle about the centre, and
    the signed ``sweep`` (rad, positive counter-clockwise: a left turn)."""

    center: Point
    radius: float
    start_angle: float
    sweep: float

    @property
    def length(self) -> float:
        return abs(self.sweep) * self.radius

    def point_at(self, s: float) -> Point:
        angle = self.start_angle + math.copysign(s / self.radius, self.sweep)
        return (self.center[0] + self.radius * math.cos(angle), self.center[1] + self.radius * math.sin(angle))

    @property
    def start(self) -> Point:
        return self.point_at(0.0)

    @property
    def end(self) -> Point:
        return self.point_at(self.length)


@dataclass(frozen=True)
class Turn:
    """Turn on the spot to ``heading`` (rad, in the path's frame)."""

    heading: float
    length: float = 0.0


Segment = Line | Arc | Turn


@dataclass(frozen=True)
class Path:
    shape: str
    frame: str  # "beacon" or "global": the frame of the poses the runner must be given
    start: Pose2
    segments: tuple[Segment, ...]

    @property
    def length(self) -> float:
        return sum(seg.length for seg in self.segments)

    def waypoints(self, spacing: float = 0.05) -> list[Point]:
        """Points along the path, at most ``spacing`` metres apart, ends included."""
        out: list[Point] = [(self.start.x, self.start.y)]
        for seg in self.segments:
            if isinstance(seg, Turn):
                continue
            n = max(1, math.ceil(seg.length / spacing))
            out += [seg.point_at(seg.length * i / n) for i in range(1, n + 1)]
        return out


def plan(shape: str, size: float, start: Pose2, *, frame: str = "beacon",
         direction: Literal["left", "right"] = "left") -> Path:
    """Lay out one of SHAPES of ``size`` metres from ``start`` (a pose in ``frame``)."""
    if shape not in SHAPES:
        raise ConfigError(f"trajectory shape {shape!r} is not one of {', '.join(SHAPES)}")
    if not (math.isfinite(size) and 0 < size <= 20.0):
        raise ConfigError(f"trajectory size must be in (0, 20] metres, got {size}")
    if direction not in ("left", "right"):
        raise ConfigError(f"trajectory direction must be left or right, got {direction!r}")
    side = 1.0 if direction == "left" else -1.0
    x, y, th = start.x, start.y, start.theta
    segments: list[Segment] = []
    if shape == "straight":
        segments.append(Line((x, y), (x + size * math.cos(th), y + size * math.sin(th))))
    elif shape == "square":
        for _ in range(4):
            nx, ny = x + size * math.cos(th), y + size * math.sin(th)
            segments.append(Line((x, y), (nx, ny)))
            x, y, th = nx, ny, th + side * math.pi / 2
            segments.append(Turn(wrap_angle(th)))
    else:
        radius = size / 2.0
        cx, cy = x - side * radius * math.sin(th), y + side * radius * math.cos(th)
        segments.append(Arc((cx, cy), radius, math.atan2(y - cy, x - cx), side * math.pi))
    return Path(shape, frame, start, tuple(segments))


@dataclass(frozen=True)
class TrajectoryParams:
    speed: float = 0.10  # m/s cruise (the paper drove at up to 0.12)
    turn_rate: float = math.radians(42.0)  # rad/s on the spot (the paper's section 4.4)
    period: float = 0.2  # s each command holds (the paper's update interval)
    lookahead: float = 0.08  # m: pure-pursuit aim point ahead on the path
    tolerance: float = 0.01  # m: a line's or arc's end is reached
    heading_tolerance: float = math.radians(2.0)  # rad: a turn is done
    turn_gain: float = 0.6  # fraction of the remaining turn done in one period
    max_heading_error: float = math.radians(45.0)  # beyond it, turn on the spot back towards the path

    def __post_init__(self) -> None:
        for name in ("speed", "turn_rate", "period", "lookahead", "tolerance", "heading_tolerance", "turn_gain"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"trajectory {name} must be a positive number, got {value}")


class TrajectoryRunner:
    """Follows a Path: ``step(pose, now) -> Drive`` every control period until ``done``."""

    def __init__(self, path: Path, *, limits: DriveLimits, params: TrajectoryParams | None = None) -> None:
        self.path = path
        self.limits = limits
        self.params = params or TrajectoryParams()
        self.index = 0
        self.started: float | None = None
        self.finished: float | None = None
        self._arc_angle: float | None = None  # polar angle last seen on the current arc
        self._arc_progress = 0.0  # rad swept so far along the current arc

    @property
    def done(self) -> bool:
        return self.index >= len(self.path.segments)

    @property
    def segment(self) -> Segment | None:
        return None if self.done else self.path.segments[self.index]

    def _next(self) -> None:
        self.index += 1
        self._arc_angle = None
        self._arc_progress = 0.0

    def step(self, pose: Pose2 | None, now: float) -> Drive:
        """The command for the next period, from the pose estimate (in ``path.frame``) at ``now`` s."""
        if self.started is None:
            self.started = now
        if pose is None:
            return Drive(0.0, 0.0, "no pose")
        while not self.done:
            seg = self.path.segments[self.index]
            drive = self._turn(seg, pose) if isinstance(seg, Turn) else self._follow(seg, pose)
            if drive is not None:
                v, w = self.limits.clamp(drive.v, drive.w)
                return Drive(v, w, drive.state)
            self._next()
        if self.finished is None:
            self.finished = now
        return Drive(0.0, 0.0, "done")

    def _turn(self, seg: Turn, pose: Pose2) -> Drive | None:
        p = self.params
        error = angle_diff(seg.heading, pose.theta)
        if abs(error) <= p.heading_tolerance:
            return None
        return Drive(0.0, self._turn_rate(error), "turn")

    def _turn_rate(self, error: float) -> float:
        p = self.params
        return math.copysign(min(p.turn_rate, p.turn_gain * abs(error) / p.period), error)

    def _progress(self, seg: Line | Arc, pose: Pose2) -> float:
        """Metres travelled along the segment (projected)."""
        if isinstance(seg, Line):
            (x0, y0), (x1, y1) = seg.start, seg.end
            return ((pose.x - x0) * (x1 - x0) + (pose.y - y0) * (y1 - y0)) / seg.length
        angle = math.atan2(pose.y - seg.center[1], pose.x - seg.center[0])
        if self._arc_angle is None:
            self._arc_angle = seg.start_angle
        self._arc_progress += math.copysign(angle_diff(angle, self._arc_angle), seg.sweep)
        self._arc_angle = angle
        return self._arc_progress * seg.radius

    def _follow(self, seg: Line | Arc, pose: Pose2) -> Drive | None:
        p = self.params
        along = self._progress(seg, pose)
        remaining = seg.length - along
        if remaining <= p.tolerance:
            return None
        tx, ty = seg.point_at(max(along, 0.0) + p.lookahead)
        dx, dy = tx - pose.x, ty - pose.y
        distance = math.hypot(dx, dy)
        alpha = angle_diff(math.atan2(dy, dx), pose.theta)
        state = "straight" if isinstance(seg, Line) else "arc"
        if abs(alpha) > p.max_heading_error:
            return Drive(0.0, self._turn_rate(alpha), state)
        v = min(p.speed, remaining / p.period)
        # pure pursuit: the arc through the aim point, tangent to the heading
        w = v * 2.0 * math.sin(alpha) / max(distance, 1e-6)
        if abs(w) > p.turn_rate:
            v *= p.turn_rate / abs(w)
            w = math.copysign(p.turn_rate, w)
        return Drive(v, w, state)
