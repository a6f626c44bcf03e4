"""What a robot does on its own: wander inside a disc around the beacon, or drive to a waypoint.

Pure: a behaviour takes the pose belief (robot in B, or None) and the time, and returns a
``Drive`` (v, w and a state name). The daemon applies limits and sends wheel speeds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm.core.geometry import Pose2, angle_diff


@dataclass(frozen=True)
class Drive:
    v: float
    w: float
    state: str


@dataclass(frozen=True)
class WanderParams:
    cruise: float = 0.08  # m/s
    radius: float = 0.8  # stay within this distance of the beacon origin (m), inside its coverage
    turn_gain: float = 1.5  # rad/s per rad of heading error when heading back
    drift: float = 0.35  # max random turn rate while cruising (rad/s)
    drift_period: float = 3.0  # seconds between changes of the random turn rate


class Wander:
    """Cruise with a slowly changing random turn; head back when outside ``radius``."""

    def __init__(self, params: WanderParams, seed: int) -> None:
        self.params = params
        self.rng = np.random.default_rng(seed)
        self.turn = 0.0
        self.next_change = -math.inf
        self.state = "search"

    def step(self, robot_in_beacon: Pose2 | None, now: float) -> Drive:
        p = self.params
        if now >= self.next_change:
            self.turn = float(self.rng.uniform(-p.drift, p.drift))
            self.next_change = now + p.drift_period * float(self.rng.uniform(0.5, 1.5))
        if robot_in_beacon is None:
            self.state = "search"  # never localized: a slow circle until the beacon comes into view
            return Drive(0.03, 0.3, self.state)
        x, y = robot_in_beacon.x, robot_in_beacon.y
        distance = math.hypot(x, y)
        if self.state == "return" and distance < 0.7 * p.radius:
            self.state = "cruise"
        elif distance > p.radius:
            self.state = "return"
        if self.state == "return":
            error = angle_diff(math.atan2(-y, -x), robot_in_beacon.theta)
            v = p.cruise * max(0.0, math.cos(error)) ** 2
            return Drive(v, p.turn_gain * error, self.state)
        self.state = "cruise"
        return Drive(p.cruise, self.turn, self.state)


@dataclass(frozen=True)
class GoToParams:
    tolerance: float = 0.02  # m: arrived
    speed: float = 0.10  # m/s cruise towards the goal
    heading_gain: float = 2.0  # rad/s per rad


def go_to(robot_in_beacon: Pose2, goal_in_beacon: tuple[float, float], params: GoToParams) -> Drive:
    """One step of a unicycle go-to controller: turn towards the goal, slow down near it."""
    dx, dy = goal_in_beacon[0] - robot_in_beacon.x, goal_in_beacon[1] - robot_in_beacon.y
    distance = math.hypot(dx, dy)
    if distance < params.tolerance:
        return Drive(0.0, 0.0, "arrived")
    error = angle_diff(math.atan2(dy, dx), robot_in_beacon.theta)
    v = min(params.speed, 1.5 * distance) * max(0.0, math.cos(error))
    return Drive(v, params.heading_gain * error, "goto")


@dataclass(frozen=True)
class TourParams:
    """Stops (x, y, theta) in the beacon frame, visited in turn, forever: drive there (on odometry
    when the beacon is out of view), turn to theta, hold ``dwell`` seconds. An explorer that
    self-positions at a place beyond the beacon's area, as the site-localization paper's robot
    homes on a corner, recognizes the site there."""

    stops: tuple[tuple[float, float, float], ...] = ()
    dwell: float = 20.0  # s at each stop
    heading_tolerance: float = 0.01  # rad: aligned


class Tour:
    def __init__(self, params: TourParams, goto: GoToParams) -> None:
        self.params = params
        self.goto = goto
        self.index = 0
        self.hold_until: float | None = None
        self.rounds = 0  # times every stop was visited (its dwell held at the last)

    def step(self, robot_in_beacon: Pose2 | None, now: float) -> Drive:
        p = self.params
        if not p.stops or robot_in_beacon is None:
            return Drive(0.0, 0.0, "idle" if not p.stops else "search")
        if self.hold_until is not None:
            if now < self.hold_until:
                return Drive(0.0, 0.0, f"at stop {self.index + 1}")
            self.hold_until = None
            if self.index + 1 == len(p.stops):
                self.rounds += 1
            self.index = (self.index + 1) % len(p.stops)
        x, y, theta = p.stops[self.index]
        drive = go_to(robot_in_beacon, (x, y), self.goto)
        if drive.state != "arrived":
            return Drive(drive.v, drive.w, f"to stop {self.index + 1}")
        error = angle_diff(theta, robot_in_beacon.theta)
        if abs(error) > p.heading_tolerance:
            return Drive(0.0, self.goto.heading_gain * error, f"to stop {self.index + 1}")
        self.hold_until = now + p.dwell
        return Drive(0.0, 0.0, f"at stop {self.index + 1}")
