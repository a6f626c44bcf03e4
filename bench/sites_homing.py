"""Benchmark of homing at a site (robot.sites.homing): how well a robot near a site finds its pose
against the site's learned pose from its templates' shifts, and how close a servo step brings it.

Sites: the sim's eight default sites (swarm.sim.ceilings.SPOTS), each learned under C1 from a frame
taken at its pose (the learned pose L). Queries: ``--repeats`` poses per site and lighting, drawn
around L (sigma ``--sigma-cm`` in position, ``--sigma-deg`` in heading: a robot that arrived at
the end of an edge by odometry), rendered at 640x480 and reduced to 320x240 as the robot daemon
does, under C1 (as learned), C2 (daylight) and C4 (half the tubes off). For each: the one-shot
estimate of the robot's pose in L's frame against the truth; then the servo (the robot drives by
the inverse of the estimate, with a drive error of 3 % of the move and up to 0.5 deg, and
measures again, until the estimate is within 3 mm and 0.2 deg or after 4 drives), and where the
robot then stands against L. Targets (issue 15): within 2 cm and 2 deg
after homing, in the simulator. Cost: ms per estimate beside one recognition among the 8 sites in
the same run (the ratio).

    .venv/bin/python bench/sites_homing.py [--repeats 6] [--seed 0] [--json]     # about a minute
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

from robot.sites.homing import site_offset  # noqa: E402
from robot.sites.learning import learn  # noqa: E402
from robot.sites.model import SitesMap  # noqa: E402
from robot.sites.recognition import Params, Recognizer  # noqa: E402
from swarm.core.camera import CameraInfo, UpwardCamera  # noqa: E402
from swarm.core.geometry import Pose2  # noqa: E402
from swarm.sim.ceilings import SPOTS, default_site_views  # noqa: E402
from swarm.sim.config import SimConfig  # noqa: E402

LIGHTINGS = ("C1", "C2", "C4")
TARGET_M, TARGET_DEG = 0.02, 2.0
SIZE = (320, 240)
MAX_STEPS = 4  # servo drives at most


def errors(est: Pose2, truth: Pose2) -> tuple[float, float]:
    dth = (est.theta - truth.theta + math.pi) % (2 * math.pi) - math.pi
    return math.hypot(est.x - truth.x, est.y - truth.y), abs(math.degrees(dth))


def stats(values: list[float]) -> dict[str, float]:
    a = np.array(values)
    return {"median": float(np.median(a)), "p95": float(np.quantile(a, 0.95)), "max": float(a.max())}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=6, help="poses per site and lighting (default 6)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the poses and the drive errors (default 0)")
    ap.add_argument("--sigma-cm", type=float, default=5.0, help="arrival position error, sigma (default 5 cm)")
    ap.add_argument("--sigma-deg", type=float, default=3.0, help="arrival heading error, sigma (default 3 deg)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    start = time.perf_counter()
    cv2.setNumThreads(1)
    rng = np.random.default_rng(args.seed)
    views = default_site_views(args.seed)
    sites_map = SitesMap()
    for name, pose in SPOTS.items():
        sites_map = learn(sites_map, name, views.render(pose, "C1", SIZE), n=3, k=64, shift=32).map
    rec = Recognizer(sites_map, Params())
    camera = UpwardCamera(CameraInfo.reference().scaled(*SIZE))
    ceiling = SimConfig().ceiling
    rows: dict[str, dict[str, list[float]]] = {}
    failed: dict[str, int] = {}
    t_home: list[float] = []
    t_rec: list[float] = []
    unmatched: list[Pose2] = []  # arrivals where the site's templates did not match
    for lighting in LIGHTINGS:
        r = rows.setdefault(lighting, {"pos0": [], "deg0": [], "stand": [], "stand_deg": [], "steps": []})
        for name, learned in SPOTS.items():
            for _ in range(args.repeats):
                arrived = Pose2(rng.normal(0, args.sigma_cm / 100), rng.normal(0, args.sigma_cm / 100),
                                math.radians(rng.normal(0, args.sigma_deg)))
                view = views.render(learned.compose(arrived), lighting, SIZE)
                t0 = time.perf_counter()
                rec.recognize(view)
                t1 = time.perf_counter()
                off = site_offset(rec, view, name, camera, ceiling_height=ceiling)
                t_home.append(time.perf_counter() - t1)
                t_rec.append(t1 - t0)
                if off is None:
                    failed[lighting] = failed.get(lighting, 0) + 1
                    unmatched.append(arrived)
                    continue
                e_pos, e_deg = errors(off.pose, arrived)
                r["pos0"].append(e_pos)
                r["deg0"].append(e_deg)
                # the servo: drive by the estimate's inverse (with a drive error) and measure again, until
                # the estimate says the robot is within 3 mm and 0.2 deg, at most MAX_STEPS drives
                now, est, steps = arrived, off, 0
                while est is not None and steps < MAX_STEPS and (
                        math.hypot(est.pose.x, est.pose.y) > 0.003 or abs(math.degrees(est.pose.theta)) > 0.2):
                    move = est.pose.inverse()
                    turn_error = math.radians(rng.normal(0, 0.5)) * min(1.0, abs(math.degrees(move.theta)))
                    drive = Pose2(move.x * (1 + rng.normal(0, 0.03)), move.y * (1 + rng.normal(0, 0.03)),
                                  move.theta + turn_error)
                    now = now.compose(drive)
                    steps += 1
                    view = views.render(learned.compose(now), lighting, SIZE)
                    est = site_offset(rec, view, name, camera, ceiling_height=ceiling)
                if est is None:
                    failed[lighting] = failed.get(lighting, 0) + 1
                    continue
                stand_pos, stand_deg = errors(now, Pose2(0.0, 0.0, 0.0))
                r["stand"].append(stand_pos)
                r["stand_deg"].append(stand_deg)
                r["steps"].append(float(steps))
    n = len(SPOTS) * args.repeats
    print(f"homing benchmark: {len(SPOTS)} sim sites, {args.repeats} arrivals each per lighting "
          f"(sigma {args.sigma_cm:g} cm, {args.sigma_deg:g} deg), 320x240, seed {args.seed}")
    print(f"  {'lighting':<9}{'found':>7}{'estimate err mm (med/p95/max)':>32}{'deg (med/max)':>16}"
          f"{'homed: stands mm (med/max)':>29}{'deg (max)':>11}{'drives (max)':>14}")
    figures: dict[str, object] = {}
    worst_pos = worst_deg = 0.0
    for lighting, r in rows.items():
        if not r["pos0"]:
            print(f"  {lighting:<9}{0:>7}")
            continue
        p0, d0, st, sd = stats(r["pos0"]), stats(r["deg0"]), stats(r["stand"]), stats(r["stand_deg"])
        found = n - failed.get(lighting, 0)
        print(f"  {lighting:<9}{found:>4}/{n:<2}{1e3 * p0['median']:>14.1f} /{1e3 * p0['p95']:>5.1f} "
              f"/{1e3 * p0['max']:>5.1f}"
              f"{d0['median']:>9.2f} /{d0['max']:>5.2f}{1e3 * st['median']:>17.1f} /{1e3 * st['max']:>5.1f}"
              f"{sd['max']:>11.2f}{max(r['steps']):>14.0f}")
        worst_pos, worst_deg = max(worst_pos, st["max"]), max(worst_deg, sd["max"])
        figures[lighting] = {"found": found, "of": n, "estimate_m": p0, "estimate_deg": d0, "stands_m": st,
                             "stands_deg": sd}
    ms_home, ms_rec = 1e3 * float(np.median(t_home)), 1e3 * float(np.median(t_rec))
    print(f"  cost: {ms_home:.2f} ms per estimate, one recognition among {len(SPOTS)} sites {ms_rec:.2f} ms "
          f"(ratio {ms_home / ms_rec:.2f}, same run)")
    ok = worst_pos <= TARGET_M and worst_deg <= TARGET_DEG
    print(f"  [{'met' if ok else 'MISSED'}] homed, every robot within {100 * TARGET_M:.0f} cm and "
          f"{TARGET_DEG:.0f} deg of the learned pose: worst {1e3 * worst_pos:.1f} mm, {worst_deg:.2f} deg")
    lost = sum(failed.values())
    total = n * len(LIGHTINGS)
    print(f"  homing started from {total - lost} of {total} arrivals; the site's templates did not match at "
          f"{len(unmatched)}" + ("" if not unmatched else
                                 f" (their heading errors {min(abs(math.degrees(p.theta)) for p in unmatched):.1f}"
                                 f"-{max(abs(math.degrees(p.theta)) for p in unmatched):.1f} deg, position "
                                 f"{100 * min(math.hypot(p.x, p.y) for p in unmatched):.1f}-"
                                 f"{100 * max(math.hypot(p.x, p.y) for p in unmatched):.1f} cm)")
          + f", and lost them while homing at {lost - len(unmatched)}")
    print(f"  (whole run {time.perf_counter() - start:.0f} s)")
    if args.json:
        figures["cost_ms"] = {"estimate": ms_home, "recognition": ms_rec}
        print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
