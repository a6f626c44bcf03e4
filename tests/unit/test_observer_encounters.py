"""observer.tracker in crowds: lights that merge, a glare taking a robot's light, a light showing an
unconfirmed id's code, switches lost in mixed frames, long codes that slip, and lights seen while
their robot was tracked elsewhere (tests.unit.led_scenes: synthetic spots, exact truth)."""


from __future__ import annotations

import math

import numpy as np
import pytest

from observer.blink_codes import generate_blink_codes
from observer.tracker import IdentityTracker
from tests.unit.led_scenes import CODES, FPS, H, Robot, blue_share, logit, make, run, spread, wrong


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
