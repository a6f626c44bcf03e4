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
import math
import os
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from robot.sites.adapt import AdaptPolicy, adapt  # noqa: E402
from robot.sites.correlation import best_match  # noqa: E402
from robot.sites.features import FEATURES, Features  # noqa: E402
from robot.sites.learning import learn  # noqa: E402
from robot.sites.model import SitesMap  # noqa: E402
from robot.sites.recognition import DEFAULT_FEATURES, METHODS, Method, Params, Recognizer, Rule  # noqa: E402
from robot.sites.store import read_grey  # noqa: E402
from swarm.core.geometry import Pose2  # noqa: E402
from swarm.sim.auto_exposure import AutoExposure  # noqa: E402
from swarm.sim.ceilings import (  # noqa: E402
    HALL_SPOTS,
    HALL_UNKNOWN,
    SPOTS,
    UNKNOWN,
    LightState,
    SiteViews,
    default_site_views,
)
from swarm.sim.lighting import LIGHTINGS, PAPER_LIGHTINGS  # noqa: E402

SIGMA_XY = 0.024  # m: the paper's self-positioning accuracy
SIGMA_THETA = math.radians(1.3)
SIZE = (320, 240)
PAPER_S_4 = 2.8  # s, one site among 4 with 3 templates each (the paper's implementation of S)
PAPER_S_20 = 16.0
SHARED = ROOT.parent / "shared" / "data" / "sites"  # the independent renders, when present


@dataclass(frozen=True)
class Case:
    """A lighting case of the bench: its name, what it is, and how a query's frame is lit."""

    name: str
    description: str
    lighting: str
    auto_exposure: bool = False  # the camera's auto-exposure, settled (or a frame behind, ``lag``)
    failing: str = ""  # the tube nearest the site: "dark" or "flicker"
    daylight: tuple[float, float] = (1.0, 1.0)  # the time of day: the daylight's factor, drawn
    lamp_level: float = 1.0
    noise: float = 0.0  # extra sensor noise on the 320x240 query, grey levels (sigma): a noisier camera


NOISY = 3.5  # grey levels at 320x240: the independent renders' noise (3.3-4.3 measured), the sim's is about 1


CASES: tuple[Case, ...] = (
    *(Case(x.name, x.description, x.name) for x in LIGHTINGS if x.name in PAPER_LIGHTINGS),
    Case("C6", "lamps dimmed to 35 %, auto-exposure", "C6", True),
    Case("C7", "lamps off, morning sun (daylight x2.4), auto-exposure", "C7", True),
    Case("C8", "lamps off, dusk (daylight x0.3), auto-exposure", "C8", True),
    Case("tube", "C1, the tube nearest the site dark, auto-exposure", "C1", True, failing="dark"),
    Case("flick", "C1, that tube flickering, exposure metered a frame before", "C1", True, failing="flicker"),
    Case("day", "C2 through the day (daylight x0.4..1.6), lamps at 90 %, auto-exposure", "C2", True,
         daylight=(0.4, 1.6), lamp_level=0.9),
    Case("C3n", f"C3 through a noisier sensor (sigma {NOISY} grey levels at 320x240)", "C3", noise=NOISY),
    Case("C5n", f"C5 through a noisier sensor (sigma {NOISY} grey levels at 320x240)", "C5", noise=NOISY),
)


@dataclass
class Counts:
    recognised: int = 0
    wrong: int = 0
    rejected: int = 0
    unknown_accepted: int = 0
    unknown: int = 0
    wrong_cases: list[str] = field(default_factory=list)

    def add(self, truth: str | None, site: str | None) -> None:
        if truth is None:
            self.unknown += 1
            self.unknown_accepted += site is not None
        elif site == truth:
            self.recognised += 1
        elif site is None:
            self.rejected += 1
        else:
            self.wrong += 1
            self.wrong_cases.append(f"{truth}->{site}")

    def __iadd__(self, other: Counts) -> Counts:
        self.recognised += other.recognised
        self.wrong += other.wrong
        self.rejected += other.rejected
        self.unknown_accepted += other.unknown_accepted
        self.unknown += other.unknown
        self.wrong_cases += other.wrong_cases
        return self

    @property
    def asked(self) -> int:
        return self.recognised + self.wrong + self.rejected


def jitter(pose: Pose2, rng: np.random.Generator) -> Pose2:
    return Pose2(pose.x + rng.normal(0, SIGMA_XY), pose.y + rng.normal(0, SIGMA_XY),
                 pose.theta + rng.normal(0, SIGMA_THETA))


def learning_frames(views: SiteViews, spots: dict[str, Pose2], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """One self-positioned frame of each site under C1, as the paper (the camera's auto-exposure
    settled, as a robot learns)."""
    return {name: views.render(jitter(pose, rng), "C1", SIZE, auto_exposure=AutoExposure())
            for name, pose in spots.items()}


def learn_map(frames: dict[str, np.ndarray], features: Features = DEFAULT_FEATURES) -> SitesMap:
    m = SitesMap()
    for name, frame in frames.items():
        m = learn(m, name, frame, n=3, k=64, shift=32, learned_at="bench", features=features).map
    return m


def nearest_lamp(views: SiteViews, pose: Pose2) -> int:
    lamps = views.scene.lamps
    return min(range(len(lamps)), key=lambda i: math.hypot(lamps[i].x - pose.x, lamps[i].y - pose.y))


def query(views: SiteViews, case: Case, pose: Pose2, rng: np.random.Generator) -> np.ndarray:
    """One frame of ``case`` at a self-positioning near ``pose``."""
    failing = nearest_lamp(views, pose) if case.failing else -1
    day = float(rng.uniform(*case.daylight))
    state = LightState(case.lighting, lamp_level=case.lamp_level, daylight=day, failing=failing,
                       failing_level=0.0 if case.failing == "dark" else 1.0)
    at = jitter(pose, rng)
    if case.failing == "flicker":  # the tube strikes or not; the camera metered a frame of the other state
        lit = bool(rng.random() < 0.5)
        ae = AutoExposure()
        views.render(at, replace(state, failing_level=0.0 if lit else 1.0), SIZE, auto_exposure=ae)
        return views.render(at, replace(state, failing_level=1.0 if lit else 0.0), SIZE, auto_exposure=ae,
                            settle=False)
    frame = views.render(at, state, SIZE, auto_exposure=AutoExposure() if case.auto_exposure else None)
    if case.noise <= 0.0:
        return frame
    noisy = frame.astype(np.float32) + rng.normal(0.0, case.noise, frame.shape).astype(np.float32)
    out: np.ndarray = np.clip(noisy + 0.5, 0, 255).astype(np.uint8)
    return out


Query = tuple[str, str | None, np.ndarray]  # case, the true site (None: an unknown place), the frame


def queries(views: SiteViews, repeats: int, rng: np.random.Generator, spots: dict[str, Pose2] = SPOTS,
            unknown: dict[str, Pose2] = UNKNOWN) -> list[Query]:
    out: list[Query] = []
    for case in CASES:
        for name, pose in spots.items():
            out += [(case.name, name, query(views, case, pose, rng)) for _ in range(repeats)]
        for pose in unknown.values():
            out += [(case.name, None, query(views, case, pose, rng)) for _ in range(2)]
    return out


def hall_table(seed: int, repeats: int, rng: np.random.Generator) -> dict[str, dict[str, Counts]]:
    """The hall of repeated tubes (swarm.sim.ceilings.HALL_SPOTS: tubes that all but vanish when
    off, sites told apart by one small detail, unknown places under the same tubes): S2, strict
    rule, by kind of features; and the paper's rule on the default."""
    views = default_site_views(seed, hall=True)
    frames = learning_frames(views, HALL_SPOTS, rng)
    qs = queries(views, repeats, rng, HALL_SPOTS, HALL_UNKNOWN)
    out: dict[str, dict[str, Counts]] = {}
    runs: list[tuple[str, Rule, Features]] = [(f, "strict", f) for f in FEATURES]
    runs.append((f"{DEFAULT_FEATURES}, paper", "paper", DEFAULT_FEATURES))
    for label, rule, features in runs:
        rec = Recognizer(learn_map(frames, features), Params(rule=rule, features=features))
        for case, truth, image in qs:
            out.setdefault(label, {}).setdefault(case, Counts()).add(truth, rec.recognize(image).site)
    return out


Key = tuple[str, str, str, str]  # rule, method, features, case


def table_one(frames: dict[str, np.ndarray], qs: list[Query]) -> dict[Key, Counts]:
    """Every query under F, S, S2 and both rules (the default features), and S2 under every other
    kind of features (the map learned with it): the alternatives measured."""
    out: dict[Key, Counts] = {}
    maps = {f: learn_map(frames, f) for f in FEATURES}
    runs: list[tuple[Rule, Method, Features]] = [(rule, method, DEFAULT_FEATURES) for rule in ("strict", "paper")
                                                 for method in METHODS]
    runs += [("strict", "S2", f) for f in FEATURES if f != DEFAULT_FEATURES]
    runs += [("paper", "S2", f) for f in FEATURES if f != DEFAULT_FEATURES]
    for rule, method, features in runs:
        rec = Recognizer(maps[features], Params(method=method, rule=rule, features=features))
        for case, truth, image in qs:
            out.setdefault((rule, method, features, case), Counts()).add(truth, rec.recognize(image).site)
    return out


def adapting(m: SitesMap, views: SiteViews, rounds: int, rng: np.random.Generator
             ) -> tuple[dict[str, Counts], dict[str, int]]:
    """A robot touring the sites while the lighting changes, learning references on its own
    (robot.sites.adapt): per case, the answers of the strict rule; and each site's references."""
    counts: dict[str, Counts] = {}
    params = Params()
    policy = AdaptPolicy()
    rec = Recognizer(m, params)
    for _ in range(rounds):
        for case in CASES:
            for name, pose in SPOTS.items():
                image = query(views, case, pose, rng)
                result = rec.recognize(image)
                counts.setdefault(case.name, Counts()).add(name, result.site)
                added = adapt(rec.map, result, image, policy, shift=32, learned_at="bench")
                if added is not None:
                    rec = Recognizer(added.map, params)
            for pose in UNKNOWN.values():
                image = query(views, case, pose, rng)
                result = rec.recognize(image)
                counts[case.name].add(None, result.site)
    return counts, {name: len(site.references) for name, site in rec.map.sites.items()}


def independent(features: Features = "grey") -> dict[str, Counts] | None:
    """The independent renders of ../shared/data/sites (their README): each site learned from
    reference/{site}.png, every img/*.png recognised (S2, strict rule, defaults); per lighting."""
    if not (SHARED / "truth.jsonl").is_file():
        return None
    meta = json.loads((SHARED / "meta.json").read_text())
    m = SitesMap()
    for name in meta["sites"]:
        m = learn(m, name, read_grey(SHARED / meta["reference"][name]), n=3, k=64, shift=32, learned_at="bench",
                  features=features).map
    rec = Recognizer(m, Params(features=features))
    out: dict[str, Counts] = {}
    for line in (SHARED / "truth.jsonl").read_text().splitlines():
        t = json.loads(line)
        out.setdefault(t["lighting"], Counts()).add(t["site"], rec.recognize(read_grey(SHARED / t["image"])).site)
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
    m20 = learn_map(learning_frames(views, spots, rng))
    images = [views.render(jitter(pose, rng), "C1", SIZE) for pose in list(spots.values())[:10]]
    out: dict[str, Any] = {"unit_ms": unit_ms(images[0])}
    for n in SITE_COUNTS:
        m = SitesMap(m20.width, m20.height, dict(list(m20.sites.items())[:n]))
        for method in METHODS:
            out[f"{method}_{n}_ms"] = median_ms(Recognizer(m, Params(method=method)), images)
        out[f"S2flat_{n}_ms"] = median_ms(Recognizer(m, Params(method="S2", pyramid=False)), images)
        out[f"S2grey_{n}_ms"] = median_ms(Recognizer(m, Params(method="S2", features="grey")), images)
        out[f"gain_{n}"] = out[f"S_{n}_ms"] / out[f"S2_{n}_ms"]
    out["paper_gain"] = SIZE[0] * SIZE[1] / 32**2
    return out


SITE_COUNTS = (4, 8, 20)


def cell(x: Counts) -> str:
    return f"{x.recognised:>3}/{x.wrong:>2}/{x.rejected:>3} unk {x.unknown_accepted:>2}/{x.unknown:<3}"


def total_cell(t: Counts) -> str:
    return f"{100 * t.recognised / max(t.asked, 1):5.1f}% ok {t.wrong:>2} wrong unk {t.unknown_accepted:>2}"


def print_table(title: str, columns: list[tuple[str, dict[str, Counts]]], rows: Sequence[str]) -> None:
    print(f"\n{title}")
    print(f"{'':6}" + "".join(f"{name:>28}" for name, _ in columns))
    for row in rows:
        print(f"{row:6}" + "".join(f"{cell(col[row]):>28}" for _, col in columns))
    for label, subset in (("old", [r for r in rows if r in PAPER_LIGHTINGS]),
                          ("new", [r for r in rows if r not in PAPER_LIGHTINGS]), ("all", list(rows))):
        if not subset or (label != "all" and len(subset) == len(rows)):
            continue
        totals = []
        for _, col in columns:
            t = Counts()
            for r in subset:
                t += col[r]
            totals.append(t)
        print(f"{label:6}" + "".join(f"{total_cell(t):>28}" for t in totals))


def print_report(t1: dict[Key, Counts], c: dict[str, Any], adapted: tuple[dict[str, Counts], dict[str, int]],
                 indep: dict[Features, dict[str, Counts] | None], hall: dict[str, dict[str, Counts]],
                 meta: dict[str, Any], repeats: int) -> None:
    n_sites = len(SPOTS)
    print(f"Table I on simulated sites: {n_sites} sites x {repeats} self-positionings per lighting case, "
          f"{len(UNKNOWN)} unknown places x 2; 320x240, T 0.6, D 32, 3 templates of 64 px; learned under C1")
    print("cells: recognised / wrong / rejected of the sites' queries; unknown places accepted / asked")
    for case in CASES:
        print(f"  {case.name:6}{case.description}")
    rows = [case.name for case in CASES]

    def col(rule: str, method: str, features: str) -> dict[str, Counts]:
        return {r: t1[(rule, method, features, r)] for r in rows}

    for rule in ("strict", "paper"):
        title = "the project's strict rule" if rule == "strict" else "the paper's rule (mean of non-NIL scores)"
        print_table(f"{title}, features {DEFAULT_FEATURES}",
                    [(m, col(rule, m, DEFAULT_FEATURES)) for m in METHODS], rows)
    for rule in ("strict", "paper"):
        print_table(f"S2 under the {rule} rule, by what is correlated (robot.sites.features)",
                    [(f, col(rule, "S2", f)) for f in FEATURES], rows)
    print_table(f"the hall of repeated tubes ({len(HALL_SPOTS)} sites x {repeats}, {len(HALL_UNKNOWN)} unknown places "
                f"x 2 per case; S2 under the strict rule by features, and the paper's rule)",
                list(hall.items()), rows)
    counts, refs = adapted
    print_table(f"S2, strict, learning references on its own (robot.sites.adapt): {ADAPT_ROUNDS} tours, "
                f"each through every case in turn", [("adapting", counts)], rows)
    print("references per site at the end: " + ", ".join(f"{k} {v}" for k, v in refs.items()))
    for features, table in indep.items():
        if table is None:
            print(f"\nindependent data: {SHARED} is absent, skipped")
            break
        print_table(f"independent data (reads {SHARED.relative_to(ROOT.parent)}, its README's scoring: learned "
                    f"from reference/, S2 strict, features {features})",
                    [(features, table)], sorted(table))
    u = c["unit_ms"]
    print(f"\ncost per recognition, one core (baseline: one 64x64 template over the 320x240 image = "
          f"{u:.3f} ms, the paper's t = 0.2 s)")
    print(f"{'sites':>6}{'F ms':>9}{'S ms':>9}{'S2 ms':>9}{'S2 in t':>9}{'S / S2':>8}{'S2 1-level':>12}"
          f"{'S2 grey':>9}{'paper (S)':>11}")
    for n in SITE_COUNTS:
        paper = {4: f"{PAPER_S_4:.1f}s", 20: f"{PAPER_S_20:.1f}s"}.get(n, "")
        print(f"{n:>6}{c[f'F_{n}_ms']:>9.2f}{c[f'S_{n}_ms']:>9.2f}{c[f'S2_{n}_ms']:>9.2f}"
              f"{c[f'S2_{n}_ms'] / u:>9.1f}{c[f'gain_{n}']:>7.1f}x{c[f'S2flat_{n}_ms']:>12.2f}"
              f"{c[f'S2grey_{n}_ms']:>9.2f}{paper:>11}")
    print(f"S2: coarse to fine (half resolution, then +-2 px at full), features {DEFAULT_FEATURES}; S2 1-level: "
          "the +-D window at full resolution; S2 grey: on the grey image")
    print(f"S-to-S2 gain among 8 sites: {c['gain_8']:.1f}x measured; the paper's estimate NM/D^2 = "
          f"{c['paper_gain']:.0f}x (direct correlation; OpenCV's DFT makes S cheaper than K^2 per placement)")
    print(f"\n{meta['seconds']:.0f} s; OpenCV {meta['opencv']} on {meta['cv_threads']} thread(s), {meta['cpus']} CPUs, "
          f"seed {meta['seed']}")


ADAPT_ROUNDS = 2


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
