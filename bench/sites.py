"""Benchmark of place recognition (robot.sites): the paper's Table I on simulated sites, and costs.

Sites: the sim's eight default sites (swarm.sim.ceilings: s1..s8 near the walls, outside the
beacon's area, two pairs of look-alikes), learned once under C1 from one self-positioned frame
each, as in the paper (the camera's auto-exposure settled). Queries: every site ``--repeats``
times (4, as the paper) under each lighting case (``CASES``: the paper's C1..C5 at a fixed
exposure; lamps dimmed, morning sun, dusk, a dark tube over the site, that tube flickering, and
the daylight through the day, with auto-exposure), each from a new self-positioning with the
paper's accuracy (sigma 2.4 cm in position, 1.3 deg in heading), plus unknown places (decoys
with the look-alikes' fixtures, places 0.5 m from a site, a site's place at another heading,
under the beacon) that must give no site. Frames are rendered at 640x480 and reduced to
320x240 (the paper's size; the robot daemon does the same). Every query runs with F, S and S2
under the project's strict rule and the paper's rule (mean of the non-NIL template scores) on
the default features, and with S2 on every kind of features (robot.sites.features, the map
learned with each): the alternatives the default was chosen among. Then a robot touring every
case twice while learning references on its own (robot.sites.adapt), and, when present, the
independent renders of ../shared/data/sites scored as their README says (skipped otherwise), and
the sim's second building: a hall of repeated tubes (swarm.sim.ceilings.HALL_SPOTS), as those
renders' halls and labs.

Costs (one core: OpenCV on one thread): time per recognition among 4, 8 and 20 sites with 3
templates each (20 sites learned at seeded poses over the ceiling), beside the paper's 2.8 s
and 16 s, and S's time over S2's beside the paper's estimate NM/D^2. The same-run baseline is
one template correlated over the whole image (one cv2.matchTemplate of 64x64 over 320x240, the
paper's unit cost "t" of 0.2 s); times are also given in that unit, so a busy machine shows.

    .venv/bin/python bench/sites.py [--repeats 4] [--seed 0] [--json] [--threads 1]   # about 10 min
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.sites_bench.cases import learn_map, learning_frames, queries  # noqa: E402
from bench.sites_bench.costs import costs  # noqa: E402
from bench.sites_bench.report import print_report  # noqa: E402
from bench.sites_bench.scoring import ADAPT_ROUNDS, adapting, hall_table, independent, table_one  # noqa: E402
from robot.sites.recognition import DEFAULT_FEATURES  # noqa: E402
from swarm.sim.ceilings import SPOTS, default_site_views  # noqa: E402


def main(*, repeats: int, seed: int, as_json: bool, threads: int) -> int:
    start = time.perf_counter()
    cv2.setNumThreads(threads)
    rng = np.random.default_rng(seed)
    views = default_site_views(seed)
    frames = learning_frames(views, SPOTS, rng)
    t1 = table_one(frames, queries(views, repeats, rng))
    adapted = adapting(learn_map(frames), views, ADAPT_ROUNDS, rng)
    hall = hall_table(seed, repeats, rng)
    indep = {f: independent(f) for f in (DEFAULT_FEATURES,)}
    c = costs(views, rng)
    meta = {"opencv": cv2.__version__, "cv_threads": cv2.getNumThreads(), "cpus": os.cpu_count(), "seed": seed,
            "seconds": time.perf_counter() - start}
    if as_json:
        print(json.dumps({"table1": {"/".join(k): vars(x) for k, x in t1.items()},
                          "adapting": {k: vars(x) for k, x in adapted[0].items()}, "references": adapted[1],
                          "independent": {f: None if t is None else {k: vars(x) for k, x in t.items()}
                                          for f, t in indep.items()},
                          "hall": {label: {k: vars(x) for k, x in t.items()} for label, t in hall.items()},
                          "costs": c, "meta": meta}, indent=1))
    else:
        print_report(t1, c, adapted, indep, hall, meta, repeats)
    strict = [x for (r, mt, f, _), x in t1.items() if r == "strict" and mt == "S2" and f == DEFAULT_FEATURES]
    strict += list(hall[DEFAULT_FEATURES].values())
    ok = sum(x.recognised for x in strict) / sum(x.asked for x in strict)
    held = (all(x.wrong == 0 and x.unknown_accepted == 0 for x in strict) and ok >= 0.9
            and c["S2_8_ms"] <= 8.0 and c["gain_8"] >= 5.0)
    print(f"targets (S2, strict, every case): no wrong site, no unknown accepted, >= 90 % recognised, <= 8 ms "
          f"among 8, >= 5x faster than S: {'held' if held else 'NOT held'}", file=sys.stderr)
    return 0


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--repeats", type=int, default=4, help="self-positionings per site and lighting (default 4)")
    parser.add_argument("--seed", type=int, default=0, help="seeds the ceiling, the poses and the noise (default 0)")
    parser.add_argument("--threads", type=int, default=1, help="OpenCV threads (default 1: one core, the target's)")
    parser.add_argument("--json", action="store_true", help="the figures as JSON")
    args = parser.parse_args(argv)
    if args.repeats < 1 or args.threads < 1:
        parser.error("--repeats and --threads must be >= 1")
    return args


if __name__ == "__main__":
    a = parse_args()
    sys.exit(main(repeats=a.repeats, seed=a.seed, as_json=a.json, threads=a.threads))
