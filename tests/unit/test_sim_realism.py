"""swarm.sim realism: LED clocks, exposures mixing colours, capture jitter, dropped and
doubled frames, and the ideal world that switches them all off."""

from __future__ import annotations

import itertools
from dataclasses import replace

import numpy as np
import pytest

from swarm.core.errors import ConfigError
from swarm.sim.frame_timing import FrameFaults
from swarm.sim.led_clock import LedClock, blink_colour
from swarm.sim.overhead import IDEAL, REALISTIC, OverheadWorld, jpeg_round_trip, make_clip


def test_led_clock_follows_the_code_and_drifts_with_its_rate() -> None:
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
            code = next(k for k in clip.codes if k.id == r.id)
            assert r.colour == blink_colour(code.blue, code.green, int(clip.phases[r.id]), f)
    assert all(c.rate == 1.0 and c.phase == int(c.phase) for c in clip.clocks.values())


def test_world_values_are_checked() -> None:
    with pytest.raises(ConfigError, match=r"overhead\.exposure_frac"):
        OverheadWorld(exposure_frac=0.0)
    with pytest.raises(ConfigError, match=r"overhead\.led_rate_error"):
        OverheadWorld(led_rate_error=-0.1)


def test_jpeg_compression_is_on_in_the_realistic_world_and_off_in_the_ideal() -> None:
    real = make_clip(3, 4, seed=1, distractors=False, occluder=False, noise_sigma=0.0)
    ideal = make_clip(3, 4, seed=1, distractors=False, occluder=False, noise_sigma=0.0,
                      world=replace(REALISTIC, jpeg_quality=0))
    assert real.renderer.jpeg_quality == 75 and ideal.renderer.jpeg_quality is None
    a, b = real.frame(0).astype(int), ideal.frame(0).astype(int)
    diff = np.abs(a - b)
    assert 0.3 < diff.mean() < 6.0 and diff.max() > 8  # blocky, but the same picture
    assert np.array_equal(real.frame(0), jpeg_round_trip(ideal.frame(0), 75))  # the only difference
    with pytest.raises(ConfigError, match="jpeg_quality"):
        OverheadWorld(jpeg_quality=101)


def test_the_lens_distorts_what_is_drawn_and_undistorting_recovers_the_plane() -> None:
    clip = make_clip(6, 30, seed=4)
    cam = clip.camera
    assert cam.has_distortion and cam.D[0] == pytest.approx(-0.2)
    rng = np.random.default_rng(0)
    xy = rng.uniform([-0.2, -0.2], [3.2, 3.2], (200, 2))
    px = cam.world_to_image(xy)  # rendered through the lens
    straight = cam.distort(cam.undistort(px))
    assert np.allclose(straight, px, atol=1e-6)
    assert np.allclose(cam.image_to_world(px), xy, atol=1e-6)  # undistort, then H (on undistorted pixels)
    from swarm.core.camera import undistort_pixels

    und = undistort_pixels(cam.camera_info(), px)
    hom = np.c_[und, np.ones(len(und))] @ cam.H_image_to_world.T
    assert np.allclose(hom[:, :2] / hom[:, 2:], xy, atol=1e-6)
    # the distortion is real: the plain homography on distorted pixels is off by centimetres near the edges
    naive = np.c_[px, np.ones(len(px))] @ cam.H_image_to_world.T
    err = np.hypot(*(naive[:, :2] / naive[:, 2:] - xy).T)
    assert err.max() > 0.05
    # the LEDs in the truth are where the frame shows them
    r = next(r for r in clip.truth[0] if r.visible and r.colour == "blue" and r.blue_share > 0.95)
    img = clip.frame(0)
    assert img[round(r.v), round(r.u), 0] > 200
    ideal = make_clip(6, 30, seed=4, world=IDEAL)
    assert not ideal.camera.has_distortion
    assert np.allclose(ideal.camera.world_to_image(xy), ideal.camera.distort(ideal.camera.world_to_image(xy)))


def test_realistic_clips_have_a_moving_glare_a_clocked_blinker_and_close_passes() -> None:
    clip = make_clip(8, 300, seed=0)
    glare = clip.scene.glares[0]
    a, b = glare.at(0.0), glare.at(5.0)
    moved = float(np.hypot(a.x - b.x, a.y - b.y))
    assert 0.2 < moved <= 5.0 * 0.25 + 1e-9  # at a robot's speed
    sizes = [glare.at(t).size for t in np.linspace(0, 12, 50)]
    assert max(sizes) > 1.3 * min(sizes)
    x0, y0, x1, y1 = glare.region
    assert all(x0 <= glare.at(t).x <= x1 and y0 <= glare.at(t).y <= y1 for t in np.linspace(0, 100, 300))
    u, v = np.rint(clip.camera.world_to_image([[b.x, b.y]])[0]).astype(int)
    frame_5s = min(range(len(clip)), key=lambda i: abs(clip.captures[i].t - 5.0))
    g = clip.distractors_at(frame_5s)[-1]
    assert g.kind == "glare"
    gu, gv = np.rint(clip.distractor_px_at(frame_5s)[-1]).astype(int)
    assert clip.frame(frame_5s)[gv, gu].min() > 200 and abs(gu - u) < 8 and abs(gv - v) < 8  # whitish, bright
    blinker = clip.scene.blinkers[0]
    assert all(abs(x - round(x)) >= 0.29 for x in (blinker.clock.blue, blinker.clock.green))
    shares = [d.blue_share for i in range(60) for d in clip.distractors_at(i) if d.kind == "blinker"]
    assert any(s is not None and 0.05 < s < 0.95 for s in shares) and {0.0, 1.0} & set(shares)
    # robots crossing 3-5 cm apart (LED centres), but never on top of each other
    closest = np.inf
    close_frames = 0
    for rows in clip.truth:
        xy = np.array([[r.x, r.y] for r in rows])
        d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)) + np.eye(8) * 9
        closest = min(closest, float(d.min()))
        close_frames += d.min() < 0.06
    assert 0.025 < closest < 0.05 and close_frames >= 3
    ideal = make_clip(8, 300, seed=0, world=IDEAL)
    assert not ideal.scene.glares and not ideal.scene.blinkers
    assert min(float((np.hypot(*(np.array([[r.x, r.y] for r in rows])[:, None]
                                 - np.array([[r.x, r.y] for r in rows])[None]).transpose(2, 0, 1))
                      + np.eye(8) * 9).min()) for rows in ideal.truth) > 0.06


def test_a_rendered_led_undistorts_back_to_its_world_point() -> None:
    from swarm.core.camera import undistort_pixels
    from swarm.sim.overhead import Led, OverheadRenderer, default_overhead_camera

    cam = default_overhead_camera(distortion=REALISTIC.distortion)
    renderer = OverheadRenderer(cam, seed=1, noise_sigma=0.0)
    for x, y in [(0.2, 0.2), (2.8, 0.3), (1.5, 1.5), (0.3, 2.8), (2.9, 2.9)]:
        img = renderer.render([Led(x, y, "blue")]).astype(float)
        excess = np.clip(img[..., 0] - renderer.render([]).astype(float)[..., 0], 0, None)
        excess[excess < 30] = 0
        vs, us = np.nonzero(excess)
        centroid = np.array([[np.average(us, weights=excess[vs, us]), np.average(vs, weights=excess[vs, us])]])
        assert np.hypot(*(centroid - cam.world_to_image([[x, y]]))[0]) < 0.3  # drawn where the lens puts it
        und = undistort_pixels(cam.camera_info(), centroid)
        hom = np.r_[und[0], 1.0] @ cam.H_image_to_world.T
        assert np.hypot(hom[0] / hom[2] - x, hom[1] / hom[2] - y) < 0.005
