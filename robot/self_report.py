"""What the demo robots show about their internal state (the layers are pure: state in, viz items
out; ``show_state`` hands them to the robot's ``RobotViz``).

- ``uncertainty``: the 95 % ellipse of the pose filter's position covariance, in R;
- ``path``: where the robot is heading: the arc its current (v, w) traces over the next seconds,
  or the straight line to its waypoint;
- ``neighbours``: where it believes the other robots are (their last beacon-frame poses), in R.
"""

from __future__ import annotations

import math

import numpy as np

from robot.behaviour import Drive
from robot.localizer import Localizer
from robot.modes import ModeController
from robot.viz import RobotViz, Style, ellipse_polygon, item
from swarm.core.geometry import FloatArray, Pose2
from swarm.core.kinematics import integrate_arc
from swarm.core.messages import VizItem

HORIZON_S = 3.0


def uncertainty_layer(robot_in_beacon: Pose2, cov_in_beacon: FloatArray) -> list[VizItem]:
    """The position covariance (B) turned into R: cov_R = Rot(-theta) cov_B Rot(theta)."""
    c, s = math.cos(robot_in_beacon.theta), math.sin(robot_in_beacon.theta)
    rot = np.array([[c, -s], [s, c]])
    cov_r = rot.T @ np.asarray(cov_in_beacon)[:2, :2] @ rot
    sigma = math.sqrt(max(float(np.trace(cov_r)) / 2.0, 0.0))
    return [item(ellipse_polygon(cov_r), style=Style(alpha=0.6, width=1.0, fill=True),
                 label=f"95 % ({100 * sigma:.1f} cm)")]


def path_layer(drive: Drive, goal_in_robot: tuple[float, float] | None, wheel_base: float) -> list[VizItem]:
    if goal_in_robot is not None:
        gx, gy = goal_in_robot
        return [item(f"LINESTRING (0 0, {gx:.4f} {gy:.4f})", style=Style(width=2.0), label="waypoint"),
                item(f"POINT ({gx:.4f} {gy:.4f})", label="goal")]
    if abs(drive.v) < 1e-4 and abs(drive.w) < 1e-4:
        return []
    pose, points = Pose2(), [(0.0, 0.0)]
    steps = 12
    dt = HORIZON_S / steps
    for _ in range(steps):  # the arc (v, w) traces: wheels d = (v -+ w l / 2) dt
        half = drive.w * wheel_base / 2.0
        pose = integrate_arc(pose, (drive.v - half) * dt, (drive.v + half) * dt, wheel_base)
        points.append((pose.x, pose.y))
    if all(math.hypot(x, y) < 1e-3 for x, y in points):
        return []  # turning in place: nothing to draw
    coords = ", ".join(f"{x:.4f} {y:.4f}" for x, y in points)
    return [item(f"LINESTRING ({coords})", style=Style(width=2.0, alpha=0.8), label=drive.state)]


def neighbours_layer(robot_in_beacon: Pose2, neighbours_in_beacon: dict[str, Pose2]) -> list[VizItem]:
    to_robot = robot_in_beacon.inverse()
    out = []
    for rid, pose in sorted(neighbours_in_beacon.items()):
        rel = to_robot.compose(pose)
        out.append(item(f"POINT ({rel.x:.4f} {rel.y:.4f})", style=Style(width=4.0), label=rid))
    return out


def show_state(viz: RobotViz, loc: Localizer, modes: ModeController, neighbours: dict[str, tuple[int, Pose2]],
               wheel_base: float, now_ns: int) -> None:
    """The robot's layers (path, uncertainty, neighbours seen in the last 2 s) and symbols (mode, fix
    rate) at ``now_ns``, shown on ``viz``."""
    here = loc.filter.pose
    others = {rid: pose for rid, (t, pose) in neighbours.items() if t >= now_ns - int(2e9)}
    goal_in_robot = None
    if modes.mode == "waypoint" and modes.goal_in_beacon is not None and here is not None:
        gx, gy = here.inverse().apply(modes.goal_in_beacon)
        goal_in_robot = (float(gx), float(gy))
    viz.show("path", path_layer(modes.last_drive, goal_in_robot, wheel_base))
    if here is not None:
        viz.show("uncertainty", uncertainty_layer(here, loc.filter.P))
        viz.show("neighbours", neighbours_layer(here, others))
    viz.symbol("mode", text=modes.shown())
    viz.symbol("fix-rate", gauge=min(loc.fix_rate(now_ns), 10.0), lo=0.0, hi=10.0)
