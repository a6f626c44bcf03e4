"""``python -m bench.chaos``: the chaos bench's command line (see the package's docstring)."""

from __future__ import annotations

import argparse
import json
import signal
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

if __package__ in (None, ""):  # run as `python bench/chaos`: the repository's root, not this folder, on the path
    sys.path[0] = str(Path(__file__).resolve().parents[2])

import bench.chaos as package
from bench.chaos.common import FAILED, MAX_RUNS, say
from bench.chaos.faults import navigator_kill, observer_kill, robot_kill, robot_stop, router_kill
from bench.chaos.linkcut import LAB, link_cut, on_sigterm, watch_main
from bench.chaos.report import report
from bench.chaos.security import security_cost
from bench.chaos.swarm_up import Swarm
from swarm.core.testing import wait_until


def main() -> int:
    ap = argparse.ArgumentParser(description=package.__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--runs", type=int, default=3, help=f"repetitions of each fault (1..{MAX_RUNS}, default 3)")
    ap.add_argument("--robots", type=int, default=4, help="simulated robots of the swarm (default 4)")
    ap.add_argument("--quick", action="store_true", help="one run each, shorter windows")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    ap.add_argument("--skip", action="append", default=[], choices=["faults", "netns", "security"],
                    help="leave out a section, repeatable")
    ap.add_argument("--watch", help=argparse.SUPPRESS)  # internal: the watcher inside a namespace
    ap.add_argument("--watch-ids", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.watch:
        return watch_main(args.watch, args.watch_ids.split(","))
    if args.quick:
        args.runs = 1
    if not 1 <= args.runs <= MAX_RUNS:
        ap.error(f"--runs must be 1..{MAX_RUNS}: the supervisor leaves a daemon killed 5 times in 60 s down")
    if args.robots < 2:
        ap.error("--robots must be at least 2")
    window = 1.0 if args.quick else 2.0
    signal.signal(signal.SIGTERM, on_sigterm)
    tmp = Path(tempfile.mkdtemp(prefix="bench-chaos-"))
    say(f"logs in {tmp}")
    started = time.monotonic()
    res: dict[str, Any] = {"runs": args.runs, "robots": args.robots, "logs": str(tmp)}
    faults: dict[str, list[dict[str, float]]] = {}
    failures: list[str] = []
    if "faults" not in args.skip:
        sw = Swarm(args.robots, tmp / "swarm")
        try:
            sw.open()
            say(f"swarm up on {sw.endpoint}; waiting for every robot fresh")
            wait_until(lambda: sw.fresh(sw.state(), sw.ids), 90.0, "every robot fresh in swarm/state", 0.2)
            plan: list[tuple[str, Callable[[int], dict[str, float]]]] = [
                ("robot SIGKILL", lambda i: robot_kill(sw, sw.ids[i % len(sw.ids)], window)),
                ("navigator SIGKILL", lambda i: navigator_kill(sw, window)),
                ("observer SIGKILL", lambda i: observer_kill(sw, window)),
                ("router SIGKILL", lambda i: router_kill(sw, window)),
                ("robot SIGSTOP", lambda i: robot_stop(sw, sw.ids[-1 - i % len(sw.ids)], window)),
            ]
            for name, fn in plan:
                for i in range(args.runs):
                    try:
                        fig = fn(i)
                    except FAILED as exc:
                        failures.append(f"{name} run {i + 1}: {exc}")
                        say(f"{name} run {i + 1}: FAILED: {exc}")
                        continue
                    faults.setdefault(name, []).append(fig)
                    say(f"{name} {i + 1}/{args.runs}: " + ", ".join(f"{k} {v:.2f}" for k, v in fig.items()))
        finally:
            code = sw.close()
            if code != 0:
                failures.append(f"swarm up exited {code} on SIGTERM (log {sw.up.log_path})")
    res["faults"] = None if "faults" in args.skip else faults
    netns: dict[str, Any] = {}
    if "netns" not in args.skip:
        why = LAB.why_not()
        if why is None:
            try:
                netns = link_cut(args.runs, window, tmp / "netns")
            except Exception as exc:  # the other sections still run and report
                failures.append(f"link cut: {type(exc).__name__}: {exc}")
                say(f"link cut FAILED: {exc}")
        else:
            netns = {"skipped": why}
            say(f"link cut skipped: {why}")
    res["link_cut"] = netns
    sec: dict[str, Any] = {}
    if "security" not in args.skip:
        rounds = 1 if args.quick else max(2, args.runs)
        try:
            sec = security_cost(rounds, 1.0 if args.quick else 1.5, 1.5 if args.quick else 2.5, tmp / "security")
        except Exception as exc:  # the figures so far are still reported
            failures.append(f"security: {type(exc).__name__}: {exc}")
            say(f"security FAILED: {exc}")
    res["security"] = sec
    res["failures"] = failures
    res["elapsed_s"] = time.monotonic() - started
    report(res)
    if args.json:
        print(json.dumps(res))
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
