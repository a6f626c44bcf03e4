"""swarm.core.kinematics: differential drive (paper eq. 1-4), exact arcs, speed limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.core.geometry import Pose2, angle_diff
from swarm.core.kinematics import DriveLimits, body_speeds, integrate_arc, wheel_speeds

L = 0.048  # wheel base of the SwarmBang robot


def assert_pose_close(a: Pose2, b: Pose2, tol: float) -> None:
    assert abs(a.x - b.x) < tol, (a, b)
    assert abs(a.y - b.y) < tol, (a, b)
    assert abs(angle_diff(a.theta, b.theta)) < tol, (a, b)


def test_wheel_speeds_known_values() -> None:
    assert wheel_speeds(0.1, 0.0, L) == pytest.approx((0.1, 0.1))
    # turning left (w > 0): the right wheel is faster, by w * l
    vl, vr = wheel_speeds(0.1, 1.0, L)
    assert vr - vl == pytest.approx(1.0 * L)
    assert (vl + vr) / 2 == pytest.approx(0.1)
    assert wheel_speeds(0.0, 2.0, L) == pytest.approx((-L, L))


def test_body_speeds_known_values() -> None:
    assert body_speeds(0.1, 0.1, L) == pytest.approx((0.1, 0.0))
    assert body_speeds(-0.024, 0.024, L) == pytest.approx((0.0, 1.0))


def test_wheel_and_body_speeds_are_inverses() -> None:
    rng = np.random.default_rng(0)
    for v, w, base in zip(rng.uniform(-0.5, 0.5, 200), rng.uniform(-5, 5, 200), rng.uniform(0.02, 0.5, 200)):
        vl, vr = wheel_speeds(float(v), float(w), float(base))
        assert body_speeds(vl, vr, float(base)) == pytest.approx((v, w), abs=1e-12)
        v2, w2 = body_speeds(float(v), float(w), float(base))  # any wheel pair back and forth
        assert wheel_speeds(v2, w2, float(base)) == pytest.approx((v, w), abs=1e-12)


def test_integrate_arc_straight_line() -> None:
    start = Pose2(1.0, 2.0, 0.5)
    end = integrate_arc(start, 0.3, 0.3, L)
    assert_pose_close(end, Pose2(1.0 + 0.3 * math.cos(0.5), 2.0 + 0.3 * math.sin(0.5), 0.5), 1e-12)
    back = integrate_arc(start, -0.3, -0.3, L)
    assert_pose_close(back, Pose2(1.0 - 0.3 * math.cos(0.5), 2.0 - 0.3 * math.sin(0.5), 0.5), 1e-12)


def test_integrate_arc_pure_rotation_in_place() -> None:
    start = Pose2(1.0, 2.0, 0.5)
    d = 0.01
    end = integrate_arc(start, -d, d, L)
    assert_pose_close(end, Pose2(1.0, 2.0, 0.5 + 2 * d / L), 1e-12)
    end_cw = integrate_arc(start, d, -d, L)
    assert_pose_close(end_cw, Pose2(1.0, 2.0, 0.5 - 2 * d / L), 1e-12)


def test_integrate_arc_full_circle_returns_to_start() -> None:
    start = Pose2(0.4, -0.7, 2.0)
    d_left = 0.1
    d_right = d_left + 2 * math.pi * L  # dtheta = 2 pi
    assert_pose_close(integrate_arc(start, d_left, d_right, L), start, 1e-12)


def test_integrate_arc_half_circle() -> None:
    start = Pose2(0.0, 0.0, 0.0)
    radius = 0.2
    dtheta = math.pi
    ds = radius * dtheta
    d_left, d_right = ds - dtheta * L / 2, ds + dtheta * L / 2
    # turning left by pi around the centre (0, radius): ends at (0, 2 radius) facing -x
    assert_pose_close(integrate_arc(start, d_left, d_right, L), Pose2(0.0, 2 * radius, math.pi), 1e-12)


def fine_integration(pose: Pose2, d_left: float, d_right: float, base: float, steps: int = 10000) -> Pose2:
    """Euler steps with the heading taken at each step's midpoint (second order)."""
    x, y, th = pose.x, pose.y, pose.theta
    ds = (d_left + d_right) / 2 / steps
    dth = (d_right - d_left) / base / steps
    for _ in range(steps):
        mid = th + dth / 2
        x += ds * math.cos(mid)
        y += ds * math.sin(mid)
        th += dth
    return Pose2(x, y, th)


@pytest.mark.parametrize("seed", range(4))
def test_integrate_arc_agrees_with_fine_integration(seed: int) -> None:
    rng = np.random.default_rng(seed)
    start = Pose2(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), float(rng.uniform(-math.pi, math.pi)))
    d_left, d_right = (float(d) for d in rng.uniform(-0.2, 0.2, 2))
    exact = integrate_arc(start, d_left, d_right, L)
    assert_pose_close(exact, fine_integration(start, d_left, d_right, L), 1e-6)


@pytest.mark.parametrize("diff", [0.0, 1e-12, 4e-11, 5e-11, 1e-9, 1e-6])
def test_integrate_arc_near_straight_stays_accurate(diff: float) -> None:
    # both sides of the straight-line branch's threshold (dtheta 1e-9 rad), where radius = ds / dtheta is huge
    start = Pose2(0.0, 0.0, 0.3)
    exact = integrate_arc(start, 0.2, 0.2 + diff, L)
    assert_pose_close(exact, fine_integration(start, 0.2, 0.2 + diff, L, steps=100), 1e-7)


def test_clamp_within_limits_unchanged() -> None:
    lim = DriveLimits()
    assert lim.clamp(0.05, 0.5) == (0.05, 0.5)
    assert lim.clamp(-0.12, -lim.w_max) == (-0.12, -lim.w_max)


@pytest.mark.parametrize("seed", range(3))
def test_clamp_keeps_ratio_and_respects_limits(seed: int) -> None:
    lim = DriveLimits(wheel_base=L, v_max=0.12, w_max=math.radians(86.0))
    rng = np.random.default_rng(seed)
    for v, w in zip(rng.uniform(-1.0, 1.0, 200), rng.uniform(-10.0, 10.0, 200)):
        cv, cw = lim.clamp(float(v), float(w))
        assert abs(cv) <= lim.v_max + 1e-12
        assert abs(cw) <= lim.w_max + 1e-12
        assert cv * v >= 0 and cw * w >= 0  # signs kept
        assert cv * w == pytest.approx(cw * v, abs=1e-12)  # same turning radius v / w
        # the binding limit is reached: no more scaling than needed
        assert abs(cv) == pytest.approx(lim.v_max) or abs(cw) == pytest.approx(lim.w_max) or (cv, cw) == (v, w)


def test_clamp_known_values() -> None:
    lim = DriveLimits(v_max=0.1, w_max=1.0)
    assert lim.clamp(0.2, 0.4) == pytest.approx((0.1, 0.2))  # v binds
    assert lim.clamp(0.05, -2.0) == pytest.approx((0.025, -1.0))  # w binds
    assert lim.clamp(0.4, 2.0) == pytest.approx((0.1, 0.5))  # v binds harder than w
    assert lim.clamp(0.0, 5.0) == pytest.approx((0.0, 1.0))
