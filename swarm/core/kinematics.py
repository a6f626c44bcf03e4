"""Differential-drive kinematics (Duan et al. 2023, section 3.1, equations 1 to 4).

Shared by the robot (commands to wheel speeds, encoder odometry) and the simulator (integrating
the wheels it is told to turn). Speeds in m/s and rad/s, distances in metres, wheel base ``l``
in metres (48 mm on the SwarmBang robot).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm.core.geometry import Pose2


@dataclass(frozen=True)
class DriveLimits:
    """Wheel base and speed limits of a differential-drive robot."""

    wheel_base: float = 0.048
    v_max: float = 0.12
    w_max: float = math.radians(86.0)

    def clamp(self, v: float, w: float) -> tuple[float, float]:
        """Clamp (v, w) to the limits, keeping the turning radius v / w.

        Scaling both by the same factor keeps the commanded path's curvature, so a go-to
        controller's arc is still the arc it asked for, only slower.
        """
        scale = 1.0
        if abs(v) > self.v_max:
            scale = min(scale, self.v_max / abs(v))
        if abs(w) > self.w_max:
            scale = min(scale, self.w_max / abs(w))
        return v * scale, w * scale


def wheel_speeds(v: float, w: float, wheel_base: float) -> tuple[float, float]:
    """Equation 4: (v, w) -> (v_left, v_right)."""
    half = w * wheel_base / 2.0
    return v - half, v + half


def body_speeds(v_left: float, v_right: float, wheel_base: float) -> tuple[float, float]:
    """Equations 2 and 3: (v_left, v_right) -> (v, w)."""
    return (v_right + v_left) / 2.0, (v_right - v_left) / wheel_base


def integrate_arc(pose: Pose2, d_left: float, d_right: float, wheel_base: float) -> Pose2:
    """Advance ``pose`` by the exact arc both wheels rolled (``d_left``, ``d_right`` in metres).

    Between two encoder readings the wheel speeds are taken as constant, so the motion centre
    follows a circular arc (a straight segment when both wheels rolled the same).
    """
    ds = (d_left + d_right) / 2.0
    dtheta = (d_right - d_left) / wheel_base
    c, s = math.cos(pose.theta), math.sin(pose.theta)
    if abs(dtheta) < 1e-9:
        return Pose2(pose.x + ds * c, pose.y + ds * s, pose.theta + dtheta)
    radius = ds / dtheta
    th1 = pose.theta + dtheta
    return Pose2(
        pose.x + radius * (math.sin(th1) - s),
        pose.y - radius * (math.cos(th1) - c),
        th1,
    )
