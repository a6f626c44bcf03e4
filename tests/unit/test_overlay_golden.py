"""draw_overlay's composed output on two seeded scenes, pixel for pixel, against the output of the
single-function draw_overlay it was split from: the passes may be reorganised, the picture
may not change.

The references are PNGs (lossless) in tests/unit/data/. They depend on OpenCV's rasteriser: after an
OpenCV upgrade that changes anti-aliasing, look at the diff and rewrite them with

    .venv/bin/python -m tests.unit.test_overlay_golden --write
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import cv2
import numpy as np

from observer.homography import calibrate_homography
from observer.overlay import AXES, HISTORY, IDS, LOG, DrawStats, OverlaySettings, draw_overlay, world_to_image
from swarm.core.camera import CameraInfo
from swarm.core.messages import Log, Symbol, Viz, VizItem
from tests.unit.test_overlay import Robot

DATA = Path(__file__).parent / "data"
H = calibrate_homography([[0.0, 0.0], [639.0, 0.0], [639.0, 479.0], [0.0, 479.0]],
                         [[-0.4, 2.6], [2.4, 2.5], [2.0, 0.1], [0.0, 0.0]])
LENS = CameraInfo(width=640, height=480, camera_matrix=(500.0, 0.0, 319.5, 0.0, 500.0, 239.5, 0.0, 0.0, 1.0),
                  distortion=(-0.12, 0.03, 0.001, -0.0005, 0.0))
Scene = tuple[np.ndarray, dict[str, object]]


def _robot(rid: str | None, x: float, y: float, theta: float | None) -> Robot:
    u, v = world_to_image(H, [[x, y]])[0]
    return Robot(rid, float(u), float(v), x, y, theta)


def scene(seed: int) -> Scene:
    """A frame with texture and every kind of thing the overlay draws: robots with and without a
    heading, robot- and world-frame geometry of every WKT type (filled, labelled, translucent, bad),
    the three symbol kinds, log lines and track histories."""
    rng = np.random.default_rng(seed)
    # a smooth floor with a few tiles (a PNG of noise would be large): blending shows on any background
    vv, uu = np.mgrid[0:480, 0:640]
    frame = np.dstack([40 + uu // 8, 50 + vv // 8, 60 + (uu + vv) // 16]).astype(np.uint8)
    for x0, y0, grey in rng.integers([0, 0, 20], [600, 440, 200], size=(6, 3)):
        cv2.rectangle(frame, (int(x0), int(y0)), (int(x0) + 60, int(y0) + 40), (int(grey),) * 3, -1)
    robots = [_robot("r1", 1.0, 1.2, math.pi / 3), _robot("r2", 0.6, 0.5, None),
              _robot("r3", 1.7, 1.9, -2.0), _robot(None, 1.4, 0.8, 0.0)]
    viz = {
        ("r1", "plan"): Viz(t=1, frame="robot", items=[
            VizItem(wkt="LINESTRING (0 0, 0.3 0.1, 0.6 0.4)", style={"width": 4}, label="plan"),
            VizItem(wkt="POINT (0.2 -0.2)", style={"color": "#ff0"}),
            VizItem(wkt="not wkt")]),
        ("r1", "zone"): Viz(t=1, frame="world", items=[
            VizItem(wkt="POLYGON ((0.2 0.2, 0.9 0.25, 0.8 0.9, 0.25 0.8, 0.2 0.2), "
                        "(0.4 0.4, 0.6 0.4, 0.5 0.6, 0.4 0.4))", style={"fill": True, "alpha": 0.5}, label="zone"),
            VizItem(wkt="MULTIPOINT ((1.5 0.4), (1.6 0.5))", style={"color": "#0af", "width": 3})]),
        ("r2", "plan"): Viz(t=1, frame="robot", items=[VizItem(wkt="LINESTRING (0 0, 0.5 0)")]),  # no heading
        ("r2", "walls"): Viz(t=1, frame="world", items=[
            VizItem(wkt="GEOMETRYCOLLECTION (LINESTRING (1.9 1.0, 2.1 1.6), POINT (1.2 2.1))",
                    style={"width": 1.4, "alpha": 0.35})]),
        ("r3", "fov"): Viz(t=1, frame="robot", items=[
            VizItem(wkt="POLYGON ((0 0, 0.4 0.2, 0.4 -0.2, 0 0))", style={"fill": True, "color": "#c3c"})]),
        ("r9", "plan"): Viz(t=1, frame="world", items=[VizItem(wkt="POINT (1 1)")]),  # not tracked
    }
    symbols = {
        ("r1", "mode"): Symbol(t=1, kind="text", text="explore"),
        ("r1", "battery"): Symbol(t=1, kind="gauge", values=[0.62]),
        ("r1", "probs"): Symbol(t=1, kind="bars", values=[0.1, 0.5, 0.9, 0.3], lo=0.0, hi=1.0),
        ("r3", "mode"): Symbol(t=1, kind="text", text="home"),
    }
    logs = {"r1": [Log(t=1, text="older"), Log(t=2, text="heading to the dock")],
            "r3": [Log(t=3, level="warning", text="beacon lost " * 6)]}
    history = {rid: [(float(u), float(v)) for u, v in
                     world_to_image(H, np.cumsum(rng.normal(0, 0.02, (25, 2)), axis=0) + np.array([x, y]))]
               for rid, x, y in (("r1", 0.8, 1.0), ("r3", 1.6, 1.7))}
    return frame, {"robots": robots, "viz": viz, "symbols": symbols, "logs": logs, "history": history}


def styled() -> OverlaySettings:
    """Colour overrides and opacities on built-in and published classes."""
    s = OverlaySettings()
    s.set(AXES, color="#fa0", alpha=0.7)
    s.set(HISTORY, alpha=0.45)
    s.set(IDS, color="#0f0")
    s.set(LOG, alpha=0.8)
    s.set("zone", color="#08f", alpha=0.6)
    s.set("mode", visible=False)
    s.set("battery", color="#f00", alpha=0.5)
    return s


def render(case: str) -> tuple[np.ndarray, DrawStats]:
    stats = DrawStats()
    if case == "plain":
        frame, parts = scene(7)
        out = draw_overlay(frame, H_image_to_world=H, stats=stats, **parts)  # type: ignore[arg-type]
    else:
        frame, parts = scene(11)
        out = draw_overlay(frame, H_image_to_world=H, settings=styled(), lens=LENS, axis_length=0.3, stats=stats,
                           **parts)  # type: ignore[arg-type]
    return out, stats


CASES = {"plain": (6, 2), "styled_lens": (6, 2)}  # (items drawn, items skipped)


def test_overlay_is_pixel_identical_to_the_reference() -> None:
    for case, (items, skipped) in CASES.items():
        out, stats = render(case)
        ref = cv2.imread(str(DATA / f"overlay_{case}.png"), cv2.IMREAD_COLOR)
        assert ref is not None, f"missing reference {case}"
        differ = int(np.count_nonzero(np.any(out != ref, axis=2)))
        assert out.shape == ref.shape and differ == 0, f"{case}: {differ} pixels differ from the reference"
        assert (stats.items, stats.skipped) == (items, skipped), (case, stats)


if __name__ == "__main__" and "--write" in sys.argv:
    for name in CASES:
        img, st = render(name)
        cv2.imwrite(str(DATA / f"overlay_{name}.png"), img)
        print(name, st)
