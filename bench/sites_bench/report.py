"""The report of bench/sites.py: the tables of answers against truth (per case, method, rule, features), the costs."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from bench.sites_bench.cases import CASES
from bench.sites_bench.costs import PAPER_S_4, PAPER_S_20, SITE_COUNTS
from bench.sites_bench.scoring import ADAPT_ROUNDS, ROOT, SHARED, Counts, Key
from robot.sites.features import FEATURES, Features
from robot.sites.recognition import DEFAULT_FEATURES, METHODS
from swarm.sim.ceilings import HALL_SPOTS, HALL_UNKNOWN, SPOTS, UNKNOWN
from swarm.sim.lighting import PAPER_LIGHTINGS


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
