"""Benchmark: the navigator's brightness policy against room light (navigator.beacon_shape.adaptive_brightness).

Robots standing under the beacon (``--frames`` seeded poses within 0.6 m of its origin, any heading)
look up through the sim's reference camera, which adapts its exposure to the ceiling
(swarm.sim.auto_exposure), with the projector's realistic optics (defocus 3 mm, vignetting 20 %) and
room light on the ceiling of 0, 60, 120 and 150 grey levels. The beacon starts at the configured
brightness (``--start``, 0.25: a dim, comfortable beacon); each round the robots that fix count as
fixing at the camera's 10 Hz, the others as not fixing, and the policy (``adaptive.fix_rate`` 5/s,
``brightness_step`` 0.25) raises the brightness while fewer than half fix. Per room light: the
frames with a fix at the start, the brightness the policy settles at and the fixes there, beside
the full-brightness beacon's fixes in the same run (the ratio).

    .venv/bin/python bench/brightness.py [--frames 40] [--seed 0] [--start 0.25] [--json]   # about 30 s
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.locate_bench.scenes import BEACON_IN_WORLD, GEOMETRY, H_CAM, SIM, H, random_truths  # noqa: E402
from navigator.beacon_shape import adaptive_brightness  # noqa: E402
from robot.beacon_locator import NoBeacon  # noqa: E402
from robot.locators import make_locator  # noqa: E402
from swarm.core.camera import CameraInfo, UpwardCamera  # noqa: E402
from swarm.sim.auto_exposure import AutoExposure  # noqa: E402
from swarm.sim.projector_optics import ProjectorOptics  # noqa: E402
from swarm.sim.render import CeilingRenderer, RenderParams  # noqa: E402

ROOM_LIGHT = (0.0, 60.0, 120.0, 150.0)  # grey levels on the ceiling (150: the sim's beacon.ambient at most)
FIX_RATE, STEP, CAMERA_HZ = 5.0, 0.25, 10.0


def fixing(ambient: float, brightness: float, truths: list, seed: int) -> list[bool]:
    """Whether each robot's settled frame (its exposure adapted over two) gives a fix."""
    camera = UpwardCamera(CameraInfo.reference(), h_cam=H_CAM)
    renderer = CeilingRenderer(camera=camera, ceiling_height=H, geometry=GEOMETRY, beacon_in_world=BEACON_IN_WORLD,
                               extent=SIM.arena, seed=seed, params=RenderParams(noise_sigma=SIM.noise_sigma),
                               projector=ProjectorOptics(ambient=ambient, defocus_m=0.003, vignetting=0.2))
    renderer.set_beacon(GEOMETRY, BEACON_IN_WORLD, shown=True, brightness=brightness)
    locator = make_locator("disks", camera=camera, geometry=GEOMETRY, ceiling_height=H)
    out = []
    for truth in truths:
        exposure = AutoExposure()
        for _ in range(3):  # the camera settles on this view
            image = renderer.render(BEACON_IN_WORLD.compose(truth), gain=exposure.gain)
            exposure.update(image)
        out.append(not isinstance(locator.locate(image), NoBeacon))
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=40, help="robots (one settled frame each) per round (default 40)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the poses and the sensor noise (default 0)")
    ap.add_argument("--start", type=float, default=0.25, help="the configured brightness (default 0.25)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    start_s = time.perf_counter()
    cv2.setNumThreads(1)
    truths = random_truths(np.random.default_rng(args.seed), args.frames, 0.0, 0.6)
    print(f"brightness policy against room light: {args.frames} robots within 0.6 m of the beacon's origin, "
          f"auto-exposure, fix_rate {FIX_RATE:g}/s, step {STEP:g}, starting at {args.start:g}")
    print(f"  {'room light':>10}{'fixes at start':>16}{'settled at':>12}{'fixes there':>13}{'full beacon':>13}"
          f"{'ratio':>7}{'rounds':>8}")
    figures = {}
    for ambient in ROOM_LIGHT:
        brightness, rounds = args.start, 0
        first = fixes = fixing(ambient, brightness, truths, args.seed)
        while True:
            rates = [CAMERA_HZ if ok else None for ok in fixes]
            wanted = adaptive_brightness(rates, brightness, FIX_RATE, STEP)
            if wanted is None:
                break
            brightness, rounds = wanted, rounds + 1
            fixes = fixing(ambient, brightness, truths, args.seed)
        full = fixing(ambient, 1.0, truths, args.seed)  # the baseline, same run
        ratio = sum(fixes) / sum(full) if sum(full) else float("nan")
        figures[f"{ambient:g}"] = {"start_fixes": sum(first), "settled": brightness, "fixes": sum(fixes),
                                   "full_fixes": sum(full), "ratio": ratio, "rounds": rounds}
        n = len(truths)
        print(f"  {ambient:>8.0f} g{sum(first):>11d}/{n}{brightness:>12.2f}{sum(fixes):>10d}/{n}{sum(full):>10d}/{n}"
              f"{ratio:>7.2f}{rounds:>8d}")
    print(f"  ({time.perf_counter() - start_s:.0f} s)")
    if args.json:
        print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
