"""A mobile navigator's body: its wheels, and where it believes it is. Pure but for its ports.

The navigator drives through the same motor-controller port as a robot (``robot.hardware``: the
simulator's, or a serial controller) with the robot's wheel odometry. Its pose in G is its start
pose carried by odometry, re-anchored by each external fix while it drives (a port: the simulator's
truth with noise in tests, a motion-capture or a survey fix on real hardware) and, while it stands
to settle at a stop, the mean of the fixes of that stand. The beacon is projected straight above
its centre, B's x axis along its heading: B in G is this pose.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from robot.behaviour import GoToParams, go_to
from robot.hardware import MotorController
from robot.odometry import Odometry
from swarm.core.geometry import Pose2, angle_diff
from swarm.core.kinematics import DriveLimits, wheel_speeds


@dataclass(frozen=True)
class BodyParams:
    wheel_base: float = 0.10  # m
    speed: float = 0.20  # m/s cruise towards a stop
    w_max: float = 1.5  # rad/s
    tolerance: float = 0.02  # m: at the stop
    heading_tolerance: float = math.radians(2.0)  # rad: turned to the stop's heading


class NavigatorBody:
    """Wheels, odometry, external fixes; ``drive_to`` one control step towards a pose."""

    def __init__(self, motors: MotorController, start: Pose2, params: BodyParams = BodyParams()) -> None:
        self.motors = motors
        self.params = params
        self.limits = DriveLimits(wheel_base=params.wheel_base, v_max=params.speed, w_max=params.w_max)
        self.goto = GoToParams(tolerance=params.tolerance, speed=params.speed, heading_gain=2.5)
        self.odometry = Odometry(wheel_base=params.wheel_base)
        self.anchor = start  # the body in G at odometry pose ``anchor_odom``
        self.anchor_odom = Pose2()
        self._stand: list[Pose2] = []  # fixes while standing to settle
        self.fixes = 0

    @property
    def pose(self) -> Pose2:
        """The body (and B) in G now: the anchor carried by odometry since."""
        return self.anchor.compose(self.anchor_odom.inverse().compose(self.odometry.pose))

    def update(self) -> None:
        """Take the controller's newest encoder reading."""
        reading = self.motors.read_encoders()
        if reading is not None:
            self.odometry.update(reading)

    def external_fix(self, body_in_global: Pose2, t_ns: int, standing: bool) -> None:
        """A fix of the body in G at ``t_ns``: standing, averaged with the stand's others; driving,
        the new anchor (at the odometry pose of its time)."""
        self.fixes += 1
        if standing:
            self._stand.append(body_in_global)
            n = len(self._stand)
            x = sum(p.x for p in self._stand) / n
            y = sum(p.y for p in self._stand) / n
            theta = math.atan2(sum(math.sin(p.theta) for p in self._stand), sum(math.cos(p.theta) for p in self._stand))
            self.anchor, self.anchor_odom = Pose2(x, y, theta), self.odometry.pose
            return
        self._stand.clear()
        at = self.odometry.pose_at(t_ns) or self.odometry.pose
        self.anchor, self.anchor_odom = body_in_global, at

    def begin_stand(self) -> None:
        """Standing from now: fixes are averaged from here on."""
        self._stand.clear()

    def drive_to(self, goal: Pose2) -> bool:
        """One control step towards ``goal`` (position, then heading); True once there (wheels stopped)."""
        here = self.pose
        drive = go_to(here, (goal.x, goal.y), self.goto)
        if drive.state == "arrived":
            error = angle_diff(goal.theta, here.theta)
            if abs(error) <= self.params.heading_tolerance:
                self.stop()
                return True
            v, w = 0.0, max(-self.params.w_max, min(self.params.w_max, 2.0 * error + math.copysign(0.05, error)))
        else:
            v, w = self.limits.clamp(drive.v, drive.w)
        self.motors.set_wheel_speeds(*wheel_speeds(v, w, self.params.wheel_base))
        return False

    def stop(self) -> None:
        self.motors.stop()
