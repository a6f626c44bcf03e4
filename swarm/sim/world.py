"""The simulated robots: kinematics, arena walls and the motor controller's own watchdog. Pure.

Each robot integrates the wheel speeds it was last told, along exact arcs, and stops by itself
when no wheel command came for ``motor_timeout`` seconds (what the real motor controller's
heartbeat timeout does). A robot pushed into a wall stays at the wall; its wheels slip and keep
counting, as real encoders would.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarm.core.geometry import Pose2
from swarm.core.kinematics import integrate_arc


@dataclass(frozen=True)
class Arena:
    """Axis-aligned floor rectangle in G (metres)."""

    x_min: float = 0.0
    y_min: float = 0.0
    x_max: float = 3.0
    y_max: float = 3.0

    def contains(self, x: float, y: float, margin: float = 0.0) -> bool:
        return (self.x_min + margin <= x <= self.x_max - margin) and (self.y_min + margin <= y <= self.y_max - margin)


@dataclass
class SimRobot:
    id: str
    pose: Pose2  # true pose in G
    left: float = 0.0  # commanded wheel speeds, m/s
    right: float = 0.0
    command_time: float = float("-inf")  # when the last wheel command came (world clock, s)
    enc_left: float = 0.0  # cumulative wheel travel, m
    enc_right: float = 0.0
    wheel_base: float | None = None  # its own (a navigator's body), else the world's
    enc_scale: tuple[float, float] = (1.0, 1.0)  # what each encoder counts per metre rolled (a wheel's radius error)


class World:
    def __init__(
        self,
        *,
        arena: Arena,
        robots: dict[str, Pose2],
        wheel_base: float = 0.048,
        max_wheel_speed: float = 0.25,
        motor_timeout: float = 0.5,
        robot_radius: float = 0.03,
    ) -> None:
        self.arena = arena
        self.wheel_base = wheel_base
        self.max_wheel_speed = max_wheel_speed
        self.motor_timeout = motor_timeout
        self.robot_radius = robot_radius
        self.robots = {rid: SimRobot(rid, pose) for rid, pose in robots.items()}

    def add_body(self, body_id: str, pose: Pose2, wheel_base: float,
                 enc_scale: tuple[float, float] = (1.0, 1.0)) -> None:
        """A body of its own wheel base (a mobile navigator): driven, integrated and walled like a robot;
        ``enc_scale``: its encoders' counts per metre rolled (1: exact), so its odometry drifts."""
        self.robots[body_id] = SimRobot(body_id, pose, wheel_base=wheel_base, enc_scale=enc_scale)

    def command(self, robot_id: str, left: float, right: float, now: float) -> bool:
        """Set a robot's wheel speeds (clamped to the motors' limit); False if no such robot."""
        robot = self.robots.get(robot_id)
        if robot is None:
            return False
        lim = self.max_wheel_speed
        robot.left = max(-lim, min(lim, left))
        robot.right = max(-lim, min(lim, right))
        robot.command_time = now
        return True

    def step(self, now: float, dt: float) -> None:
        """Advance every robot by ``dt`` seconds ending at ``now``."""
        for robot in self.robots.values():
            if now - robot.command_time > self.motor_timeout:
                robot.left = robot.right = 0.0
            d_left, d_right = robot.left * dt, robot.right * dt
            robot.enc_left += d_left * robot.enc_scale[0]
            robot.enc_right += d_right * robot.enc_scale[1]
            moved = integrate_arc(robot.pose, d_left, d_right, robot.wheel_base or self.wheel_base)
            m = self.robot_radius
            a = self.arena
            x = min(max(moved.x, a.x_min + m), a.x_max - m)
            y = min(max(moved.y, a.y_min + m), a.y_max - m)
            robot.pose = Pose2(x, y, moved.theta)
