"""navigator.beacon_shape: the schedule of a change of size, and the adaptive policy's hysteresis."""

from __future__ import annotations

import pytest

from navigator.beacon_shape import AdaptiveParams, adaptive_brightness, adaptive_scale, scaled, schedule
from swarm.core.beacon import BeaconGeometry
from swarm.core.errors import ConfigError


def test_a_change_leaves_a_dark_gap_of_the_projectors_latency() -> None:
    s = schedule(1_000_000_000, notice=0.5, latency=0.1)
    assert (s.until, s.since) == (1_500_000_000, 1_600_000_000)


def test_a_scaled_beacon_keeps_its_shape_and_a_bad_scale_is_no_beacon() -> None:
    small = scaled(BeaconGeometry(0.45, 0.30, 0.04), 0.5)
    assert (small.a, small.b, small.r) == pytest.approx((0.225, 0.15, 0.02))
    with pytest.raises(ConfigError):
        scaled(BeaconGeometry(), 0.0)


def test_the_policy_shrinks_for_a_far_robot_and_grows_back_once_all_are_near() -> None:
    p = AdaptiveParams(far=0.9, near=0.6, scale=0.67)
    assert adaptive_scale([0.3, 0.95], 1.0, p) == 0.67
    assert adaptive_scale([0.3, 0.8], 0.67, p) is None  # between near and far: keep (no flapping)
    assert adaptive_scale([0.3, 0.5], 0.67, p) == 1.0
    assert adaptive_scale([0.3, 0.5], 1.0, p) is None
    assert adaptive_scale([], 1.0, p) is None
    assert adaptive_scale([5.0], 1.0, AdaptiveParams()) is None  # off by default


def test_the_brightness_is_raised_while_fewer_than_half_the_robots_fix_often_enough() -> None:
    assert adaptive_brightness([0.0, None, 9.0], 0.25, 5.0, 0.25) == 0.5  # one of three fixes at 5/s
    assert adaptive_brightness([6.0, None, 9.0], 0.25, 5.0, 0.25) is None  # two of three do
    assert adaptive_brightness([None, None], 0.9, 5.0, 0.25) == 1.0  # never above full output
    assert adaptive_brightness([None], 1.0, 5.0, 0.25) is None  # full already
    assert adaptive_brightness([], 0.25, 5.0, 0.25) is None  # no robot: nothing to judge by
    assert adaptive_brightness([None], 0.25, 0.0, 0.25) is None  # off
