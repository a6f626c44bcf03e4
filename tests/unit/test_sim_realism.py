"""swarm.sim realism (issue 12): LED clocks, exposures mixing colours, capture jitter, dropped and
doubled frames, and the ideal world that switches them all off."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from swarm.errors import ConfigError
from swarm.sim.frame_timing import FrameFaults
from swarm.sim.led_clock import LedClock, blink_colour
from swarm.sim.overhead import IDEAL, REALISTIC, OverheadWorld, make_clip


def test_led_clock_follows_the_key_and_drifts_with_its_rate() -> None:
    clock = LedClock(2, 3, phase=0.0, rate=1.0)
    assert [clock.colour(k) for k in range(6)] == ["blue", "blue", "green", "green", "green", "blue"]
    assert clock.colour(0.999) == "blue" and clock.colour(2.0) == "green"
    # a 1 % fast LED is one whole period (5 frames) ahead after 500 camera frames
    fast = LedClock(2, 3, phase=0.0, rate=1.01)
    assert fast.position(500.0) == pytest.approx(505.0)
    assert fast.colour(499.0) == "green" and clock.colour(499.0) == "green"
    assert fast.colour(248.0) == "blue" and clock.colour(248.0) == "green"
    assert fast.colour(250.0) == "green" and clock.colour(250.0) == "blue"  # 2.5 frames ahead by then
    # the phase shifts the pattern by fractions of a frame
    half = LedClock(2, 3, phase=0.5)
    assert half.colour(1.49) == "blue" and half.colour(1.51) == "green" and half.colour(4.49) == "green"
    assert half.colour(1.0) == "blue" and half.colour(4.6) == "blue"
    with pytest.raises(ConfigError):
        LedClock(2, 3, phase=5.0)
    with pytest.raises(ConfigError):
        LedClock(0, 3)


def test_exposures_see_the_blue_share() -> None:
    clock = LedClock(2, 3, phase=0.0)
    assert clock.blue_share(0.0, 0.5) == 1.0 and clock.blue_share(2.0, 2.5) == 0.0
    assert clock.blue_share(1.75, 2.25) == pytest.approx(0.5)  # straddles the switch to green
    assert clock.blue_share(4.9, 5.3) == pytest.approx(0.75)  # and back to blue
    assert clock.blue_share(0.0, 5.0) == pytest.approx(0.4)  # a whole period: blue / P
    assert clock.blue_share(0.0, 50.0) == pytest.approx(0.4)
    assert clock.blue_share(3.0, 3.0) == 0.0 and clock.blue_share(1.0, 1.0) == 1.0  # instants
    rng = np.random.default_rng(3)
    for _ in range(50):  # the share matches a brute-force average of the colour over the exposure
        c = LedClock.random(3, 2, rng, 0.05)
        t0 = float(rng.uniform(0, 1000))
        ts = np.linspace(t0, t0 + 0.5, 20001)
        assert c.blue_share(t0, t0 + 0.5) == pytest.approx(np.mean([c.is_blue(t) for t in ts]), abs=2e-3)


def test_random_clocks_are_seeded_and_in_range() -> None:
    clocks = [LedClock.random(4, 3, np.random.default_rng([5, i]), 0.01) for i in range(200)]
    eps = np.array([c.eps for c in clocks])
    phases = np.array([c.phase for c in clocks])
    assert np.all(np.abs(eps) <= 0.01) and eps.std() > 0.004
    assert np.all((phases >= 0) & (phases < 7)) and np.any(phases % 1 > 0.01)
    assert LedClock.random(4, 3, np.random.default_rng([5, 0]), 0.01) == clocks[0]
    locked = LedClock.random(4, 3, np.random.default_rng(1), 0.0, whole_phase=True)
    assert locked.rate == 1.0 and locked.phase == int(locked.phase)
    assert blink_colour(4, 3, int(locked.phase), 11) == locked.colour(11)


def test_jitter_is_bounded_and_drops_and_doubles_are_counted() -> None:
    faults = FrameFaults(30.0, jitter_s=0.002, drop_rate=0.05, dup_rate=0.02)
    caps = faults.schedule(3000, np.random.default_rng(0))
    assert len(caps) == 3000
    ks = np.array([c.k for c in caps])
    jit = np.array([c.t - c.k / 30.0 for c in caps])
    assert np.all(np.abs(jit) <= 0.006 + 1e-12) and 0.0015 < jit.std() < 0.0025
    assert np.all(np.diff(ks) >= 0) and np.all(np.diff([c.t for c in caps]) >= 0)
    dropped = ks[-1] + 1 - len(set(ks.tolist()))
    doubled = sum(c.duplicate for c in caps)
    assert 100 < dropped < 200 and 30 < doubled < 100
    for a, b in itertools.pairwise(caps):
        if b.duplicate:
            assert (a.k, a.t) == (b.k, b.t) and not a.duplicate
    none = FrameFaults(30.0).schedule(50, np.random.default_rng(0))
    assert [c.k for c in none] == list(range(50)) and all(c.tau == c.k and not c.duplicate for c in none)
    with pytest.raises(ConfigError, match="drop_rate"):
        FrameFaults(30.0, drop_rate=0.7)
    with pytest.raises(ConfigError, match="jitter"):
        FrameFaults(30.0, jitter_s=0.02)


def test_a_realistic_clip_drops_doubles_and_mixes_switch_frames() -> None:
    world = replace(REALISTIC, drop_rate=0.03, dup_rate=0.02)
    clip = make_clip(6, 400, seed=2, world=world)
    assert len(clip) == len(clip.truth) == len(clip.captures) == 400
    assert clip.dropped >= 4 and clip.duplicates >= 3
    assert clip.captures[-1].k == 400 - 1 + clip.dropped - clip.duplicates
    fps = clip.fps
    mixed = 0
    for i, (cap, rows) in enumerate(zip(clip.captures, clip.truth)):
        assert abs(cap.t - cap.k / fps) <= 0.006 + 1e-12
        for r in rows:
            assert r.t == cap.t and r.k == cap.k
            clock = clip.clocks[r.id]
            tau = cap.tau
            assert r.blue_share == pytest.approx(clock.blue_share(tau, tau + world.exposure_frac))
            assert r.colour == ("blue" if r.blue_share >= 0.5 else "green")
            mixed += 0.05 < r.blue_share < 0.95
        if cap.duplicate:
            assert rows == clip.truth[i - 1]
            assert np.array_equal(clip.frame(i), clip.frame(i - 1))
    assert mixed > 50  # switch frames are common: P is a few frames, the exposure half a frame
    assert {round(c.eps, 6) for c in clip.clocks.values()} != {0.0}
    # a switch frame's LED shows both colours: between a blue and a green one
    f, r = next((f, r) for f, rows in enumerate(clip.truth) for r in rows
                if 0.4 < r.blue_share < 0.6 and r.visible and not clip.captures[f].duplicate)
    img = clip.frame(f).astype(float)
    u, v = round(r.u), round(r.v)
    halo = img[v + 3, u]
    assert halo[0] > 100 and halo[1] > 100  # blue and green light both


def test_the_ideal_world_is_frame_locked_and_loses_nothing() -> None:
    clip = make_clip(6, 200, seed=2, world=IDEAL)
    assert clip.dropped == 0 and clip.duplicates == 0
    assert [c.k for c in clip.captures] == list(range(200))
    for f, rows in enumerate(clip.truth):
        for r in rows:
            assert r.t == pytest.approx(f / clip.fps, abs=1e-12) and r.blue_share in (0.0, 1.0)
            key = next(k for k in clip.keys if k.id == r.id)
            assert r.colour == blink_colour(key.blue, key.green, int(clip.phases[r.id]), f)
    assert all(c.rate == 1.0 and c.phase == int(c.phase) for c in clip.clocks.values())


def test_world_values_are_checked() -> None:
    with pytest.raises(ConfigError, match=r"overhead\.exposure_frac"):
        OverheadWorld(exposure_frac=0.0)
    with pytest.raises(ConfigError, match=r"overhead\.led_rate_error"):
        OverheadWorld(led_rate_error=-0.1)
