"""swarm.core.testing.truth_at: the sim's truth at a pose's time, as the system tests compare it."""

from __future__ import annotations

import pytest

from swarm.core.sim_messages import Truth
from swarm.core.testing import truth_at

SAMPLES = [Truth(t=100, x=0.0, y=0.0, theta=0.0), Truth(t=200, x=1.0, y=2.0, theta=0.5)]


def test_a_sample_at_its_time_between_them_interpolated_and_none_outside() -> None:
    assert truth_at(SAMPLES, 100).as_tuple() == (0.0, 0.0, 0.0)  # type: ignore[union-attr]
    assert truth_at(SAMPLES, 150).as_tuple() == pytest.approx((0.5, 1.0, 0.25))  # type: ignore[union-attr]
    assert truth_at(SAMPLES, 200).as_tuple() == (1.0, 2.0, 0.5)  # type: ignore[union-attr]
    assert truth_at(SAMPLES, 99) is None and truth_at(SAMPLES, 201) is None and truth_at([], 5) is None
