"""observer.blink: switch times from colour shares, runs matched to codes (agree, slip, conflict), rates
and colour offsets, and the choice of one sure code."""

from __future__ import annotations

import numpy as np
import pytest

from observer.blink import BlinkParams, ShareScale, best_code, match_runs, switch_time
from swarm.core.errors import ConfigError

P = BlinkParams()
BLUE = np.array([2, 3, 2, 4, 4])
GREEN = np.array([2, 3, 4, 2, 4])  # codes (2,2) (3,3) (2,4) (4,2) (4,4)


@pytest.mark.parametrize("exposure", [1.0, 0.5, 0.25])
def test_switch_time_from_the_shares_of_the_two_frames_around_it(exposure: float) -> None:
    def old_share(c: float, switch: float) -> float:  # the old colour's share of the exposure centred on slot c
        lo, hi = c - exposure / 2, c + exposure / 2
        return float(np.clip((switch - lo) / (hi - lo), 0.0, 1.0))

    errors = []
    for true in np.linspace(10.0, 11.0, 41):  # a switch anywhere between the centres of frames 10 and 11
        errors.append(float(switch_time(10, old_share(10.0, true), old_share(11.0, true))) - true)
    assert max(abs(e) for e in errors) <= 0.5 * (1 - exposure) + 1e-9  # exact with a whole-frame exposure


def test_runs_agree_with_their_code_at_the_leds_own_rate() -> None:
    rate = 1.015  # the LED runs 1.5 % fast: its runs read 1.5 % short
    sides = np.array([1, -1, 1, -1, 1, -1])
    durs = np.array([3, 3, 3, 3, 3, 3]) / rate + np.array([0.1, -0.1, 0.05, 0.0, -0.08, 0.1])
    m = match_runs(sides, durs, BLUE, GREEN, P)
    assert m.cost.tolist()[1] == 0 and m.rate[1] == pytest.approx(rate, abs=0.01)
    assert best_code(m, np.ones(5, dtype=bool), max_cost=0) == 1
    assert m.slips[0] == 6 and m.slips[4] == 6  # (2,2) and (4,4): every run a frame off: six slips dearer


def test_a_dropped_frame_slips_one_run_and_a_foreign_rhythm_fits_nothing() -> None:
    sides = np.array([1, -1, 1, -1, 1, -1])
    dropped = np.array([4.0, 2.0, 3.0, 2.0, 4.0, 2.0])  # (4,2) with a frame lost in its second blue run
    m = match_runs(sides, dropped, BLUE, GREEN, P)
    assert m.cost[3] == 1 and m.slips[3] == 1
    assert best_code(m, np.ones(5, dtype=bool), max_cost=1) == 3
    assert best_code(m, np.ones(5, dtype=bool), max_cost=0) is None
    fast = np.full(6, 3.0) / 1.07  # (3,3) seven per cent fast: beyond any LED clock
    f = match_runs(sides, fast, BLUE, GREEN, P)
    assert f.cost.min() >= 3 and best_code(f, np.ones(5, dtype=bool), max_cost=1) is None


def test_a_light_whose_blue_reads_short_still_fits_within_the_offset_bound() -> None:
    sides = np.array([1, -1, 1, -1])
    durs = np.array([3.75, 2.25, 3.75, 2.25])  # (4,2) read with a share scale a little off
    m = match_runs(sides, durs, BLUE, GREEN, P)
    assert m.cost[3] == 0 and m.offset[3] == pytest.approx(0.25)
    far = match_runs(sides, np.array([3.2, 2.8, 3.2, 2.8]), BLUE, GREEN, P)  # 0.8 off: that is another rhythm
    assert far.cost[3] > 0


def test_best_code_needs_a_margin_and_an_allowed_code() -> None:
    sides = np.array([1, -1, 1, -1])
    m = match_runs(sides, np.array([2.0, 2.0, 2.0, 2.0]), BLUE, GREEN, P)
    allowed = np.ones(5, dtype=bool)
    assert best_code(m, allowed, max_cost=0) == 0
    allowed[0] = False  # held by another track: never taken, and no other code instead
    assert best_code(m, allowed, max_cost=0) is None
    near = match_runs(sides[:2], np.array([2.0, 2.0]), np.array([2, 2]), np.array([2, 3]), P)
    assert near.cost.tolist() == [0, 1]
    assert best_code(near, np.ones(2, dtype=bool), max_cost=0) is None  # (2,3) only one slip dearer: not sure
    assert best_code(m, np.ones(5, dtype=bool), max_cost=0, margin=100) is None


def test_share_scale_follows_the_leds_and_rejects_bad_parameters() -> None:
    scale = ShareScale()
    assert scale.share([2.0, -2.0, 0.0]).tolist() == [1.0, 0.0, 0.5]
    for _ in range(300):
        scale.learn([1.2, 1.4], [-2.6])
    assert scale.blue == pytest.approx(1.3, abs=0.01) and scale.green == pytest.approx(-2.6, abs=0.01)
    with pytest.raises(ConfigError, match="min_runs"):
        BlinkParams(min_runs=1)
    with pytest.raises(ConfigError, match="duration_tol"):
        BlinkParams(duration_tol=0.6)
