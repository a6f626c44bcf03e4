"""The robot's belief of its beacon-frame pose between fixes: last fix composed with odometry.

``robot_in_beacon(now) = fix_in_beacon * (odom_at_fix)^-1 * odom_now``. The belief drives the
robot's behaviour; it is never published as a fix: ``pose/beacon`` carries only real fixes.
"""

from __future__ import annotations

from dataclasses import dataclass

from swarm.geometry import Pose2


@dataclass(frozen=True)
class Fix:
    t_ns: int
    robot_in_beacon: Pose2
    quality: float
    odom_at_fix: Pose2


class PoseEstimator:
    def __init__(self) -> None:
        self.last_fix: Fix | None = None

    def add_fix(self, fix: Fix) -> None:
        if self.last_fix is None or fix.t_ns >= self.last_fix.t_ns:
            self.last_fix = fix

    def estimate(self, odom_now: Pose2) -> Pose2 | None:
        fix = self.last_fix
        if fix is None:
            return None
        moved = fix.odom_at_fix.inverse().compose(odom_now)
        return fix.robot_in_beacon.compose(moved)

    def fix_age(self, now_ns: int) -> float | None:
        """Seconds since the last fix's capture, or None if there was none."""
        return None if self.last_fix is None else (now_ns - self.last_fix.t_ns) * 1e-9
