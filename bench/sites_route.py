"""Benchmark of goto-site over the topological map (robot.site_route): robots sent along routes of five
sites through look-alikes, in the light simulation of ``swarm.sim.site_drive``.

Map: the demo's (``swarm.sim.demo_sites``: the sim's eight sites learned at their poses, go-towards
edges around the arena's walls both ways: s1 s5 s2 s8 s4 s6 s3 s7). Routes: from every site to the
site four edges on around the ring, each way (16 routes of 5 sites), under C1, C2 and C4; every
route passes or ends at a look-alike (s1/s4 and s2/s3 share their fixtures but one detail). Each
route starts from a self-positioning near the start (sigma 2 cm, 1.5 deg) and its odometry is off by
a seeded slip within +-3 % (the true motion longer or shorter than the wheels say). Per lighting:
routes done, sites homed at, wrong turns (a site recognised that the edge did not lead to, then
replanned), wrong sites (a homing where the robot truly stands at another site: target 0), the true
homing error at every site and at the goal (target: within 2 cm and 2 deg), and the robot's time
per route.

    .venv/bin/python bench/sites_route.py [--seed 0] [--json]     # about a minute
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from robot.site_route import RouteParams  # noqa: E402
from robot.sites import store  # noqa: E402
from robot.sites.recognition import Params, Recognizer  # noqa: E402
from swarm.core.geometry import Pose2  # noqa: E402
from swarm.sim.ceilings import SPOTS, default_site_views  # noqa: E402
from swarm.sim.demo_sites import RING, learn_demo_sites  # noqa: E402
from swarm.sim.site_drive import drive_route  # noqa: E402

LIGHTINGS = ("C1", "C2", "C4")
HOPS = 4
TARGET_M, TARGET_DEG = 0.02, 2.0


def routes() -> list[tuple[str, str]]:
    n = len(RING)
    return [(RING[i], RING[(i + step) % n]) for i in range(n) for step in (HOPS, -HOPS)]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seed", type=int, default=0, help="seed of the starts and slips (default 0)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    start_wall = time.perf_counter()
    cv2.setNumThreads(1)
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory(prefix="bench-sites-route-") as tmp:
        learn_demo_sites(Path(tmp) / "map", args.seed, cache=Path(tmp) / "cache")
        sites_map = store.load(Path(tmp) / "map")
    views = default_site_views(args.seed)
    rec = Recognizer(sites_map, Params())
    figures: dict[str, dict[str, object]] = {}
    print(f"goto-site benchmark: the demo map's 8 sites, {len(routes())} routes of {HOPS + 1} sites per lighting "
          f"(start sigma 2 cm, 1.5 deg; odometry slip within +-3 %), seed {args.seed}")
    print(f"  {'lighting':<9}{'done':>8}{'homed':>7}{'wrong turns':>13}{'wrong sites':>13}"
          f"{'homing err mm (med/max)':>25}{'deg max':>9}{'goal mm max':>13}{'s per route':>13}")
    worst_goal_m = worst_deg = 0.0
    wrong_sites_total = wrong_turns_total = 0
    for lighting in LIGHTINGS:
        done = homed = wrong_turns = wrong_sites = 0
        errs_m: list[float] = []
        errs_deg: list[float] = []
        goal_m: list[float] = []
        seconds: list[float] = []
        failures: list[str] = []
        for start, goal in routes():
            offset = Pose2(rng.normal(0, 0.02), rng.normal(0, 0.02), math.radians(rng.normal(0, 1.5)))
            run = drive_route(sites_map, views, rec, SPOTS, start, goal, start_offset=offset,
                              slip=float(rng.uniform(-0.03, 0.03)), lighting=lighting, params=RouteParams())
            done += run.route.phase == "done"
            if run.route.phase != "done":
                failures.append(f"{start}->{goal}: {run.route.why}")
            wrong_turns += sum("replanning" in line for line in run.log)
            for _site, err_m, err_deg in run.homings:
                homed += 1
                if err_m > 0.3:  # homed "at" a site while standing at another one
                    wrong_sites += 1
                    continue
                errs_m.append(err_m)
                errs_deg.append(err_deg)
            if run.route.phase == "done":
                goal_m.append(run.homings[-1][1])
                seconds.append(run.seconds)
        med = 1e3 * float(np.median(errs_m)) if errs_m else math.nan
        per_route = float(np.median(seconds)) if seconds else math.nan
        mx = 1e3 * max(errs_m, default=math.nan)
        print(f"  {lighting:<9}{done:>4}/{len(routes()):<3}{homed:>7}{wrong_turns:>13}{wrong_sites:>13}"
              f"{med:>16.1f} /{mx:>6.1f}{max(errs_deg, default=math.nan):>9.2f}"
              f"{1e3 * max(goal_m, default=math.nan):>13.1f}{per_route:>13.0f}")
        for f in failures:
            print(f"      not done: {f}")
        worst_goal_m = max(worst_goal_m, max(goal_m, default=0.0))
        worst_deg = max(worst_deg, max(errs_deg, default=0.0))
        wrong_sites_total += wrong_sites
        wrong_turns_total += wrong_turns
        figures[lighting] = {"done": done, "routes": len(routes()), "homed": homed, "wrong_turns": wrong_turns,
                             "wrong_sites": wrong_sites, "homing_err_mm": {"median": med, "max": mx},
                             "homing_err_deg_max": max(errs_deg, default=math.nan),
                             "goal_err_mm_max": 1e3 * max(goal_m, default=math.nan),
                             "seconds_median": per_route,
                             "failures": failures}
    print("  targets")
    print(f"    [{'met' if wrong_sites_total == 0 else 'MISSED'}] no wrong site: {wrong_sites_total}"
          f" (wrong turns, each replanned: {wrong_turns_total})")
    ok = worst_goal_m <= TARGET_M and worst_deg <= TARGET_DEG
    print(f"    [{'met' if ok else 'MISSED'}] homed within {100 * TARGET_M:.0f} cm and {TARGET_DEG:.0f} deg at every "
          f"site: worst at a goal {1e3 * worst_goal_m:.1f} mm, worst heading {worst_deg:.2f} deg")
    print(f"  (whole run {time.perf_counter() - start_wall:.0f} s)")
    if args.json:
        print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
