"""Benchmark of the navigator at scale: light robots at 10 Hz through one router, the navigator
beside a plain Python relay measured in the same run.

A real ``swarm router`` and, in turn (never both at once: the machine has 2 cores), a real
``swarm navigator`` and a plain relay process (subscribe to the beacon-frame poses, ``unpackb``,
``packb``, publish: no logic). Light robots are publisher processes (``--per-process`` robots
each), every robot with its liveliness token and its ``robot/{id}/pose/beacon`` publisher at
10 Hz, its pose stamped ``t`` at the put. This process receives what comes out (the navigator's
``pose/global``, the relay's copies) and measures, for each case: poses/s in (published) and
out (received), the share delivered, the latency from ``t`` to received (p50, p99), the
navigator's added latency (its p50/p99 less the relay's), its CPU per 1,000 robots, and the
navigator's throughput against the relay's (a ratio). Then ``swarm/state`` with every robot: the
answer's time (median, p99 of 20 gets) and size; then ``--spread`` robots over 4 navigators,
each with its own beacon, and each navigator's CPU, with the navigators subscribed to every
robot's poses (``pose_key: contract``) and to their own beacon's only (``beacon``): does the load
spread? Last, the navigator's
own capacity on one core (its intake, conversion, table and publish in one process, fed as fast
as it takes poses) beside
the relay's same work, in one process each.

    .venv/bin/python bench/scale.py [--robots 100,1000,5000] [--seconds 8] [--per-process 1000] [--json]
"""

from __future__ import annotations

import argparse
import json
import logging
import multiprocessing
import os
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import msgpack
import numpy as np
import zenoh

from navigator.config import NavigatorConfig
from navigator.daemon import NavigatorDaemon
from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon
from swarm.core.runtime import BadInput
from swarm.core.schema import encode
from swarm.core.testing import (
    SwarmProcess,
    get_json,
    loopback_config,
    open_client,
    open_config,
    running_router,
    wait_until,
)

KEYS = Keys()
HZ = 10.0


def robots_process(endpoint: str, first: int, count: int, seconds: float, sent: Any, beacons: int = 1) -> None:
    """``count`` light robots (ids s{first}..): a liveliness token and 10 Hz of poses each, robot i's
    in beacon b{i % beacons + 1}'s frame, on the contract's key and on its beacon's (as the runtime's
    robots publish them: robot.pose_out)."""
    with open_client(endpoint) as session:
        tokens = [session.liveliness().declare_token(KEYS.alive("robot", f"s{i}")) for i in range(first, first + count)]
        pubs = [session.declare_publisher(KEYS.robot_pose_beacon(f"s{i}")) for i in range(first, first + count)]
        own = [session.declare_publisher(KEYS.robot_pose_in(f"s{i}", f"b{i % beacons + 1}"))
               for i in range(first, first + count)]
        start = time.monotonic()
        n = 0
        period = 1.0 / (HZ * count)
        while time.monotonic() - start < seconds:
            due = start + n * period
            wait = due - time.monotonic()
            if wait > 0.002:
                time.sleep(wait)  # pacing the publishers, not synchronisation
            i = n % count
            payload = msgpack.packb({"t": time.time_ns(), "beacon": f"b{(first + i) % beacons + 1}", "x": 0.5,
                                     "y": 0.25, "theta": 0.1, "q": 1.0, "seq": n // count + 1, "_v": 1})
            pubs[i].put(payload)
            own[i].put(payload)
            n += 1
        sent.value = n
        for t in tokens:
            t.undeclare()


def relay_process(endpoint: str, stop_file: str) -> None:
    """The baseline: every beacon-frame pose unpacked, packed and published again, on relay/{id}."""
    with open_client(endpoint) as session:
        pubs: dict[str, zenoh.Publisher] = {}

        def on_sample(s: zenoh.Sample) -> None:
            key = str(s.key_expr)
            pub = pubs.get(key)
            if pub is None:
                pub = pubs[key] = session.declare_publisher("relay/" + key.split("/")[2])
            pub.put(msgpack.packb(msgpack.unpackb(s.payload.to_bytes())))

        session.declare_subscriber(KEYS.pattern("robot_pose_beacon"), on_sample)
        while not Path(stop_file).exists():
            time.sleep(0.05)  # the parent's stop signal (a file), polled


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


class Sink:
    """Receives the outputs and keeps (arrival - t) in ms and the count, per output."""

    def __init__(self, session: zenoh.Session, key_expr: str) -> None:
        self.lock = threading.Lock()
        self.latency_ms: list[float] = []
        self.counting = False
        self.sub = session.declare_subscriber(key_expr, self._on)

    def _on(self, s: zenoh.Sample) -> None:
        now = time.time_ns()
        if not self.counting:
            return
        t = msgpack.unpackb(s.payload.to_bytes())["t"]
        with self.lock:
            self.latency_ms.append((now - t) / 1e6)


def run_case(endpoint: str, folder: Path, robots: int, per_process: int, seconds: float, which: str,
             navigators: int = 1, pose_key: str = "contract") -> dict[str, Any]:
    """One case: through the relay, or through ``navigators`` navigators (n1.., beacons b1.., each
    at its own place in G; robot i's poses in beacon b{i % navigators + 1}), each subscribed to
    ``pose_key`` (every robot's poses, or its own beacon's)."""
    ctx = multiprocessing.get_context("spawn")
    stop_file = folder / f"stop-{which}-{robots}"
    procs: list[SwarmProcess] = []
    if which == "navigator":
        for k in range(1, navigators + 1):
            procs.append(SwarmProcess(["navigator", "--id", f"n{k}", "--beacon-id", f"b{k}", "--connect", endpoint,
                                       f"max_robots={robots + 100}", "expire_after=600", f"pose_key={pose_key}",
                                       f"beacon_pose=[{1.5 + 3.0 * (k - 1)},1.5,0.0]"],
                                      folder / f"navigator-{robots}-{k}.log"))
        pids = [p.pid for p in procs]
        out_key = KEYS.pattern("robot_pose_global")
    else:
        relay = ctx.Process(target=relay_process, args=(endpoint, str(stop_file)))
        relay.start()
        pids = [relay.pid]  # type: ignore[list-item]
        out_key = "relay/*"
    try:
        probe = KEYS.robot_pose_in("probe", "b1") if pose_key == "beacon" and which == "navigator" \
            else KEYS.robot_pose_beacon("probe")
        return measure(endpoint, robots, per_process, seconds, which, pids, out_key, probe)
    finally:
        for p in procs:
            p.stop(signal.SIGINT)
        if which != "navigator":
            stop_file.write_text("stop")
            relay.join(10)
            if relay.is_alive():
                relay.kill()


def measure(endpoint: str, robots: int, per_process: int, seconds: float, which: str, pids: list[int],
            out_key: str, probe_key: str) -> dict[str, Any]:
    ctx = multiprocessing.get_context("spawn")
    with open_client(endpoint) as session:
        sink = Sink(session, out_key)
        if which == "navigator":  # every navigator up (its status answers)
            for k in range(1, len(pids) + 1):
                wait_until(lambda k=k: get_json(session, f"{KEYS.navigator_status(f'n{k}')}?format=json"), 20.0,
                           f"navigator n{k}")
        probe = session.declare_publisher(probe_key)
        wait_until(lambda: probe.matching_status.matching, 20.0, f"the {which} subscribed")
        probe.undeclare()
        warm = 2.0
        sents = []
        procs = []
        for first in range(0, robots, per_process):
            v = ctx.Value("q", 0)
            p = ctx.Process(target=robots_process, args=(endpoint, first, min(per_process, robots - first),
                                                         warm + seconds, v, len(pids) if which == "navigator" else 1))
            p.start()
            sents.append(v)
            procs.append(p)
        time.sleep(warm)  # the publishers' start-up, not counted (a window, not synchronisation)
        cpu0, t0 = [cpu_seconds(pid) for pid in pids], time.monotonic()
        sink.counting = True
        time.sleep(seconds)  # the measured window
        sink.counting = False
        elapsed = time.monotonic() - t0
        cpus = [cpu_seconds(pid) - c for pid, c in zip(pids, cpu0)]
        cpu = sum(cpus)
        state_ms: list[float] = []
        state_bytes = 0
        state_robots = 0
        if which == "navigator":
            for _ in range(20):
                start = time.perf_counter()
                replies = [r for r in session.get(KEYS.state(), timeout=5.0) if r.ok is not None]
                state_ms.append((time.perf_counter() - start) * 1e3)
                if replies:
                    state_bytes = len(replies[0].ok.payload.to_bytes())  # type: ignore[union-attr]
                    state_robots = len(msgpack.unpackb(replies[0].ok.payload.to_bytes())["robots"])  # type: ignore[union-attr]
                time.sleep(0.05)  # spacing the queries (the queryable is rate-limited), not synchronisation
        for p in procs:
            p.join(60)
        sink.sub.undeclare()
    lat = np.array(sink.latency_ms) if sink.latency_ms else np.array([np.nan])
    published = sum(int(v.value) for v in sents) * seconds / (warm + seconds)  # the window's share
    return {"robots": robots, "which": which, "in_per_s": published / seconds,
            "out_per_s": len(sink.latency_ms) / elapsed,
            "delivered": len(sink.latency_ms) / elapsed / (robots * HZ), "p50_ms": float(np.percentile(lat, 50)),
            "p99_ms": float(np.percentile(lat, 99)), "cpu_per_1000": cpu / elapsed / (robots / 1000),
            "state_ms_p50": float(np.median(state_ms)) if state_ms else None,
            "state_ms_p99": float(np.percentile(state_ms, 99)) if state_ms else None,
            "state_bytes": state_bytes, "state_robots": state_robots, "navigators": len(pids) if which == "navigator"
            else 0, "cores_each": [c / elapsed for c in cpus]}


def capacity(n: int = 40000, robots: int = 1000, batch: int = 100) -> tuple[float, float]:
    """Poses per second on one core: the navigator's apply_poses (fed ``batch`` poses at a time, as its
    loop takes what is queued), and a plain relay's unpack, pack, put of each."""
    t0 = time.time_ns()
    payloads = [(KEYS.robot_pose_beacon(f"s{i % robots}"), encode(PoseBeacon(
        t=t0 + i * 1000, beacon="b1", x=0.5, y=0.25, theta=0.1, q=1.0, seq=i // robots + 1))) for i in range(n)]
    log = logging.getLogger("bench.scale")
    with open_config(loopback_config(mode="peer")) as session:
        daemon = NavigatorDaemon(session=session, config=NavigatorConfig(max_robots=robots + 10), keys=KEYS,
                                 bad_input=BadInput(log), log=log)
        with daemon:
            daemon.apply_poses(payloads[:robots])
            start = time.perf_counter()
            for k in range(robots, n, batch):
                daemon.apply_poses(payloads[k:k + batch])
            nav = (n - robots) / (time.perf_counter() - start)
        pubs = {key: session.declare_publisher("relay/" + key.split("/")[2]) for key, _ in payloads[:robots]}
        start = time.perf_counter()
        for key, payload in payloads[robots:]:
            pubs[key].put(msgpack.packb(msgpack.unpackb(payload)))
        relay = (n - robots) / (time.perf_counter() - start)
    return nav, relay


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", default="100,1000,5000", help="robot counts, comma-separated (default 100,1000,5000)")
    ap.add_argument("--seconds", type=float, default=8.0, help="measured seconds per case (default 8)")
    ap.add_argument("--per-process", type=int, default=1000, help="light robots per publisher process (default 1000)")
    ap.add_argument("--spread", type=int, default=1000, metavar="N",
                    help="then N robots over 4 navigators, each its own beacon (default 1000; 0: skip)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    counts = [int(c) for c in args.robots.split(",") if c.strip()]
    nav_cap, relay_cap = capacity()
    rows = []
    with tempfile.TemporaryDirectory(prefix="bench-scale-") as tmp, running_router(Path(tmp)) as endpoint:
        for robots in counts:
            for which in ("relay", "navigator"):
                rows.append(run_case(endpoint, Path(tmp), robots, args.per_process, args.seconds, which))
        spread = {key: run_case(endpoint, Path(tmp), args.spread, args.per_process, args.seconds, "navigator",
                                navigators=4, pose_key=key) for key in (("contract", "beacon") if args.spread else ())}
    print(f"scale benchmark: light robots at {HZ:.0f} Hz, {args.per_process} per publisher process, one router; "
          f"the navigator and a plain relay in turn, {args.seconds:.0f} s each")
    print(f"  {'robots':>7} {'through':<10}{'in/s':>9}{'out/s':>9}{'delivered':>10}{'p50 ms':>9}{'p99 ms':>9}"
          f"{'CPU/1000':>9}{'out/relay':>10}")
    by = {(r["robots"], r["which"]): r for r in rows}
    for r in rows:
        base = by[(r["robots"], "relay")]
        print(f"  {r['robots']:>7} {r['which']:<10}{r['in_per_s']:>9.0f}{r['out_per_s']:>9.0f}"
              f"{100 * r['delivered']:>9.1f}%{r['p50_ms']:>9.2f}{r['p99_ms']:>9.2f}{r['cpu_per_1000']:>9.2f}"
              f"{r['out_per_s'] / max(base['out_per_s'], 1e-9):>10.2f}")
    print("  added by the navigator (its latency less the relay's):")
    for robots in counts:
        n, b = by[(robots, "navigator")], by[(robots, "relay")]
        print(f"    {robots:>6} robots: p50 {n['p50_ms'] - b['p50_ms']:+.2f} ms, "
              f"p99 {n['p99_ms'] - b['p99_ms']:+.2f} ms;"
              f" swarm/state ({n['state_robots']} robots, {n['state_bytes'] / 1e3:.0f} kB) answered in median "
              f"{n['state_ms_p50']:.1f} ms, p99 {n['state_ms_p99']:.1f} ms")
    for key, sp in spread.items():
        each = ", ".join(f"{c:.2f}" for c in sp["cores_each"])
        print(f"  {args.spread} robots over 4 navigators (each its own beacon), pose_key {key}: in "
              f"{sp['in_per_s']:.0f}/s, out {sp['out_per_s']:.0f}/s ({100 * sp['delivered']:.1f} %), p50 "
              f"{sp['p50_ms']:.2f} ms, p99 {sp['p99_ms']:.2f} ms; swarm/state ({sp['state_robots']} robots) median "
              f"{sp['state_ms_p50']:.1f} ms, p99 {sp['state_ms_p99']:.1f} ms; cores each navigator: {each} "
              f"(sum {sum(sp['cores_each']):.2f})")
    if len(spread) == 2:
        ratio = sum(spread["beacon"]["cores_each"]) / max(sum(spread["contract"]["cores_each"]), 1e-9)
        print(f"  the 4 navigators' cores with pose_key beacon / with contract: x{ratio:.2f} (the load spreads when "
              "each takes only its own beacon's robots: x0.25 would be a perfect share)")
    print(f"  one core, in one process: navigator {nav_cap:.0f} poses/s, plain relay {relay_cap:.0f} poses/s "
          f"(x{nav_cap / relay_cap:.2f}; targets: >= 50000 poses/s, >= x0.80)")
    if args.json:
        print(json.dumps({"cases": rows, "spread": spread,
                          "capacity": {"navigator": nav_cap, "relay": relay_cap}}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
