"""swarm.core.geometry: SE(2) poses, the conventions.md frame chain, rigid fits, interpolation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from swarm.core.geometry import Pose2, angle_diff, fit_rigid_2d, interpolate_pose, wrap_angle

PI = math.pi


def random_poses(seed: int, n: int, extent: float = 3.0) -> list[Pose2]:
    rng = np.random.default_rng(seed)
    return [
        Pose2(float(x), float(y), float(t))
        for x, y, t in zip(
            rng.uniform(-extent, extent, n), rng.uniform(-extent, extent, n), rng.uniform(-PI, PI, n)
        )
    ]


def assert_pose_close(a: Pose2, b: Pose2, tol: float = 1e-9) -> None:
    assert abs(a.x - b.x) < tol, (a, b)
    assert abs(a.y - b.y) < tol, (a, b)
    assert abs(angle_diff(a.theta, b.theta)) < tol, (a, b)


def test_wrap_angle_exact_bounds() -> None:
    assert wrap_angle(PI) == PI
    assert wrap_angle(-PI) == PI
    assert wrap_angle(0.0) == 0.0
    assert wrap_angle(-PI + 1e-9) == pytest.approx(-PI + 1e-9, abs=1e-15)
    assert wrap_angle(PI - 1e-9) == pytest.approx(PI - 1e-9, abs=1e-15)
    assert wrap_angle(2 * PI) == pytest.approx(0.0, abs=1e-15)
    assert wrap_angle(3 * PI / 2) == pytest.approx(-PI / 2)
    assert wrap_angle(-3 * PI / 2) == pytest.approx(PI / 2)


def test_wrap_angle_range_on_random_angles() -> None:
    rng = np.random.default_rng(1)
    for a in rng.uniform(-100.0, 100.0, 2000):
        w = wrap_angle(float(a))
        assert -PI < w <= PI
        turns = (a - w) / (2 * PI)
        assert abs(turns - round(turns)) < 1e-9


def test_angle_diff_signed_short_way() -> None:
    assert angle_diff(3.0, -3.0) == pytest.approx(6.0 - 2 * PI)
    assert angle_diff(-3.0, 3.0) == pytest.approx(2 * PI - 6.0)
    assert angle_diff(0.1, -0.1) == pytest.approx(0.2)


def test_pose_wraps_theta_and_rejects_non_finite() -> None:
    assert Pose2(0.0, 0.0, -PI).theta == PI
    assert Pose2(0.0, 0.0, 7.0).theta == pytest.approx(7.0 - 2 * PI)
    for bad in (math.nan, math.inf, -math.inf):
        with pytest.raises(ValueError, match="finite"):
            Pose2(bad, 0.0, 0.0)
        with pytest.raises(ValueError, match="finite"):
            Pose2(0.0, bad, 0.0)
        with pytest.raises(ValueError, match="finite"):
            Pose2(0.0, 0.0, bad)


@pytest.mark.parametrize("seed", range(3))
def test_compose_with_inverse_is_identity(seed: int) -> None:
    for p in random_poses(seed, 50):
        assert_pose_close(p.compose(p.inverse()), Pose2())
        assert_pose_close(p.inverse().compose(p), Pose2())
        assert_pose_close(p.inverse().inverse(), p)


def test_compose_is_associative_and_matches_matrices() -> None:
    poses = random_poses(7, 90)
    for a, b, c in zip(poses[0::3], poses[1::3], poses[2::3]):
        assert_pose_close(a.compose(b).compose(c), a.compose(b.compose(c)))
        np.testing.assert_allclose(a.compose(b).as_matrix(), a.as_matrix() @ b.as_matrix(), atol=1e-12)
        np.testing.assert_allclose(a.inverse().as_matrix(), np.linalg.inv(a.as_matrix()), atol=1e-12)


def test_compose_is_not_commutative() -> None:
    a, b = Pose2(1.0, 0.0, PI / 2), Pose2(1.0, 0.0, 0.0)
    assert_pose_close(a.compose(b), Pose2(1.0, 1.0, PI / 2))
    assert_pose_close(b.compose(a), Pose2(2.0, 0.0, PI / 2))


def test_apply_matches_matrix() -> None:
    rng = np.random.default_rng(3)
    for p in random_poses(4, 20):
        pts = rng.uniform(-2, 2, (15, 2))
        homog = np.column_stack((pts, np.ones(len(pts))))
        expected = (homog @ p.as_matrix().T)[:, :2]
        np.testing.assert_allclose(p.apply(pts), expected, atol=1e-12)
        np.testing.assert_allclose(p.apply(pts[0]), expected[0], atol=1e-12)
        assert p.apply(pts[0]).shape == (2,)


def test_apply_rejects_wrong_shape() -> None:
    with pytest.raises(ValueError, match="shape"):
        Pose2().apply(np.zeros((4, 3)))


def test_apply_known_values() -> None:
    # a frame A at (1, 2) rotated +90 deg in B: A's x axis is B's y axis
    a_in_b = Pose2(1.0, 2.0, PI / 2)
    np.testing.assert_allclose(a_in_b.apply([1.0, 0.0]), [1.0, 3.0], atol=1e-12)
    np.testing.assert_allclose(a_in_b.apply([0.0, 1.0]), [0.0, 2.0], atol=1e-12)


def test_global_pose_formula_of_conventions() -> None:
    """X = X_b + cos(Phi_b) x - sin(Phi_b) y, Y = Y_b + sin(Phi_b) x + cos(Phi_b) y, Theta = wrap(Phi_b + theta)."""
    poses = random_poses(11, 100)
    for beacon_in_global, robot_in_beacon in zip(poses[0::2], poses[1::2]):
        xb, yb, phi = beacon_in_global.as_tuple()
        x, y, th = robot_in_beacon.as_tuple()
        expected = (
            xb + math.cos(phi) * x - math.sin(phi) * y,
            yb + math.sin(phi) * x + math.cos(phi) * y,
            wrap_angle(phi + th),
        )
        got = beacon_in_global.compose(robot_in_beacon)
        assert got.x == pytest.approx(expected[0], abs=1e-12)
        assert got.y == pytest.approx(expected[1], abs=1e-12)
        assert abs(angle_diff(got.theta, expected[2])) < 1e-12
        assert -PI < got.theta <= PI


@pytest.mark.parametrize("seed", range(4))
def test_fit_rigid_2d_recovers_transform_from_noisy_points(seed: int) -> None:
    rng = np.random.default_rng(seed)
    truth = Pose2(float(rng.uniform(-2, 2)), float(rng.uniform(-2, 2)), float(rng.uniform(-PI, PI)))
    pa = rng.uniform(-1.0, 1.0, (40, 2))
    sigma = 1e-3
    pb = truth.apply(pa) + rng.normal(0.0, sigma, pa.shape)
    pose, rms = fit_rigid_2d(pa, pb)
    assert_pose_close(pose, truth, tol=2e-3)
    assert abs(angle_diff(pose.theta, truth.theta)) < 3e-3
    assert 0.5 * sigma < rms < 2.5 * sigma


def test_fit_rigid_2d_exact_and_two_points() -> None:
    truth = Pose2(0.3, -1.2, 2.9)
    pa = np.array([[0.0, 0.0], [1.0, 0.5], [-0.3, 0.8]])
    pose, rms = fit_rigid_2d(pa, truth.apply(pa))
    assert_pose_close(pose, truth, tol=1e-12)
    assert rms < 1e-12
    pose2, rms2 = fit_rigid_2d(pa[:2], truth.apply(pa[:2]))
    assert_pose_close(pose2, truth, tol=1e-12)
    assert rms2 < 1e-12


def test_fit_rigid_2d_residual_of_a_mismatch() -> None:
    pa = np.array([[0.0, 0.0], [1.0, 0.0]])
    pb = np.array([[0.0, 0.0], [2.0, 0.0]])  # stretched: no rigid transform fits
    _, rms = fit_rigid_2d(pa, pb)
    assert rms == pytest.approx(0.5)


@pytest.mark.parametrize(
    ("a", "b"),
    [(np.zeros((1, 2)), np.zeros((1, 2))), (np.zeros((3, 2)), np.zeros((4, 2))), (np.zeros((3, 3)), np.zeros((3, 3)))],
)
def test_fit_rigid_2d_rejects_bad_shapes(a: np.ndarray, b: np.ndarray) -> None:
    with pytest.raises(ValueError, match="N, 2"):
        fit_rigid_2d(a, b)


def test_interpolate_pose_short_way_around_the_wrap() -> None:
    p0, p1 = Pose2(0.0, 0.0, 3.0), Pose2(1.0, -2.0, -3.0)
    mid = interpolate_pose(p0, 10.0, p1, 20.0, 15.0)
    assert abs(angle_diff(mid.theta, PI)) < 1e-12  # through pi, not through 0
    assert (mid.x, mid.y) == pytest.approx((0.5, -1.0))
    quarter = interpolate_pose(p0, 10.0, p1, 20.0, 12.5)
    assert quarter.theta == pytest.approx(3.0 + 0.25 * (2 * PI - 6.0))
    back = interpolate_pose(p1, 0.0, p0, 1.0, 0.25)
    assert back.theta == pytest.approx(-3.0 - 0.25 * (2 * PI - 6.0))
    assert_pose_close(interpolate_pose(p0, 10.0, p1, 20.0, 10.0), p0)
    assert_pose_close(interpolate_pose(p0, 10.0, p1, 20.0, 20.0), p1)


def test_interpolate_pose_equal_times_returns_first() -> None:
    p0, p1 = Pose2(1.0, 1.0, 0.0), Pose2(2.0, 2.0, 1.0)
    assert interpolate_pose(p0, 5.0, p1, 5.0, 5.0) == p0
