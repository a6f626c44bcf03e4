"""Benchmark: what a real projector's optics cost the robots' fixes (swarm.sim.projector_optics).

The robot's locator (``disks``, the default) on frames of robots standing under the beacon
(``--frames`` seeded poses within 0.6 m of the beacon's origin, any heading), rendered with the
sim's reference camera and the beacon projected through optics that are each a little real: out
of focus, vignetting, room light on the ceiling, a projector tilted by a fraction of a degree that
the navigator does not know (it announces the nominal beacon pose), and all of them at once; at the
default beacon size and at 0.67 of it (the adaptive size's small beacon, docs/navigator.md). Per
case: frames with a fix, the position and heading error of the fixes in G (through the beacon pose
the navigator announces) against the truth, and each beside the ideal projector's in the same run.

    .venv/bin/python bench/projector_optics.py [--frames 60] [--seed 0] [--json]   # about 20 s
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.locate_bench.scenes import BEACON_IN_WORLD, GEOMETRY, H_CAM, SIM, H, random_truths  # noqa: E402
from navigator.keystone import beacon_as_projected  # noqa: E402
from robot.beacon_locator import NoBeacon  # noqa: E402
from robot.locators import make_locator  # noqa: E402
from swarm.core.beacon import BeaconGeometry  # noqa: E402
from swarm.core.camera import CameraInfo, UpwardCamera  # noqa: E402
from swarm.core.geometry import angle_diff  # noqa: E402
from swarm.sim.projector_optics import ProjectorOptics  # noqa: E402
from swarm.sim.render import CeilingRenderer  # noqa: E402

# name -> (the projector's optics, whether the navigator knows its tilt: navigator.keystone)
CASES: dict[str, tuple[ProjectorOptics, bool]] = {
    "ideal": (ProjectorOptics(), False),
    "defocus 5 mm": (ProjectorOptics(defocus_m=0.005), False),
    "defocus 10 mm": (ProjectorOptics(defocus_m=0.010), False),
    "vignetting 30 %": (ProjectorOptics(vignetting=0.3), False),
    "room light +80 grey": (ProjectorOptics(ambient=80.0), False),
    "tilt 0.25 deg, unknown": (ProjectorOptics(tilt_x=math.radians(0.25)), False),
    "tilt 1 deg, unknown": (ProjectorOptics(tilt_y=math.radians(1.0)), False),
    "tilt 1 deg, calibrated": (ProjectorOptics(tilt_y=math.radians(1.0)), True),
    "all: 5 mm, 30 %, +40, 0.25 deg": (ProjectorOptics(defocus_m=0.005, vignetting=0.3, ambient=40.0,
                                                       tilt_x=math.radians(0.25)), False),
    "all, the tilt calibrated": (ProjectorOptics(defocus_m=0.005, vignetting=0.3, ambient=40.0,
                                                 tilt_x=math.radians(0.25)), True),
}
SCALES = (1.0, 0.67)


def measure(optics: ProjectorOptics, calibrated: bool, geometry: BeaconGeometry, truths: list, seed: int
            ) -> dict[str, float]:
    """Fixes of robots at ``truths`` (in the nominal B), their errors in G through the beacon pose the
    navigator announces: the nominal one, or where a mount of known tilt puts it (``calibrated``)."""
    camera = UpwardCamera(CameraInfo.reference(), h_cam=H_CAM)
    renderer = CeilingRenderer(camera=camera, ceiling_height=H, geometry=geometry, beacon_in_world=BEACON_IN_WORLD,
                               extent=SIM.arena, seed=seed, projector=optics)
    locator = make_locator("disks", camera=camera, geometry=geometry, ceiling_height=H)
    announced = beacon_as_projected(geometry, BEACON_IN_WORLD, H, lens_height=optics.height_m, tilt_x=optics.tilt_x,
                                    tilt_y=optics.tilt_y) if calibrated else BEACON_IN_WORLD
    pos, hdg = [], []
    for truth in truths:
        fix = locator.locate(renderer.render(BEACON_IN_WORLD.compose(truth)))
        if isinstance(fix, NoBeacon):
            continue
        got, want = announced.compose(fix.robot_in_beacon), BEACON_IN_WORLD.compose(truth)
        pos.append(1e3 * math.hypot(got.x - want.x, got.y - want.y))
        hdg.append(math.degrees(abs(angle_diff(got.theta, want.theta))))
    if not pos:
        return {"found": 0.0, "pos_median_mm": math.nan, "pos_p95_mm": math.nan, "hdg_p95_deg": math.nan}
    return {"found": len(pos) / len(truths), "pos_median_mm": float(np.median(pos)),
            "pos_p95_mm": float(np.percentile(pos, 95)), "hdg_p95_deg": float(np.percentile(hdg, 95))}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=60, help="robot poses per case (default 60)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the poses and the sensor noise (default 0)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    start = time.perf_counter()
    cv2.setNumThreads(1)
    truths = random_truths(np.random.default_rng(args.seed), args.frames, 0.0, 0.6)
    figures: dict[str, dict[str, dict[str, float]]] = {}
    print(f"projector optics benchmark: {args.frames} robots within 0.6 m of the beacon's origin, reference camera "
          f"640x480, ceiling {H} m, seed {args.seed}")
    print(f"  {'case':<33}{'size':>6}{'found':>8}{'pos mm med':>12}{'p95':>7}{'x ideal':>9}{'hdg p95 deg':>13}")
    for scale in SCALES:
        geometry = BeaconGeometry(GEOMETRY.a * scale, GEOMETRY.b * scale, GEOMETRY.r * scale)
        base: dict[str, float] | None = None
        for name, (optics, calibrated) in CASES.items():
            row = measure(optics, calibrated, geometry, truths, args.seed)
            base = row if base is None else base
            ratio = row["pos_p95_mm"] / base["pos_p95_mm"] if base["pos_p95_mm"] > 0 else math.nan
            figures.setdefault(name, {})[f"{scale:g}"] = {**row, "p95_x_ideal": ratio}
            print(f"  {name:<33}{scale:>6.2f}{100 * row['found']:>7.0f}%{row['pos_median_mm']:>12.1f}"
                  f"{row['pos_p95_mm']:>7.1f}{ratio:>9.2f}{row['hdg_p95_deg']:>13.2f}")
    print(f"  (whole run {time.perf_counter() - start:.0f} s)")
    if args.json:
        print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
