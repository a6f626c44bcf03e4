"""observer.tracker: association with gates, identification by blink runs of LEDs on their own clocks,
no identity for lights matching no code, identity correction after a swap, re-identification after an
occlusion. Synthetic spots, no images: each LED's blue share per frame comes from its own clock (a rate
off the camera's, a sub-frame phase, an exposure of half a frame), so every frame's truth is exact."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import pytest

from observer.blink_codes import BlinkCode, blink_code_capacity, generate_blink_codes
from observer.tracker import IdentityTracker, TrackerParams, gap_from_times
from swarm.sim.overhead import default_overhead_camera

CODES = generate_blink_codes(8)
H = default_overhead_camera().H_image_to_world
FPS = 30.0
EXPOSURE = 0.5  # of a frame


def blue_share(blue: int, green: int, position: float, rate: float) -> float:
    """Share of an exposure (centred on LED pattern ``position``, LED frames) during which the LED is blue."""
    period = blue + green
    half = 0.5 * EXPOSURE * rate

    def blue_time(s: float) -> float:  # LED frames of blue in [0, s)
        n, r = divmod(s, period)
        return n * blue + min(r, blue)

    return (blue_time(position + half) - blue_time(position - half)) / (2 * half)


@dataclass
class Robot:
    code: int
    start: tuple[float, float]
    vel: tuple[float, float]  # pixels per second
    phase: float  # LED frames at frame 0
    rate: float = 1.0  # LED frames per camera frame

    def at(self, f: float) -> tuple[float, float]:
        return self.start[0] + self.vel[0] * f / FPS, self.start[1] + self.vel[1] * f / FPS

    def share(self, f: float) -> float:
        k = CODES[self.code]
        return blue_share(k.blue, k.green, self.phase + f * self.rate, self.rate)


def logit(share: float, rng: np.random.Generator | None = None) -> float:
    """The default classifier's logit of a spot with this blue share (pure colours at about +-2)."""
    return -2.0 + 4.0 * share + (0.0 if rng is None else float(rng.normal(0.0, 0.1)))


def make(**params: float) -> IdentityTracker:
    return IdentityTracker(codes=CODES, H_image_to_world=H, px_per_m=140.0, params=TrackerParams(**params))  # type: ignore[arg-type]


Hidden = Callable[[int, int], bool]


def run(tr: IdentityTracker, robots: list[Robot], frames: range, hidden: Hidden = lambda f, i: False,
        extra: Callable[[int], list[tuple[float, float, float]]] = lambda f: [], *, drops: frozenset[int] = frozenset(),
        seed: int = 0, time_of: Callable[[int], float] = lambda f: f) -> list[dict[int, str | None]]:
    """Step the tracker; per camera frame (``drops``: frames the camera lost, unknown to the tracker), which
    id (or None) the reported track at each visible robot carries. ``extra``: other lights (u, v, share)."""
    rng = np.random.default_rng(seed)
    out = []
    for f in frames:
        if f in drops:
            continue
        s = time_of(f)
        spots = [(*r.at(s), r.share(s)) for i, r in enumerate(robots) if not hidden(f, i)] + extra(f)
        uv = np.array([p[:2] for p in spots]).reshape(-1, 2)
        lg = np.array([logit(p[2], rng) for p in spots])
        tr.step(f / FPS, 1, uv, lg, np.zeros((len(spots), 3)))
        T = tr.table
        seen = tr.seen_rows()
        shown, uv = tr.reported(seen)
        ids: dict[int, str | None] = {}
        for i, r in enumerate(robots):
            if hidden(f, i) or len(seen) == 0:
                continue
            d = np.hypot(*(uv - np.array(r.at(s))).T)
            j = int(d.argmin())
            ids[i] = CODES[int(T.code[seen[j]])].id if shown[j] and d[j] < 3 else None
        out.append(ids)
    return out


def spread(n: int, seed: int = 0, rate_error: float = 0.01) -> list[Robot]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        vx, vy = (float(a) for a in rng.uniform(-20, 20, 2))
        out.append(Robot(i, (100.0 + 110 * (i % 4), 120.0 + 120 * (i // 4)), (vx, vy),
                         float(rng.uniform(0, CODES[i].period)), 1.0 + float(rng.uniform(-rate_error, rate_error))))
    return out


def wrong(seen: list[dict[int, str | None]]) -> int:
    return sum(1 for ids in seen for i, v in ids.items() if v is not None and v != CODES[i].id)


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


def test_robots_whose_lights_merge_keep_their_ids_and_never_swap_them() -> None:
    tr = make()
    # two robots side by side, 4 px apart for about 40 frames: one spot for both while they pass
    robots = [Robot(0, (100.0, 200.0), (40.0, 0.0), 0.3, 1.004), Robot(1, (300.0, 204.0), (-40.0, 0.0), 2.6, 0.993)]

    def merged(f: int) -> list[tuple[float, float, float]]:
        return []

    seen = []
    for f in range(200):
        a, b = robots[0].at(f), robots[1].at(f)
        if abs(a[0] - b[0]) < 6.0:  # closer than a spot: one spot at the middle, its colour the mix
            spots = [((a[0] + b[0]) / 2, (a[1] + b[1]) / 2, (robots[0].share(f) + robots[1].share(f)) / 2)]
        else:
            spots = [(*a, robots[0].share(f)), (*b, robots[1].share(f))]
        tr.step(f / FPS, 1, np.array([s[:2] for s in spots]), np.array([logit(s[2]) for s in spots]),
                np.zeros((len(spots), 3)))
        shown, uv = tr.reported(tr.seen_rows())
        codes = tr.table.code[tr.seen_rows()]
        seen.append([(CODES[int(k)].id, (float(p[0]), float(p[1]))) for k, s, p in zip(codes, shown, uv) if s])
    for f, lines in enumerate(seen):
        for rid, (u, v) in lines:  # every id line within 6 px of its own robot
            r = robots[0] if rid == CODES[0].id else robots[1]
            assert math.hypot(u - r.at(f)[0], v - r.at(f)[1]) <= 6.0, (f, rid)
    assert sum(len(lines) for lines in seen[60:]) >= 0.9 * 2 * 140  # and nearly every frame has both


def test_a_glare_that_takes_a_robots_light_gets_no_id_line() -> None:
    tr = make()
    robots = spread(2, seed=7)
    glare_path = [(400.0 - 2.0 * f, 330.0) for f in range(300)]  # a whitish light sweeping the floor

    def glare(f: int) -> list[tuple[float, float, float]]:
        return [(*glare_path[f], 0.5 + 0.1 * math.sin(f))]  # never a pure colour

    def hidden(f: int, i: int) -> bool:  # the robot it passes over is hidden by it while it is on top
        g = glare_path[f]
        r = robots[i].at(f)
        return math.hypot(r[0] - g[0], r[1] - g[1]) < 8.0

    seen = run(tr, robots, range(300), hidden, extra=glare)
    assert wrong(seen) == 0
    T = tr.table
    on_glare = [int(k) for k, x in zip(T.code, T.x) if k >= 0 and math.hypot(x[0] - glare_path[299][0],
                                                                             x[1] - glare_path[299][1]) < 6]
    assert on_glare == []


def test_a_light_showing_the_code_of_an_unconfirmed_id_takes_it_over() -> None:
    """After a close encounter a track may follow the other robot's light away, holding an identity
    it is not sure of; the robot's own light, tracked anew nearby, takes the identity back on its
    first runs (as a robot lost at the encounter would), without waiting for a full identification."""
    tr = make()
    a, b = spread(2, seed=3)
    run(tr, [a, b], range(60))
    T = tr.table
    row_a = int(np.flatnonzero(T.code == a.code)[0])
    # the encounter: the track of a is unconfirmed, and from now on b's light is where a's track
    # expects a's; a's own light is 30 px off (a new track); b's own track loses its light
    T.unconfirmed[row_a] = True
    T.met_slot[row_a] = tr.slot
    T.met_t[row_a] = tr.t
    rng = np.random.default_rng(5)
    took = None
    for f in range(60, 60 + 2 * CODES[a.code].period + 12):
        ua, va = a.at(f)
        spots = [(ua + 30.0, va, a.share(f)), (ua, va, b.share(f))]
        tr.step(f / FPS, 1, np.array([p[:2] for p in spots]), np.array([logit(p[2], rng) for p in spots]),
                np.zeros((2, 3)))
        T = tr.table
        holder = np.flatnonzero(T.code == a.code)
        if took is None and len(holder) and abs(T.x[holder[0], 0] - (ua + 30.0)) < 3:
            took = f
    assert took is not None and took <= 60 + 2 * CODES[a.code].period  # its first two runs (released and re-found: 71)
    assert tr.counters["reacquisitions"] >= 1
    # the light that took a's code holds it; b's light, where a's track was, does not
    T = tr.table
    ua, va = a.at(f)
    at_b = np.flatnonzero(np.hypot(T.x[:, 0] - ua, T.x[:, 1] - va) < 3)
    assert all(T.code[at_b] != a.code)


def test_a_switch_lost_in_two_mixed_frames_keeps_the_identity() -> None:
    """A frame dropped at a switch, unseen in the time stamps, leaves two mixed frames in a row where a
    short green run was: no run there is read (no LED of ours mixes two frames in a row), so the
    identity is neither doubted for a blue run that seems twice its length nor released."""
    tr = make()
    robot = spread(4, seed=1)[3]  # r4: blue 4, green 2
    run(tr, [robot], range(60))
    start = next(f for f in range(70, 90) if robot.share(f) < 0.5 <= robot.share(f - 1))
    blurred = {start - 1: 0.45, start: 0.55, start + 1: 0.45}  # the green run, two mixed frames around it

    class Blurred(Robot):
        def share(self, f: float) -> float:
            return blurred.get(int(f), super().share(f))

    seen = run(tr, [Blurred(robot.code, robot.start, robot.vel, robot.phase, robot.rate)], range(60, 130))
    assert tr.counters["releases"] == 0
    shown = [f for f, ids in enumerate(seen, 60) if ids.get(0) == CODES[robot.code].id]
    assert len(shown) >= len(seen) - len(blurred) - 1  # withheld at most in the mixed frames and the next
    assert {ids.get(0) for ids in seen} <= {CODES[robot.code].id, None}


@pytest.mark.parametrize("phase", [0.3, 2.5, 5.0, 9.7, 13.1])
def test_a_long_code_with_a_slip_in_its_first_runs_is_named_within_two_seconds(phase: float) -> None:
    """A frame dropped inside the 4th run of an (8, 8) code of a 40-code set: the shortest span of
    runs holds the slip, so the name comes from all the latest runs, one slip allowed (it waited
    until the slipped run left the span: 67-72 frames)."""
    codes = generate_blink_codes(40)
    idx = next(i for i, k in enumerate(codes) if (k.blue, k.green) == (8, 8))
    k = codes[idx]
    tr = IdentityTracker(codes=codes, H_image_to_world=H, px_per_m=140.0)
    rate = 1.004

    def share(f: int) -> float:
        return blue_share(k.blue, k.green, phase + f * rate, rate)

    switches = [f for f in range(1, 120) if (share(f) >= 0.5) != (share(f - 1) >= 0.5)]
    drop = (switches[3] + switches[4]) // 2
    rng = np.random.default_rng(0)
    named = None
    for f in range(120):
        if f == drop:
            continue
        tr.step(f / FPS, 1, np.array([[300.0 + f / 3, 200.0 + f / 6]]), np.array([logit(share(f), rng)]),
                np.zeros((1, 3)))
        if named is None and tr.table.code[0] >= 0:
            named = f
    assert named is not None and named <= 60
    assert int(tr.table.code[0]) == idx


def test_a_light_seen_while_a_robot_was_tracked_elsewhere_never_takes_its_id() -> None:
    """A foreign light that shows a robot's code (a blinker whose intervals fall within the
    tolerance of a code) while that robot is tracked elsewhere is not the robot: when the robot is
    lost, the light still gets no id (one robot, one light)."""
    tr = make()
    a, b = spread(2, seed=7)
    copy = Robot(b.code, (520.0, 400.0), (0.0, 0.0), b.phase + 1.3, b.rate)  # b's code, far from b

    def hidden(f: int, i: int) -> bool:
        return (i == 1 and f >= 60) or (i == 2 and f < 40)  # the copy shows up at 40; b leaves the view at 60

    seen = run(tr, [a, b, copy], range(200), hidden)
    assert seen[59].get(1) == CODES[b.code].id
    assert all(ids.get(2) is None for ids in seen[40:])  # the copy: never an id
    assert tr.counters["robots_lost"] == 1
