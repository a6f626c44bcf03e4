"""observer.heading: heading from the instant velocity vector, held through a turn in place by odometry,
realigned when motion is visible again; None until known."""

from __future__ import annotations

import math

import pytest

from observer.heading import HeadingEstimator
from swarm.core.geometry import angle_diff

DT = 1 / 30


def drive(est: HeadingEstimator, t0: float, seconds: float, heading: float, speed: float,
          odom: tuple[float, float] | None = None, w: float = 0.0) -> tuple[float, float | None]:
    """Feed ``seconds`` of motion; odom = (odometry heading at t0, offset to add per second via w)."""
    t = t0
    theta: float | None = None
    while t < t0 + seconds - 1e-9:
        world = heading + w * (t - t0)
        if odom is not None:
            est.feed_odometry(t, odom[0] + w * (t - t0), w, speed)
        theta = est.update(t, speed * math.cos(world), speed * math.sin(world))
        t += DT
    return t, theta


def test_unknown_until_it_moves_then_the_direction_of_motion() -> None:
    est = HeadingEstimator()
    assert est.update(0.0, 0.0, 0.0) is None
    assert est.update(0.1, 0.01, 0.0) is None  # too slow to say anything
    _, theta = drive(est, 0.2, 1.0, math.radians(135), 0.15)
    assert theta is not None and abs(angle_diff(theta, math.radians(135))) < 1e-6
    assert est.update(1.5, 0.0, 0.0) == pytest.approx(theta)  # held while it stands still


def test_a_turn_in_place_is_followed_through_odometry() -> None:
    est = HeadingEstimator()
    offset = 1.2  # odometry frame is rotated from G
    h0 = math.radians(30)
    t, theta = drive(est, 0.0, 1.0, h0, 0.15, odom=(h0 - offset, 0.0))
    assert theta == pytest.approx(h0, abs=1e-6)
    # stop and turn in place by +90 degrees over 1.5 s: the camera sees no motion
    w = math.radians(90) / 1.5
    t, theta = drive(est, t, 1.5, h0, 0.0, odom=(h0 - offset, 0.0), w=w)
    assert theta is not None and abs(angle_diff(theta, h0 + w * (1.5 - DT))) < math.radians(1)
    # drive off in the new direction: still right
    h1 = h0 + math.radians(90)
    t, theta = drive(est, t, 1.0, h1, 0.15, odom=(h1 - offset, 0.0))
    assert theta is not None and abs(angle_diff(theta, h1)) < math.radians(1)


def test_odometry_drift_is_corrected_when_motion_is_visible() -> None:
    est = HeadingEstimator()
    t, _ = drive(est, 0.0, 1.0, 0.5, 0.15, odom=(0.0, 0.0))
    # the odometry heading drifted by 15 degrees while the true heading stayed 0.5
    drifted = math.radians(15)
    t, theta = drive(est, t, 0.1, 0.5, 0.0, odom=(drifted, 0.0))
    assert theta is not None and abs(angle_diff(theta, 0.5 + drifted)) < math.radians(1)
    _, theta = drive(est, t, 1.5, 0.5, 0.15, odom=(drifted, 0.0))
    assert theta is not None and abs(angle_diff(theta, 0.5)) < math.radians(1)


def test_reversing_does_not_flip_the_heading() -> None:
    est = HeadingEstimator()
    est.feed_odometry(0.0, 0.0, 0.0, -0.15)
    theta = est.update(0.0, -0.15, 0.0)  # moving towards -x, backwards: it faces +x
    assert theta == pytest.approx(0.0, abs=1e-9)


def test_bad_odometry_is_refused() -> None:
    with pytest.raises(ValueError, match="finite"):
        HeadingEstimator().feed_odometry(0.0, math.nan, 0.0)
