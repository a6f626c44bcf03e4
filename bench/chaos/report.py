"""The chaos bench's table: median and max over runs of each fault's figures, targets, the cost of security."""

from __future__ import annotations

import statistics
from typing import Any


def med_max(values: list[float]) -> tuple[float, float]:
    return (statistics.median(values), max(values)) if values else (float("nan"), float("nan"))


FIGURES: dict[str, list[tuple[str, str, str, str]]] = {  # fault: (key, what, unit, target)
    "robot SIGKILL": [("restart_s", "kill -> restarted (new pid running)", "s", ""),
                      ("fresh_s", "kill -> its global pose fresh (< 0.5 s)", "s", ""),
                      ("poses_lost", "its global poses lost", "", ""),
                      ("rate_hz", "  (its normal global-pose rate)", "Hz", "")],
    "navigator SIGKILL": [("whole_s", "kill -> state whole (every robot fresh)", "s", ""),
                          ("kill_to_answer_s", "kill -> restarted navigator answers", "s", ""),
                          ("answer_to_whole_s", "first answer -> state whole", "s", "< 1 s"),
                          ("poses_lost", "global poses lost (all robots)", "", "")],
    "observer SIGKILL": [("restart_s", "kill -> restarted (new pid running)", "s", ""),
                         ("tracked_s", "kill -> every robot tracked again", "s", "")],
    "router SIGKILL": [("listen_s", "kill -> listening again", "s", ""),
                       ("clients_back_s", "listening -> every robot's pose back", "s", "< 1 s"),
                       ("kill_to_back_s", "kill -> every robot's pose back", "s", ""),
                       ("poses_lost", "global poses lost (all robots)", "", "")],
    "robot SIGSTOP": [("frozen_s", "SIGSTOP -> reported frozen (lease 3 s)", "s", ""),
                      ("fresh_after_cont_s", "SIGCONT -> its pose fresh again", "s", ""),
                      ("poses_lost", "its global poses lost (stop -> fresh)", "", "")],
    "link cut": [("lost_after_s", "cut -> far robots lost (near fresh)", "s", ""),
                 ("back_after_s", "restore -> far robots fresh again", "s", ""),
                 ("poses_lost", "far robots' global poses lost", "", "")],
}


def _fmt(v: float, unit: str) -> str:
    if unit == "s":
        return f"{v:.2f} s"
    if unit == "Hz":
        return f"{v:.1f} Hz"
    return f"{v:.0f}"


def report(res: dict[str, Any]) -> None:
    print(f"chaos benchmark: {res['robots']} robots, {res['runs']} run(s) per fault, "
          f"{res['elapsed_s']:.0f} s in all (median and max over runs)")
    print(f"  {'fault':<18} {'figure':<42} {'median':>9} {'max':>9} {'runs':>4}  target")
    groups: dict[str, dict[str, list[float]]] = {}
    for name, runs in (res["faults"] or {}).items():
        groups[name] = {k: [r[k] for r in runs] for k in runs[0]} if runs else {}
    link = res["link_cut"]
    if link and "skipped" not in link:
        groups["link cut"] = link
    for name, figs in FIGURES.items():
        if name != "link cut" and res["faults"] is None:
            continue
        if name == "link cut" and "skipped" in link:
            print(f"  {name:<18} skipped: {link['skipped']}")
            continue
        if name not in groups or not groups[name]:
            if name != "link cut" or link:
                print(f"  {name:<18} no run completed (see failures)")
            continue
        for i, (key, what, unit, target) in enumerate(figs):
            values = groups[name].get(key, [])
            if not values:
                continue
            m, x = med_max(values)
            verdict = ""
            if target:
                verdict = f"{target}: {'PASS' if x < 1.0 else 'MISS'}"
            print(f"  {name if i == 0 else '':<18} {what:<42} {_fmt(m, unit):>9} {_fmt(x, unit):>9} "
                  f"{len(values):>4}  {verdict}")
    sec = res["security"]
    if sec:
        off, tls = sec["off"], sec["mtls"]
        print(f"  cost of security: router + 2 clients from a rendered deployment, 64 B puts, "
              f"median of {len(off['msgs_per_s'])} alternating round(s)")
        print(f"  {'':<18} {'figure':<24} {'off':>12} {'mtls + ACL':>12} {'ratio':>7}")
        for key, what, fmt in (("lat_median_ms", "one-way latency median", "{:.3f} ms"),
                               ("lat_p95_ms", "one-way latency p95", "{:.3f} ms"),
                               ("msgs_per_s", "throughput (BLOCK)", "{:,.0f}/s")):
            a, b = statistics.median(off[key]), statistics.median(tls[key])
            print(f"  {'':<18} {what:<24} {fmt.format(a):>12} {fmt.format(b):>12} {b / a:>6.2f}x")
        print(f"  {'':<18} {'received / sent':<24} {off['received']:>5}/{off['sent']:<6} "
              f"{tls['received']:>5}/{tls['sent']:<6}")
    for f in res["failures"]:
        print(f"  FAILED: {f}")
    print(f"  logs: {res['logs']}")
