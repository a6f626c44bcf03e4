"""observer.spots: bright spots found where the LEDs are, sub-pixel, with their colour, at any resolution."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from observer.colours import ColourClassifier
from observer.spots import SpotParams, _decimate, find_spots
from swarm.sim.overhead import Distractor, Led, OverheadRenderer, default_overhead_camera

LEDS = [Led(0.5, 0.5, "blue"), Led(1.5, 1.2, "green"), Led(2.6, 2.7, "blue"), Led(1.0, 2.2, "green"),
        Led(2.0, 0.4, "green", intensity=0.7)]


@pytest.mark.parametrize(("width", "height"), [(640, 480), (1280, 720), (320, 240)])
def test_spots_at_the_leds_with_their_colours(width: int, height: int) -> None:
    cam = default_overhead_camera(width=width, height=height)
    renderer = OverheadRenderer(cam, seed=3)
    frame = renderer.render(LEDS)
    spots = find_spots(frame, SpotParams(led_radius_px=renderer.led_radius_px))
    truth = cam.world_to_image([[d.x, d.y] for d in LEDS])
    assert len(spots) == len(LEDS)
    dist = np.linalg.norm(spots.uv[:, None, :] - truth[None, :, :], axis=2)
    nearest = dist.argmin(axis=0)
    assert dist.min(axis=0).max() < 0.25
    labels = ColourClassifier().classify(spots.bgr[nearest])
    assert list(labels) == [1 if d.colour == "blue" else -1 for d in LEDS]


def test_distractors_are_spots_too_and_off_leds_are_not() -> None:
    cam = default_overhead_camera()
    renderer = OverheadRenderer(cam, seed=1)
    distractors = [Distractor("lamp", -0.2, 1.0), Distractor("reflection", 3.2, 1.5, bgr=(175, 190, 205)),
                   Distractor("blinker", 1.5, -0.2, pattern=(1, -1, -1))]
    frame = renderer.render([Led(1.0, 1.0, None), Led(2.0, 2.0, "blue")], distractors=distractors)
    spots = find_spots(frame, SpotParams())
    assert len(spots) == 4
    off = cam.world_to_image([[1.0, 1.0]])[0]
    assert np.linalg.norm(spots.uv - off, axis=1).min() > 20


def test_dark_frames_and_spots_at_the_border() -> None:
    dark = np.full((480, 640, 3), 30, np.uint8)
    assert len(find_spots(dark, SpotParams())) == 0
    frame = dark.copy()
    frame[0:3, 0:3] = (255, 140, 60)  # a spot cut by the image corner
    frame[240:245, 637:640] = (80, 250, 90)
    spots = find_spots(frame, SpotParams())
    assert len(spots) == 2
    assert np.all(spots.uv >= 0) and np.all(spots.uv[:, 0] < 640)
    with pytest.raises(ValueError, match="uint8"):
        find_spots(dark.astype(np.float32), SpotParams())


def test_threshold_follows_the_exposure() -> None:
    cam = default_overhead_camera()
    frame = OverheadRenderer(cam, seed=2).render(LEDS)
    for gain in (0.5, 1.0):
        scaled = np.clip(frame.astype(np.float32) * gain, 0, 255).astype(np.uint8)
        spots = find_spots(scaled, SpotParams())
        assert len(spots) == len(LEDS), gain


@pytest.mark.parametrize(("gap_m", "tol_px"), [(0.14, 4.0), (0.16, 4.0), (0.2, 0.5), (0.25, 0.5), (0.3, 0.5)])
def test_an_led_beside_a_glare_is_one_spot(gap_m: float, tol_px: float) -> None:
    """An LED in a glare's halo is found once: as its own component, not again as a core of the
    glare's large one (a twin spot made two tracks fight over one light). Touching the glare's
    saturated core (0.14-0.16 m), it is still found, its centre within an LED radius."""
    cam = default_overhead_camera()
    renderer = OverheadRenderer(cam, seed=4)
    led = Led(1.2, 1.0, "green")
    glare = Distractor("glare", 1.2 + gap_m, 1.0 - 0.5 * gap_m, size=3.0, brightness=1.2)
    spots = find_spots(renderer.render([led], distractors=[glare]), SpotParams(led_radius_px=renderer.led_radius_px))
    at_led = np.linalg.norm(spots.uv - cam.world_to_image([[led.x, led.y]])[0], axis=1)
    assert (at_led < 2 * renderer.led_radius_px).sum() == 1, np.round(spots.uv, 1)
    assert at_led.min() < tol_px


def test_a_light_inside_a_large_components_box_is_not_found_twice() -> None:
    """A glare that merged with one LED spans a box that holds another LED's own component: the
    split of the large box finds that LED again, and the twin is dropped."""
    cam = default_overhead_camera()
    renderer = OverheadRenderer(cam, seed=4)
    leds = [Led(1.62, 1.0, "green"), Led(1.68, 1.2, "blue")]
    glare = Distractor("glare", 1.5, 1.0, size=3.0, brightness=1.2)
    spots = find_spots(renderer.render(leds, distractors=[glare]), SpotParams(led_radius_px=renderer.led_radius_px))
    at_b = np.linalg.norm(spots.uv - cam.world_to_image([[leds[1].x, leds[1].y]])[0], axis=1)
    assert (at_b < 2 * renderer.led_radius_px).sum() == 1, np.round(spots.uv, 1)
    assert at_b.min() < 0.5


@pytest.mark.parametrize(("width", "height", "stride"), [(640, 480, 2), (1280, 720, 4), (641, 479, 2), (100, 75, 3)])
def test_decimation_picks_the_pixels_resize_does(width: int, height: int, stride: int) -> None:
    # the grey frame decimated is the colour frame decimated (nearest neighbour), then grey: exactly
    frame = np.random.default_rng(width).integers(0, 256, (height, width, 3), dtype=np.uint8)
    size = (width // stride, height // stride)
    expected = cv2.cvtColor(cv2.resize(frame, size, interpolation=cv2.INTER_NEAREST), cv2.COLOR_BGR2GRAY)
    assert np.array_equal(_decimate(cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY), stride), expected)
