"""observer.tracker: association with gates, drops, identification by blink code, no identity for lights
matching no key, identity correction after a swap, re-identification after an occlusion. Synthetic spots:
no images, so every frame's truth is exact."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from observer.codes import expected_colour
from observer.keys import Key, generate_keys
from observer.tracker import IdentityTracker, TrackerParams, gap_from_times
from swarm.sim.overhead import default_overhead_camera

KEYS = generate_keys(8)
H = default_overhead_camera().H_image_to_world
FPS = 30.0


@dataclass
class Robot:
    key: int
    start: tuple[float, float]
    vel: tuple[float, float]  # pixels per second
    phase: int

    def at(self, f: int) -> tuple[float, float]:
        return self.start[0] + self.vel[0] * f / FPS, self.start[1] + self.vel[1] * f / FPS

    def colour(self, f: int) -> int:
        k = KEYS[self.key]
        return expected_colour(k.blue, k.green, self.phase + f)


def make(**params: float) -> IdentityTracker:
    return IdentityTracker(keys=KEYS, H_image_to_world=H, px_per_m=140.0, params=TrackerParams(**params))  # type: ignore[arg-type]


Hidden = Callable[[int, int], bool]


def run(tr: IdentityTracker, robots: list[Robot], frames: range, hidden: Hidden = lambda f, i: False,
        extra: Callable[[int], list[tuple[float, float, int]]] = lambda f: []) -> list[dict[int, str | None]]:
    """Step the tracker; per frame, which id (or None) the track at each visible robot carries."""
    out = []
    for f in frames:
        spots = [(*r.at(f), r.colour(f)) for i, r in enumerate(robots) if not hidden(f, i)] + extra(f)
        uv = np.array([s[:2] for s in spots]).reshape(-1, 2)
        lab = np.array([s[2] for s in spots], dtype=np.int8)
        tr.step(f / FPS, 1, uv, lab, np.zeros((len(spots), 3)))
        T = tr.table
        seen = tr.seen_rows()
        ids: dict[int, str | None] = {}
        for i, r in enumerate(robots):
            if hidden(f, i) or len(seen) == 0:
                continue
            d = np.hypot(*(T.x[seen, :2] - np.array(r.at(f))).T)
            row = seen[int(d.argmin())]
            ids[i] = KEYS[int(T.key[row])].id if T.key[row] >= 0 and d.min() < 3 else None
        out.append(ids)
    return out


def spread(n: int, seed: int = 0) -> list[Robot]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        vx, vy = (float(a) for a in rng.uniform(-20, 20, 2))
        out.append(Robot(i, (100.0 + 110 * (i % 4), 120.0 + 120 * (i // 4)), (vx, vy),
                         int(rng.integers(KEYS[i].period))))
    return out


def test_every_robot_identified_once_its_code_is_long_enough() -> None:
    tr = make()
    robots = spread(8)
    seen = run(tr, robots, range(60))
    first = {i: next(f for f, ids in enumerate(seen) if ids.get(i) is not None) for i in range(8)}
    assert max(first.values()) == TrackerParams().min_code_frames - 1  # identified at the 32nd frame
    assert all(seen[-1][i] == KEYS[i].id for i in range(8))
    assert tr.summary()["identified"] == 8 and tr.counters["identifications"] == 8


def test_no_identity_for_lights_whose_code_matches_no_key() -> None:
    rng = np.random.default_rng(3)
    random_code = np.repeat(np.resize([1, -1], 200), rng.integers(1, 5, 200))
    unused = Key("x", 4, 7)  # a proper blink key, but nobody's in this keys file
    assert unused.pair not in {k.pair for k in KEYS}

    def lights(f: int) -> list[tuple[float, float, int]]:
        return [(50.0, 400.0, 1), (550.0, 60.0, -1),  # steady lamps
                (300.0, 420.0, int(random_code[f % len(random_code)])),
                (600.0, 300.0, expected_colour(4, 7, f))]

    tr = make()
    robots = spread(3)
    run(tr, robots, range(300), extra=lights)
    T = tr.table
    assert sorted(KEYS[k].id for k in T.key[T.key >= 0]) == [KEYS[i].id for i in range(3)]
    assert tr.counters["identifications"] == 3


def test_gates_a_far_jump_starts_a_new_track_and_misses_drop_candidates() -> None:
    tr = make()
    uv = np.array([[100.0, 100.0]])
    shift = np.array([[1.0, 0.0]])
    lab = np.array([1], dtype=np.int8)
    for f in range(5):
        tr.step(f / FPS, 1, uv + f * shift, lab, np.zeros((1, 3)))
    assert len(tr.table) == 1 and tr.table.hits[0] == 5
    tr.step(5 / FPS, 1, uv + 40 * shift, lab, np.zeros((1, 3)))  # 36 px from the prediction: beyond the gate
    assert len(tr.table) == 2 and tr.table.missed.tolist() == [1, 0]
    for f in range(6, 6 + TrackerParams().max_missed_candidate):
        tr.step(f / FPS, 1, uv + 40 * shift, lab, np.zeros((1, 3)))
    assert len(tr.table) == 1 and tr.counters["candidates_dropped"] == 1


def test_close_robots_keep_their_tracks_when_passing_each_other() -> None:
    tr = make()
    robots = [Robot(0, (100.0, 200.0), (40.0, 0.0), 0), Robot(1, (300.0, 212.0), (-40.0, 0.0), 2)]
    seen = run(tr, robots, range(200))  # they pass 12 px apart around frame 75
    assert all(ids == {0: KEYS[0].id, 1: KEYS[1].id} for ids in seen[40:])
    assert tr.counters["releases"] == 0


def test_time_is_in_seconds_and_a_dropped_frame_keeps_the_phase() -> None:
    robots = [Robot(0, (100.0, 200.0), (30.0, -15.0), 1)]
    tr = make()
    run(tr, robots, range(40))
    assert tr.table.x[0, 2:] == pytest.approx([30.0, -15.0], abs=1.0)  # px per second, whatever the rate
    for f in (40, 41, 43, 44):  # frame 42 is lost: t jumps by two periods
        r = robots[0]
        tr.step(f / FPS, gap_from_times(1 / FPS * (2 if f == 43 else 1), 1 / FPS),
                np.array([r.at(f)]), np.array([r.colour(f)], dtype=np.int8), np.zeros((1, 3)))
    assert tr.table.key[0] == 0 and tr.counters["releases"] == 0
    assert gap_from_times(0.034, 1 / 30) == 1 and gap_from_times(0.066, 1 / 30) == 2


def test_a_swapped_identity_is_corrected() -> None:
    tr = make()
    robots = spread(4, seed=1)
    run(tr, robots, range(40))
    T = tr.table
    uid = {int(T.key[i]): int(T.uid[i]) for i in range(len(T))}
    tr.force_swap(uid[0], uid[1])
    seen = run(tr, robots, range(40, 100))
    wrong = [f for f, ids in enumerate(seen, 40) if ids.get(0) == KEYS[1].id or ids.get(1) == KEYS[0].id]
    assert wrong and max(wrong) < 40 + TrackerParams().verify_window
    assert seen[-1] == {i: KEYS[i].id for i in range(4)}
    assert tr.counters["releases"] == 2


def test_re_identified_after_an_occlusion() -> None:
    tr = make()
    robots = spread(4, seed=2)

    def hidden(f: int, i: int) -> bool:
        return i == 2 and 50 <= f < 90

    seen = run(tr, robots, range(140), hidden)
    back = [f for f in range(90, 140) if seen[f].get(2) == KEYS[2].id]
    assert back[0] <= 90 + TrackerParams().reacquire_frames - 1  # at its 4th frame back
    assert all(seen[f].get(2) == KEYS[2].id for f in range(back[0], 140))
    assert tr.counters["robots_lost"] == 1 and tr.counters["reacquisitions"] == 1
    assert all(v is None or v == KEYS[i].id for ids in seen for i, v in ids.items())


def test_a_lost_robot_is_found_again_by_its_code_far_from_where_it_was_lost() -> None:
    tr = make()
    robots = spread(2, seed=4)
    run(tr, robots, range(40))
    moved = [robots[0], Robot(1, (robots[1].at(40)[0] + 200, 400.0), robots[1].vel, robots[1].phase)]
    seen = run(tr, moved, range(40, 100))
    first = next(f for f, ids in enumerate(seen, 40) if ids.get(1) == KEYS[1].id)
    assert first <= 40 + TrackerParams().min_code_frames
    assert tr.counters["reacquisitions"] == 0 and tr.counters["identifications"] == 3
