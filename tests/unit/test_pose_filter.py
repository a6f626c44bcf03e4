"""The pose filter: odometry prediction, fix updates, gating, restarts."""

from __future__ import annotations

import math

import numpy as np

from robot.pose_filter import FilterParams, PoseFilter, fix_covariance
from swarm.core.geometry import Pose2

R_GOOD = np.diag([1e-6, 1e-6, 1e-5])


def test_first_fix_initialises_the_state() -> None:
    f = PoseFilter()
    assert f.pose is None
    f.predict(Pose2(0.1, 0.0, 0.0))  # no state yet: nothing to predict
    assert f.update(Pose2(0.3, -0.2, 1.0), R_GOOD)
    assert f.pose == Pose2(0.3, -0.2, 1.0)
    assert np.allclose(f.P, R_GOOD)


def test_prediction_composes_exactly_and_grows_uncertainty() -> None:
    f = PoseFilter()
    f.update(Pose2(0.0, 0.0, math.pi / 2), R_GOOD)
    before = np.trace(f.P)
    f.predict(Pose2(0.1, 0.0, 0.2))  # 10 cm forward in the robot frame, facing +y of B
    pose = f.pose
    assert pose is not None
    assert math.isclose(pose.x, 0.0, abs_tol=1e-12) and math.isclose(pose.y, 0.1)
    assert math.isclose(pose.theta, math.pi / 2 + 0.2)
    assert np.trace(f.P) > before
    assert np.allclose(f.P, f.P.T)


def test_fixes_pull_the_state_and_shrink_covariance() -> None:
    rng = np.random.default_rng(3)
    f = PoseFilter()
    truth = Pose2(0.5, 0.2, -0.7)
    f.update(Pose2(0.52, 0.18, -0.68), np.diag([1e-3, 1e-3, 1e-3]))
    for _ in range(50):
        dx, dy, dt = rng.normal(0, 0.002), rng.normal(0, 0.002), rng.normal(0, 0.004)
        noisy = Pose2(truth.x + dx, truth.y + dy, truth.theta + dt)
        assert f.update(noisy, np.diag([4e-6, 4e-6, 1.6e-5]))
    pose = f.pose
    assert pose is not None
    assert math.hypot(pose.x - truth.x, pose.y - truth.y) < 0.001
    assert abs(pose.theta - truth.theta) < 0.002
    assert f.P[0, 0] < 4e-6 and np.all(np.linalg.eigvalsh(f.P) > 0)


def test_outlier_refused_then_restart_after_consistent_fixes() -> None:
    f = PoseFilter(FilterParams(max_refused=3))
    f.update(Pose2(0.0, 0.0, 0.0), R_GOOD)
    jumped = Pose2(0.5, 0.0, 0.0)  # 50 cm off: a wrong fix, or a kidnapped robot
    assert not f.update(jumped, R_GOOD)
    assert not f.update(jumped, R_GOOD)
    assert f.pose == Pose2(0.0, 0.0, 0.0) and f.refused == 2
    assert f.update(jumped, R_GOOD)  # the third consistent one wins: restart from it
    assert f.pose == jumped and f.refused_in_a_row == 0


def test_update_handles_the_angle_wrap() -> None:
    f = PoseFilter()
    f.update(Pose2(0.0, 0.0, math.pi - 0.01), np.diag([1e-6, 1e-6, 1e-4]))
    assert f.update(Pose2(0.0, 0.0, -math.pi + 0.01), np.diag([1e-6, 1e-6, 1e-4]))
    pose = f.pose
    assert pose is not None and abs(abs(pose.theta) - math.pi) < 0.011  # near pi, not near 0


def test_fix_covariance_grows_as_quality_drops() -> None:
    good, poor = fix_covariance(1.0, 0.005, 0.45), fix_covariance(0.2, 0.005, 0.45)
    assert math.isclose(math.sqrt(good[0, 0]), 0.3 * 0.005)
    assert poor[0, 0] > good[0, 0] * 20 and poor[2, 2] > good[2, 2]
