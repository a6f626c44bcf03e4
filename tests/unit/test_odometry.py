"""robot.odometry: encoder readings to a pose, with glitch rejection and timed look-ups."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot.hardware import EncoderReading
from robot.odometry import Odometry
from swarm.core.geometry import Pose2, angle_diff
from swarm.core.kinematics import integrate_arc

L = 0.048
S = 1_000_000_000  # ns per second
T0 = 1_700_000_000 * S


def reading(t_s: float, left: float, right: float) -> EncoderReading:
    return EncoderReading(t_ns=T0 + round(t_s * S), left=left, right=right)


def assert_pose_close(a: Pose2, b: Pose2, tol: float = 1e-12) -> None:
    assert abs(a.x - b.x) < tol and abs(a.y - b.y) < tol and abs(angle_diff(a.theta, b.theta)) < tol, (a, b)


def test_first_reading_is_the_origin_whatever_the_counts() -> None:
    odo = Odometry(wheel_base=L)
    assert odo.latest is None
    assert odo.pose_at(T0) is None
    assert odo.update(reading(0.0, 12.5, -3.25))  # counts since power-up, not zero
    assert odo.pose == Pose2()
    assert odo.latest is not None and odo.latest.t_ns == T0
    assert (odo.v, odo.w) == (0.0, 0.0)


def test_straight_and_speeds() -> None:
    odo = Odometry(wheel_base=L)
    odo.update(reading(0.0, 1.0, 1.0))
    assert odo.update(reading(1.0, 1.1, 1.1))
    assert_pose_close(odo.pose, Pose2(0.1, 0.0, 0.0))
    assert (odo.v, odo.w) == pytest.approx((0.1, 0.0))


def test_rotation_in_place_and_speeds() -> None:
    odo = Odometry(wheel_base=L)
    odo.update(reading(0.0, 0.0, 0.0))
    odo.update(reading(0.5, -0.012, 0.012))
    assert_pose_close(odo.pose, Pose2(0.0, 0.0, 0.024 / L))
    assert odo.v == pytest.approx(0.0)
    assert odo.w == pytest.approx(0.024 / L / 0.5)


def test_sequence_matches_integrate_arc() -> None:
    rng = np.random.default_rng(0)
    odo = Odometry(wheel_base=L, max_wheel_speed=1.0)
    left = right = 0.0
    odo.update(reading(0.0, left, right))
    expected = Pose2()
    for k in range(1, 200):
        dl, dr = (float(d) for d in rng.uniform(-0.01, 0.01, 2))  # <= 0.1 m/s at 0.1 s
        left, right = left + dl, right + dr
        assert odo.update(reading(0.1 * k, left, right))
        expected = integrate_arc(expected, dl, dr, L)
    assert_pose_close(odo.pose, expected, 1e-9)
    assert odo.rejected == 0


def test_reading_not_newer_is_ignored() -> None:
    odo = Odometry(wheel_base=L)
    odo.update(reading(1.0, 0.0, 0.0))
    odo.update(reading(2.0, 0.1, 0.1))
    before = odo.pose
    assert not odo.update(reading(2.0, 0.5, 0.5))  # same time
    assert not odo.update(reading(1.5, 0.3, 0.3))  # older
    assert odo.pose == before
    assert odo.rejected == 0
    # the reference is unchanged: the next reading integrates from the 2.0 s one
    assert odo.update(reading(3.0, 0.2, 0.2))
    assert_pose_close(odo.pose, Pose2(0.2, 0.0, 0.0))


def test_implausible_jump_rejected_and_resynchronised() -> None:
    odo = Odometry(wheel_base=L, max_wheel_speed=1.0)
    odo.update(reading(0.0, 0.0, 0.0))
    odo.update(reading(0.1, 0.01, 0.01))
    assert not odo.update(reading(0.2, 5.0, 5.0))  # 50 m/s: a glitch
    assert odo.rejected == 1
    assert_pose_close(odo.pose, Pose2(0.01, 0.0, 0.0))
    # the glitch costs one interval: the next reading integrates from the glitched one
    assert odo.update(reading(0.3, 5.01, 5.01))
    assert_pose_close(odo.pose, Pose2(0.02, 0.0, 0.0))
    assert odo.rejected == 1


def test_pose_at_interpolates_in_history() -> None:
    odo = Odometry(wheel_base=L)
    odo.update(reading(0.0, 0.0, 0.0))
    odo.update(reading(1.0, 0.1, 0.1))
    odo.update(reading(2.0, 0.2, 0.2))
    p = odo.pose_at(T0 + S // 2)
    assert p is not None
    assert_pose_close(p, Pose2(0.05, 0.0, 0.0))
    p = odo.pose_at(T0 + 3 * S // 2)
    assert p is not None
    assert_pose_close(p, Pose2(0.15, 0.0, 0.0))
    assert odo.pose_at(T0 - 1) is None  # before the history
    assert odo.pose_at(T0 + 10 * S) is None  # far past the last reading: unknown
    ahead = odo.pose_at(T0 + 2 * S + S // 10)  # 0.1 s past it: extrapolated along the last (v, w)
    assert ahead is not None
    assert_pose_close(ahead, Pose2(0.2 + 0.1 * 0.1, 0.0, 0.0))
    exact = odo.pose_at(T0 + S)
    assert exact is not None
    assert_pose_close(exact, Pose2(0.1, 0.0, 0.0))


def test_pose_at_extrapolates_a_turn() -> None:
    odo = Odometry(wheel_base=L)
    odo.update(reading(0.0, 0.0, 0.0))
    odo.update(reading(0.1, -0.0024, 0.0024))  # turning in place at 1 rad/s
    ahead = odo.pose_at(T0 + S // 10 + S // 20)  # 50 ms later
    assert ahead is not None
    assert ahead.theta == pytest.approx(0.1 + 0.05, abs=1e-9) and abs(ahead.x) < 1e-12


def test_pose_at_interpolates_heading_across_the_wrap() -> None:
    odo = Odometry(wheel_base=L, max_wheel_speed=10.0)
    odo.update(reading(0.0, 0.0, 0.0))
    half_turn = math.pi * L / 2  # each wheel, opposite ways: dtheta = pi - small
    odo.update(reading(1.0, -0.99 * half_turn, 0.99 * half_turn))
    odo.update(reading(2.0, -1.01 * half_turn, 1.01 * half_turn))
    assert odo.pose.theta < 0  # wrapped past pi
    mid = odo.pose_at(T0 + 3 * S // 2)
    assert mid is not None
    assert abs(angle_diff(mid.theta, math.pi)) < 1e-9


def test_history_is_bounded() -> None:
    odo = Odometry(wheel_base=L, history=5)
    for k in range(10):
        odo.update(reading(0.1 * k, 0.001 * k, 0.001 * k))
    assert odo.pose_at(T0) is None  # dropped from the history
    assert odo.pose_at(T0 + round(0.5 * S)) is not None
