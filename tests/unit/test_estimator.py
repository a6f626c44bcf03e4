"""robot.estimator: the pose belief between fixes, last fix composed with odometry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.estimator import Fix, PoseEstimator
from swarm.geometry import Pose2, angle_diff

S = 1_000_000_000


def assert_pose_close(a: Pose2 | None, b: Pose2, tol: float = 1e-12) -> None:
    assert a is not None
    assert abs(a.x - b.x) < tol and abs(a.y - b.y) < tol and abs(angle_diff(a.theta, b.theta)) < tol, (a, b)


def random_pose(rng: np.random.Generator, extent: float) -> Pose2:
    x, y = (float(c) for c in rng.uniform(-extent, extent, 2))
    return Pose2(x, y, float(rng.uniform(-math.pi, math.pi)))


def test_no_fix_no_estimate() -> None:
    est = PoseEstimator()
    assert est.estimate(Pose2(1.0, 2.0, 3.0)) is None
    assert est.fix_age(10 * S) is None


def test_estimate_at_fix_is_the_fix() -> None:
    est = PoseEstimator()
    fix = Fix(t_ns=5 * S, robot_in_beacon=Pose2(0.3, -0.2, 1.0), quality=0.9, odom_at_fix=Pose2(4.0, 1.0, -2.0))
    est.add_fix(fix)
    assert_pose_close(est.estimate(Pose2(4.0, 1.0, -2.0)), fix.robot_in_beacon)


def test_motion_since_fix_is_applied_in_the_robot_frame() -> None:
    est = PoseEstimator()
    odom_at_fix = Pose2(1.0, 2.0, 0.7)  # odometry frame unrelated to B
    est.add_fix(Fix(t_ns=S, robot_in_beacon=Pose2(0.0, 0.0, math.pi / 2), quality=1.0, odom_at_fix=odom_at_fix))
    # the robot drove 0.1 m forward: facing +y in B, it is now at (0, 0.1)
    now = odom_at_fix.compose(Pose2(0.1, 0.0, 0.0))
    assert_pose_close(est.estimate(now), Pose2(0.0, 0.1, math.pi / 2))


def test_random_motion_composes() -> None:
    rng = np.random.default_rng(0)
    for _ in range(50):
        fix_pose = random_pose(rng, 1.0)
        odom_at_fix = random_pose(rng, 5.0)
        moved = random_pose(rng, 0.5)
        est = PoseEstimator()
        est.add_fix(Fix(t_ns=S, robot_in_beacon=fix_pose, quality=1.0, odom_at_fix=odom_at_fix))
        assert_pose_close(est.estimate(odom_at_fix.compose(moved)), fix_pose.compose(moved), 1e-9)


def test_older_fix_does_not_replace_newer() -> None:
    est = PoseEstimator()
    new = Fix(t_ns=10 * S, robot_in_beacon=Pose2(1.0, 0.0, 0.0), quality=1.0, odom_at_fix=Pose2())
    old = Fix(t_ns=9 * S, robot_in_beacon=Pose2(5.0, 0.0, 0.0), quality=1.0, odom_at_fix=Pose2())
    est.add_fix(new)
    est.add_fix(old)
    assert est.last_fix is new
    same_time = Fix(t_ns=10 * S, robot_in_beacon=Pose2(2.0, 0.0, 0.0), quality=1.0, odom_at_fix=Pose2())
    est.add_fix(same_time)
    assert est.last_fix is same_time
    assert_pose_close(est.estimate(Pose2()), Pose2(2.0, 0.0, 0.0))


def test_fix_age_in_seconds() -> None:
    est = PoseEstimator()
    est.add_fix(Fix(t_ns=10 * S, robot_in_beacon=Pose2(), quality=1.0, odom_at_fix=Pose2()))
    assert est.fix_age(12 * S + S // 4) == pytest.approx(2.25)
