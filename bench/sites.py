"""Benchmark of place recognition (robot.sites): the paper's Table I on simulated sites, and costs.

Sites: the sim's eight default sites (swarm.sim.ceilings: s1..s8 near the walls, outside the
beacon's area, two pairs of look-alikes), learned once under C1 from one self-positioned frame
each, as in the paper. Queries: every site ``--repeats`` times (4, as the paper) under each of
the five lighting configurations C1..C5, each from a new self-positioning with the paper's
accuracy (sigma 2.4 cm in position, 1.3 deg in heading), plus unknown places (decoys with the
look-alikes' fixtures, places 0.5 m from a site, a site's place at another heading, under the
beacon) that must give no site. Frames are rendered at 640x480 and reduced to 320x240 (the
paper's size; the robot daemon does the same). Every query runs with F, S and S2, under the
project's strict rule and under the paper's rule (mean of the non-NIL template scores).

Costs (one core: OpenCV on one thread): time per recognition among 4 and among 20 sites with 3
templates each (20 sites learned at seeded poses over the ceiling), beside the paper's 2.8 s
and 16 s, and S's time over S2's beside the paper's estimate NM/D^2. The same-run baseline is
one template correlated over the whole image (one cv2.matchTemplate of 64x64 over 320x240, the
paper's unit cost "t" of 0.2 s); times are also given in that unit, so a busy machine shows.

    .venv/bin/python bench/sites.py [--repeats 4] [--seed 0] [--json] [--threads 1]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from robot.sites.correlation import best_match  # noqa: E402
from robot.sites.learning import learn  # noqa: E402
from robot.sites.model import SitesMap  # noqa: E402
from robot.sites.recognition import METHODS, Params, Recognizer, Rule  # noqa: E402
from swarm.geometry import Pose2  # noqa: E402
from swarm.sim.ceilings import LIGHTINGS, SPOTS, UNKNOWN, SiteViews, default_site_views  # noqa: E402

SIGMA_XY = 0.024  # m: the paper's self-positioning accuracy
SIGMA_THETA = math.radians(1.3)
SIZE = (320, 240)
PAPER_S_4 = 2.8  # s, one site among 4 with 3 templates each (the paper's implementation of S)
PAPER_S_20 = 16.0


@dataclass
class Counts:
    recognised: int = 0
    wrong: int = 0
    rejected: int = 0
    unknown_accepted: int = 0
    unknown: int = 0
    wrong_cases: list[str] = field(default_factory=list)


def jitter(pose: Pose2, rng: np.random.Generator) -> Pose2:
    return Pose2(pose.x + rng.normal(0, SIGMA_XY), pose.y + rng.normal(0, SIGMA_XY),
                 pose.theta + rng.normal(0, SIGMA_THETA))


def learn_map(views: SiteViews, spots: dict[str, Pose2], rng: np.random.Generator) -> SitesMap:
    m = SitesMap()
    for name, pose in spots.items():
        m = learn(m, name, views.render(jitter(pose, rng), "C1", SIZE), n=3, k=64, shift=32,
                  learned_at="bench").map
    return m


def table_one(views: SiteViews, m: SitesMap, repeats: int, rng: np.random.Generator
              ) -> dict[tuple[Rule, str, str], Counts]:
    queries: list[tuple[str, str | None, np.ndarray]] = []
    for light in LIGHTINGS:
        for name, pose in SPOTS.items():
            queries += [(light.name, name, views.render(jitter(pose, rng), light.name, SIZE)) for _ in range(repeats)]
        for pose in UNKNOWN.values():
            queries += [(light.name, None, views.render(jitter(pose, rng), light.name, SIZE)) for _ in range(2)]
    out: dict[tuple[Rule, str, str], Counts] = {}
    for rule in ("strict", "paper"):
        for method in METHODS:
            rec = Recognizer(m, Params(method=method, rule=rule))
            for light, truth, image in queries:
                c = out.setdefault((rule, method, light), Counts())
                site = rec.recognize(image).site
                if truth is None:
                    c.unknown += 1
                    c.unknown_accepted += site is not None
                elif site == truth:
                    c.recognised += 1
                elif site is None:
                    c.rejected += 1
                else:
                    c.wrong += 1
                    c.wrong_cases.append(f"{truth}->{site}")
    return out


def median_ms(rec: Recognizer, images: list[np.ndarray], rounds: int = 3) -> float:
    rec.recognize(images[0])
    times = []
    for _ in range(rounds):
        for image in images:
            start = time.perf_counter()
            rec.recognize(image)
            times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def unit_ms(image: np.ndarray, rounds: int = 30) -> float:
    """The same-run baseline: one 64x64 template correlated over the whole 320x240 image."""
    patch = np.ascontiguousarray(image[88:152, 128:192])
    best_match(image, patch)
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        best_match(image, patch)
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def costs(views: SiteViews, rng: np.random.Generator) -> dict[str, Any]:
    # 20 places over the ceiling, seeded, headings free: a site each
    spots = {f"c{i:02d}": Pose2(float(rng.uniform(-1.0, 4.0)), float(rng.uniform(-1.0, 4.0)),
                                float(rng.uniform(-math.pi, math.pi))) for i in range(20)}
    m20 = learn_map(views, spots, rng)
    m4 = SitesMap(m20.width, m20.height, dict(list(m20.sites.items())[:4]))
    images = [views.render(jitter(pose, rng), "C1", SIZE) for pose in list(spots.values())[:10]]
    out: dict[str, Any] = {"unit_ms": unit_ms(images[0])}
    for n, m in ((4, m4), (20, m20)):
        for method in METHODS:
            out[f"{method}_{n}_ms"] = median_ms(Recognizer(m, Params(method=method)), images)
        out[f"S2flat_{n}_ms"] = median_ms(Recognizer(m, Params(method="S2", pyramid=False)), images)
    out["gain_20"] = out["S_20_ms"] / out["S2_20_ms"]
    out["gain_4"] = out["S_4_ms"] / out["S2_4_ms"]
    out["paper_gain"] = SIZE[0] * SIZE[1] / 32**2
    return out


def print_report(t1: dict[tuple[Rule, str, str], Counts], c: dict[str, Any], meta: dict[str, Any],
                 repeats: int) -> None:
    n_sites = len(SPOTS)
    print(f"Table I on simulated sites: {n_sites} sites x {repeats} self-positionings per lighting, "
          f"{len(UNKNOWN)} unknown places x 2; 320x240, T 0.6, D 32, 3 templates of 64 px")
    print("cells: recognised / wrong / rejected of the sites' queries; unknown places accepted / asked")
    for rule in ("strict", "paper"):
        title = "the project's strict rule" if rule == "strict" else "the paper's rule (mean of non-NIL scores)"
        print(f"\n{title}")
        print(f"{'':4}" + "".join(f"{m:>26}" for m in METHODS))
        totals = {m: Counts() for m in METHODS}
        for light in LIGHTINGS:
            cells = []
            for m in METHODS:
                x = t1[(rule, m, light.name)]
                t = totals[m]
                t.recognised += x.recognised
                t.wrong += x.wrong
                t.rejected += x.rejected
                t.unknown_accepted += x.unknown_accepted
                t.unknown += x.unknown
                cells.append(f"{x.recognised:>3}/{x.wrong:>2}/{x.rejected:>3}  "
                             f"unk {x.unknown_accepted:>2}/{x.unknown:<3}")
            print(f"{light.name:4}" + "".join(f"{cell:>26}" for cell in cells))
        cells = []
        for m in METHODS:
            t = totals[m]
            asked = t.recognised + t.wrong + t.rejected
            cells.append(f"{100 * t.recognised / asked:5.1f}% ok {t.wrong:>2} wrong unk {t.unknown_accepted:>2}")
        print(f"{'all':4}" + "".join(f"{cell:>26}" for cell in cells))
    u = c["unit_ms"]
    print(f"\ncost per recognition, one core (baseline: one 64x64 template over the 320x240 image = "
          f"{u:.3f} ms, the paper's t = 0.2 s)")
    print(f"{'sites':>6}{'F ms':>9}{'S ms':>9}{'S2 ms':>9}{'S2 in t':>9}{'S / S2':>8}{'S2 1-level':>12}"
          f"{'S / it':>8}{'paper (S)':>11}")
    for n, paper in ((4, PAPER_S_4), (20, PAPER_S_20)):
        flat = c[f"S2flat_{n}_ms"]
        print(f"{n:>6}{c[f'F_{n}_ms']:>9.2f}{c[f'S_{n}_ms']:>9.2f}{c[f'S2_{n}_ms']:>9.2f}"
              f"{c[f'S2_{n}_ms'] / u:>9.1f}{c[f'gain_{n}']:>7.1f}x{flat:>12.2f}{c[f'S_{n}_ms'] / flat:>7.1f}x"
              f"{paper:>10.1f}s")
    print("S2: coarse to fine (half resolution, then +-2 px at full); S2 1-level: the +-D window at full resolution")
    print(f"S-to-S2 gain among 20 sites: {c['gain_20']:.1f}x measured; the paper's estimate NM/D^2 = "
          f"{c['paper_gain']:.0f}x (direct correlation; OpenCV's DFT makes S cheaper than K^2 per placement)")
    print(f"\n{meta['seconds']:.0f} s; OpenCV {meta['opencv']} on {meta['cv_threads']} thread(s), {meta['cpus']} CPUs, "
          f"seed {meta['seed']}")


def main(*, repeats: int, seed: int, as_json: bool, threads: int) -> int:
    start = time.perf_counter()
    cv2.setNumThreads(threads)
    rng = np.random.default_rng(seed)
    views = default_site_views(seed)
    m = learn_map(views, SPOTS, rng)
    t1 = table_one(views, m, repeats, rng)
    c = costs(views, rng)
    meta = {"opencv": cv2.__version__, "cv_threads": cv2.getNumThreads(), "cpus": os.cpu_count(), "seed": seed,
            "seconds": time.perf_counter() - start}
    if as_json:
        print(json.dumps({"table1": {f"{r}/{mt}/{lt}": vars(x) for (r, mt, lt), x in t1.items()},
                          "costs": c, "meta": meta}, indent=1))
    else:
        print_report(t1, c, meta, repeats)
    strict = [x for (r, mt, _), x in t1.items() if r == "strict" and mt == "S2"]
    ok = sum(x.recognised for x in strict) / sum(x.recognised + x.wrong + x.rejected for x in strict)
    held = (all(x.wrong == 0 and x.unknown_accepted == 0 for x in strict) and ok >= 0.9
            and c["S2_20_ms"] <= 20.0 and c["gain_20"] >= 5.0)
    print(f"targets (S2, strict): no wrong site, no unknown accepted, >= 90 % recognised, <= 20 ms among 20, "
          f">= 5x faster than S: {'held' if held else 'NOT held'}", file=sys.stderr)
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
