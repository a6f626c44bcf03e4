"""robot.sites.tour_record: the legs a touring robot records between the sites of its stops."""

from __future__ import annotations

import math

import pytest

from robot.sites.tour_record import Leg, TourRecorder
from swarm.core.geometry import Pose2


def test_two_sites_at_consecutive_stops_make_a_go_towards_leg_from_the_heading_at_the_first() -> None:
    rec = TourRecorder()
    assert rec.at_stop("s1", Pose2(0.0, 0.0, math.pi / 2)) is None  # the first stop: nothing to join yet
    leg = rec.at_stop("s2", Pose2(-1.0, 1.0, 0.0))
    assert leg is not None and (leg.src, leg.dst) == ("s1", "s2")
    assert leg.distance_m == pytest.approx(math.sqrt(2)) and leg.heading_deg == pytest.approx(45.0)
    assert leg.params == {"heading_deg": 45.0, "distance_m": 1.414}
    back = rec.at_stop("s1", Pose2(0.0, 0.0, 0.0))
    assert back == Leg("s2", "s1", pytest.approx(-45.0), pytest.approx(math.sqrt(2)))  # type: ignore[arg-type]


def test_an_unknown_place_breaks_the_chain_and_standing_still_is_no_leg() -> None:
    rec = TourRecorder()
    rec.at_stop("s1", Pose2(0.0, 0.0, 0.0))
    assert rec.at_stop(None, Pose2(1.0, 0.0, 0.0)) is None
    assert rec.at_stop("s2", Pose2(2.0, 0.0, 0.0)) is None  # never s1 -> s2 across the unknown place
    assert rec.at_stop("s2", Pose2(2.0, 0.0, 0.0)) is None  # the same site again
    assert rec.at_stop("s3", Pose2(2.01, 0.0, 0.0)) is None  # closer than min_distance_m: the same place
