"""observer.tracker: association with gates, identification by blink runs of LEDs on their own clocks,
no identity for lights matching no code, identity correction after a swap, re-identification after an
occlusion. Synthetic spots, no images: each LED's blue share per frame comes from its own clock (a rate
off the camera's, a sub-frame phase, an exposure of half a frame), so every frame's truth is exact."""

from __future__ import annotations

import numpy as np
import pytest

from observer.blink_codes import BlinkCode, blink_code_capacity
from observer.tracker import TrackerParams, gap_from_times
from tests.unit.led_scenes import CODES, FPS, Robot, blue_share, logit, make, run, spread, wrong


def test_every_robot_on_its_own_clock_identified_within_the_codes_capacity() -> None:
    tr = make()
    robots = spread(8, rate_error=0.015)
    seen = run(tr, robots, range(120))
    first = {i: next(f for f, ids in enumerate(seen) if ids.get(i) is not None) for i in range(8)}
    assert max(first.values()) <= blink_code_capacity(8)["frames_to_identify"]
    assert min(first.values()) >= TrackerParams().blink.min_span - 1  # never before the evidence spans 24 frames
    assert all(seen[f][i] == CODES[i].id for f in range(max(first.values()), 120) for i in range(8))
    assert wrong(seen) == 0
    assert tr.counters["identifications"] == 8 and tr.counters["releases"] == 0


def test_identity_holds_through_drift_dropped_and_doubled_frames() -> None:
    # 2 % off the camera's clock (more than the code's own period slips in 600 frames), a frame lost
    # every ~40 (the tracker is not told), and two frames delivered twice
    tr = make()
    robots = spread(4, seed=5, rate_error=0.0)
    for r, rate in zip(robots, (1.02, 0.98, 1.013, 0.987)):
        r.rate = rate
    doubled = {130: 129, 400: 399}
    seen = run(tr, robots, range(600), drops=frozenset(range(35, 600, 41)),
               time_of=lambda f: doubled.get(f, f))
    start = max(next(f for f, ids in enumerate(seen) if ids.get(i) is not None) for i in range(4))
    held = sum(1 for ids in seen[start:] for i in range(4) if ids.get(i) == CODES[i].id)
    assert held >= 0.995 * 4 * (len(seen) - start)
    assert wrong(seen) == 0
    assert tr.counters["robots_lost"] == 0 and tr.counters["slips"] >= 1


def test_no_identity_for_lights_that_match_no_code() -> None:
    rng = np.random.default_rng(3)
    random_runs = np.repeat(np.resize([1.0, 0.0], 200), rng.integers(1, 5, 200))  # irregular blinking
    foreign = BlinkCode("x", 4, 8)  # a blink code, but nobody's in this keys file
    assert foreign.pair not in {k.pair for k in CODES}
    fast = BlinkCode("y", 3, 3)  # a robot's rhythm run 7 % fast: no LED clock is that far off

    def lights(f: int) -> list[tuple[float, float, float]]:
        return [(50.0, 400.0, 1.0), (550.0, 60.0, 0.0),  # steady lamps
                (300.0, 420.0, float(random_runs[f % len(random_runs)])),
                (600.0, 300.0, blue_share(foreign.blue, foreign.green, 0.3 + f, 1.0)),
                (620.0, 60.0, blue_share(fast.blue, fast.green, f * 1.07, 1.07)),
                (40.0, 60.0, float(rng.uniform(0.3, 0.7)))]  # a reflection: whitish, never a pure colour

    tr = make()
    robots = spread(3)
    seen = run(tr, robots, range(600), extra=lights)
    T = tr.table
    assert sorted(CODES[k].id for k in T.code[T.code >= 0]) == [CODES[i].id for i in range(3)]
    assert tr.counters["identifications"] == 3 and wrong(seen) == 0
    assert (CODES[1].blue, CODES[1].green) == (fast.blue, fast.green)  # the fast light mimics a code in use


def test_gates_a_far_jump_starts_a_new_track_and_misses_drop_candidates() -> None:
    tr = make()
    uv = np.array([[100.0, 100.0]])
    shift = np.array([[1.0, 0.0]])
    lg = np.array([2.0])
    for f in range(5):
        tr.step(f / FPS, 1, uv + f * shift, lg, np.zeros((1, 3)))
    assert len(tr.table) == 1 and tr.table.hits[0] == 5
    tr.step(5 / FPS, 1, uv + 40 * shift, lg, np.zeros((1, 3)))  # 36 px from the prediction: beyond the gate
    assert len(tr.table) == 2 and tr.table.missed.tolist() == [1, 0]
    for f in range(6, 6 + TrackerParams().max_missed_candidate):
        tr.step(f / FPS, 1, uv + 40 * shift, lg, np.zeros((1, 3)))
    assert len(tr.table) == 1 and tr.counters["candidates_dropped"] == 1


def test_close_robots_keep_their_identities_when_passing_each_other() -> None:
    tr = make()
    robots = [Robot(0, (100.0, 200.0), (40.0, 0.0), 0.3, 1.004), Robot(1, (300.0, 207.0), (-40.0, 0.0), 2.6, 0.993)]
    seen = run(tr, robots, range(200))  # they pass 7 px apart around frame 75: halos overlap
    assert wrong(seen) == 0
    assert all(ids == {0: CODES[0].id, 1: CODES[1].id} for ids in seen[110:])
    assert tr.counters["releases"] == 0


def test_time_is_in_seconds_and_a_known_gap_keeps_the_identity() -> None:
    robots = [Robot(0, (100.0, 200.0), (30.0, -15.0), 1.2)]
    tr = make()
    run(tr, robots, range(60))
    assert tr.table.x[0, 2:] == pytest.approx([30.0, -15.0], abs=1.0)  # px per second, whatever the rate
    r = robots[0]
    for f in (60, 61, 63, 64, 66, 67, 68, 69, 70):  # frames 62 and 65 lost: the timestamps say so
        tr.step(f / FPS, 2 if f in (63, 66) else 1, np.array([r.at(f)]), np.array([logit(r.share(f))]),
                np.zeros((1, 3)))
    assert tr.table.code[0] == 0 and tr.counters["releases"] == 0 and tr.counters["slips"] == 0
    assert gap_from_times(0.034, 1 / 30) == 1 and gap_from_times(0.066, 1 / 30) == 2


def test_a_swapped_identity_is_withdrawn_then_corrected() -> None:
    tr = make()
    robots = spread(4, seed=1)
    run(tr, robots, range(60))
    T = tr.table
    uid = {int(T.code[i]): int(T.uid[i]) for i in range(len(T))}
    tr.force_swap(uid[2], uid[3])
    seen = run(tr, robots, range(60, 160))
    bad = [f for f, ids in enumerate(seen, 60) if ids.get(2) == CODES[3].id or ids.get(3) == CODES[2].id]
    worst = max(CODES[2].period, CODES[3].period)
    assert bad and max(bad) < 60 + worst + 2  # withdrawn within one period of the wrong code
    assert seen[-1] == {i: CODES[i].id for i in range(4)}
    assert tr.counters["releases"] == 2


def test_re_identified_after_an_occlusion() -> None:
    tr = make()
    robots = spread(4, seed=2)

    def hidden(f: int, i: int) -> bool:
        return i == 2 and 50 <= f < 90

    seen = run(tr, robots, range(150), hidden)
    back = [f for f in range(90, 150) if seen[f].get(2) == CODES[2].id]
    assert back and back[0] <= 90 + 2 * CODES[2].period + 2  # its first two runs back
    assert all(seen[f].get(2) == CODES[2].id for f in range(back[0], 150))
    assert tr.counters["robots_lost"] == 1 and tr.counters["reacquisitions"] == 1
    assert wrong(seen) == 0


def test_a_robot_back_from_behind_something_is_named_by_its_first_run_no_other_code_has() -> None:
    tr = make()
    robots = spread(8, seed=2)
    r7 = robots[6]  # r7: blue 5, green 3; no other code has a blue run of 5
    assert CODES[6].blue == 5 and [k.blue for k in CODES].count(5) == 1
    robots[6] = Robot(6, r7.start, r7.vel, (6.0 - 90 * r7.rate) % CODES[6].period, r7.rate)  # back mid-green

    def hidden(f: int, i: int) -> bool:
        return i == 6 and 50 <= f < 90

    seen = run(tr, robots, range(150), hidden)
    # back at 90 in green (a run cut short), blue from about 92 to 97: named once that blue run ends, not
    # a green run later (two runs: about 100)
    back = [f for f in range(90, 150) if seen[f].get(6) == CODES[6].id]
    assert back and back[0] <= 98
    assert all(seen[f].get(6) == CODES[6].id for f in range(back[0], 150))
    assert tr.counters["robots_lost"] == 1 and tr.counters["reacquisitions"] == 1
    assert wrong(seen) == 0


def test_a_run_other_codes_share_is_not_enough_to_name_a_robot_back() -> None:
    tr = make()
    robots = spread(8, seed=2)
    r1 = robots[0]  # r1: blue 2, green 2: r3 and r8 have blue runs of 2, r4 green runs of 2
    robots[0] = Robot(0, r1.start, r1.vel, (3.0 - 90 * r1.rate) % CODES[0].period, r1.rate)  # back mid-green

    def hidden(f: int, i: int) -> bool:
        return i == 0 and 50 <= f < 90

    seen = run(tr, robots, range(150), hidden)
    back = [f for f in range(90, 150) if seen[f].get(0) == CODES[0].id]
    # green to about 91, blue to 93, green to 95: the blue run alone fits three codes, with the green one only r1
    assert back and 94 <= back[0] <= 97
    assert wrong(seen) == 0


def test_a_lost_robot_is_found_again_by_its_code_far_from_where_it_was_lost() -> None:
    tr = make()
    robots = spread(2, seed=4)
    run(tr, robots, range(60))
    moved = [robots[0], Robot(1, (robots[1].at(60)[0] + 200, 400.0), robots[1].vel, robots[1].phase, robots[1].rate)]
    seen = run(tr, moved, range(60, 160))
    first = next(f for f, ids in enumerate(seen, 60) if ids.get(1) == CODES[1].id)
    assert first <= 60 + blink_code_capacity(2)["frames_to_identify"]
    assert tr.counters["reacquisitions"] == 0 and tr.counters["identifications"] == 3
