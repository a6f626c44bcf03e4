"""The scoring of bench/sites.py: each query's answer tallied against its truth, per method, rule, features and case.

Tables: Table I on the sim's sites (``table_one``), the hall of repeated tubes (``hall_table``), a
robot learning references on its own (``adapting``), and the independent renders of
../shared/data/sites when present (``independent``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from bench.sites_bench.cases import CASES, Query, learn_map, learning_frames, queries, query
from robot.sites.adapt import AdaptPolicy, adapt
from robot.sites.features import FEATURES, Features
from robot.sites.learning import learn
from robot.sites.model import SitesMap
from robot.sites.recognition import DEFAULT_FEATURES, METHODS, Method, Params, Recognizer, Rule
from robot.sites.store import read_grey
from swarm.sim.ceilings import HALL_SPOTS, HALL_UNKNOWN, SPOTS, UNKNOWN, SiteViews, default_site_views

ROOT = Path(__file__).resolve().parents[2]
SHARED = ROOT.parent / "shared" / "data" / "sites"  # the independent renders, when present
ADAPT_ROUNDS = 2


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
