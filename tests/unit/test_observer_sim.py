"""swarm.sim.overhead: the overhead camera's geometry, what a frame shows, and simulated clips' truth."""

from __future__ import annotations

import numpy as np
import pytest

from swarm.core.errors import ConfigError
from swarm.sim.overhead import (
    Distractor,
    Led,
    Occluder,
    OverheadRenderer,
    blink_colour,
    default_overhead_camera,
    make_clip,
)


def test_blink_colour_follows_the_code_from_any_phase() -> None:
    assert [blink_colour(2, 3, 0, f) for f in range(6)] == ["blue", "blue", "green", "green", "green", "blue"]
    assert [blink_colour(2, 3, 4, f) for f in range(3)] == ["green", "blue", "blue"]
    with pytest.raises(ConfigError):
        blink_colour(0, 3, 0, 0)


@pytest.mark.parametrize(("width", "height"), [(640, 480), (1280, 720)])
def test_the_default_camera_sees_the_whole_arena(width: int, height: int) -> None:
    cam = default_overhead_camera(width=width, height=height)
    corners = np.array([[0, 0], [3, 0], [3, 3], [0, 3]], dtype=float)
    px = cam.world_to_image(corners)
    assert np.all(px >= 0) and np.all(px[:, 0] < width) and np.all(px[:, 1] < height)
    assert np.allclose(cam.image_to_world(px), corners)
    # tilted: the near side (y = 0) is lower in the image and larger than the far side
    assert px[0, 1] > px[3, 1]
    assert (px[1, 0] - px[0, 0]) > (px[2, 0] - px[3, 0])
    # P and H agree on the LED plane
    hom = np.c_[corners, np.full(4, cam.led_height), np.ones(4)] @ np.asarray(cam.P).T
    assert np.allclose(hom[:, :2] / hom[:, 2:], px)


def test_frames_show_the_leds_and_are_deterministic() -> None:
    cam = default_overhead_camera()
    renderer = OverheadRenderer(cam, seed=4)
    leds = [Led(1.0, 1.0, "blue"), Led(2.0, 2.0, "green")]
    a = renderer.render(leds, frame=3)
    assert a.shape == (480, 640, 3) and a.dtype == np.uint8
    assert np.array_equal(a, OverheadRenderer(cam, seed=4).render(leds, frame=3))
    assert not np.array_equal(a, renderer.render(leds, frame=4))  # fresh noise
    (u1, v1), (u2, v2) = np.rint(cam.world_to_image([[1, 1], [2, 2]])).astype(int)
    assert a[v1, u1, 0] > 240 and a[v1 + 3, u1, 0] > a[v1 + 3, u1, 1]  # blue core, blue halo
    assert a[v2 + 3, u2, 1] > a[v2 + 3, u2, 0]  # green halo
    floor = np.median(a)
    assert 20 < floor < 70


def test_occluders_hide_and_distractors_shine() -> None:
    cam = default_overhead_camera()
    renderer = OverheadRenderer(cam, seed=1)
    occ = Occluder(0.8, 0.8, 1.2, 1.2, start=5, stop=10)
    led = [Led(1.0, 1.0, "green")]
    u, v = np.rint(cam.world_to_image([[1.0, 1.0]])[0]).astype(int)
    assert renderer.render(led, occluders=[occ], frame=4)[v, u, 1] > 200
    assert renderer.render(led, occluders=[occ], frame=5)[v, u, 1] < 100
    lamp = Distractor("lamp", 1.5, 1.5)
    lu, lv = np.rint(cam.world_to_image([[1.5, 1.5]])[0]).astype(int)
    assert renderer.render([], distractors=[lamp])[lv, lu].min() > 230
    with pytest.raises(ConfigError):
        Distractor("blinker", 0, 0, pattern=(2,))


def test_clips_truth_matches_the_camera_and_robots_stay_inside_and_apart() -> None:
    clip = make_clip(12, 120, seed=3)
    assert len(clip) == 120 and len(clip.codes) == 12
    assert len(clip.distractors) == 3 and len(clip.scene.blinkers) == 1 and len(clip.scene.glares) == 1
    near: set[tuple[int, int]] = set()
    cam = clip.camera
    occ = clip.occluders[0]
    hidden = 0
    for f, rows in enumerate(clip.truth):
        xy = np.array([[r.x, r.y] for r in rows])
        assert np.all((xy > 0) & (xy < 3))
        d = np.hypot(*(xy[:, None] - xy[None]).transpose(2, 0, 1)) + np.eye(12) * 9
        assert d.min() > 0.025
        near |= {(int(a), int(b)) for a, b in zip(*np.nonzero(d < 0.06)) if a < b}
        assert np.allclose(cam.world_to_image(xy), [[r.u, r.v] for r in rows])
        for r in rows:
            assert r.visible == (not occ.hides(r.x, r.y, f))
            hidden += not r.visible
            tau = clip.captures[f].tau
            beta = clip.clocks[r.id].blue_share(tau, tau + clip.exposure_s * clip.fps)
            assert r.blue_share == pytest.approx(beta) and r.colour == ("blue" if beta >= 0.5 else "green")
    assert hidden > 0
    assert len(near) <= 2  # apart but for the close passes (world.close_passes)
    dx = np.array([[d.x, d.y] for d in clip.distractors])
    assert np.any((dx < 0) | (dx > 3), axis=1).all()  # just outside the arena
    moved = np.hypot(clip.truth[-1][0].x - clip.truth[0][0].x, clip.truth[-1][0].y - clip.truth[0][0].y)
    assert moved > 0.05
    frame = clip.frame(0)
    assert frame.shape == (480, 640, 3)
