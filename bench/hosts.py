"""Benchmark of several navigators on several hosts behind linked routers: does the load spread?

Four hosts, each a Linux network namespace on one bridge (10.214.0.1-4): on each a ``swarm
router`` (hosts 2-4 linked to host 1's), a ``swarm navigator`` with its own beacon (b1..b4), and a
publisher process of light robots (a liveliness token and 10 Hz of beacon-frame poses each, on the
contract's key and on their beacon's, as the runtime's robots publish them), a quarter of the
swarm in each beacon. Two runs of the same swarm:

- ``pose_key: contract``: every navigator subscribes to every robot's poses (``robot/*/pose/beacon``)
  and converts its own beacon's: each pose crosses the links to all four hosts;
- ``pose_key: beacon``: each navigator subscribes to its own beacon's (``robot/*/pose/beacon/{bid}``),
  so zenoh routes a pose only to its host's navigator.

Per run it prints each navigator's cores and poses converted per second (from its status), the
routers' cores, and ``swarm/state`` asked from host 1 (the whole swarm, merged from the four
navigators' parts: robots listed, median and p99 of 20 answers), and the navigators' cores with
``beacon`` over those with ``contract`` measured in the same run (x0.25 would be a perfect share
of four). Needs root and ``ip`` (network namespaces), as the system tests do.

    .venv/bin/python bench/hosts.py [--robots 1000] [--seconds 8] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm.core.errors import WaitTimeout
from swarm.core.keys import Keys
from swarm.core.testing import SwarmProcess, get_json, open_client, wait_until

KEYS = Keys()
HOSTS = 4
SUBNET = "10.214.0"
TAG = f"{os.getpid() % 10000:04d}"
HZ = 10.0


def sh(*cmd: str) -> None:
    subprocess.run(cmd, check=True, capture_output=True, text=True, timeout=10)


def ns(k: int) -> str:
    return f"swh{k}{TAG}"


def endpoint(k: int) -> str:
    return f"tcp/{SUBNET}.{k}:7447"


@contextmanager
def hosts() -> Iterator[None]:
    """Namespaces swh1..4 (and a hub holding the bridge), each with loopback up and a veth on the bridge."""
    hub = f"swhub{TAG}"
    try:
        sh("ip", "netns", "add", hub)
        sh("ip", "-n", hub, "link", "add", "br0", "type", "bridge")
        sh("ip", "-n", hub, "link", "set", "br0", "up")
        for k in range(1, HOSTS + 1):
            sh("ip", "netns", "add", ns(k))
            sh("ip", "-n", ns(k), "link", "set", "lo", "up")
            sh("ip", "link", "add", f"swv{k}{TAG}", "netns", ns(k), "type", "veth", "peer", "name", f"swb{k}{TAG}",
               "netns", hub)
            sh("ip", "-n", ns(k), "addr", "add", f"{SUBNET}.{k}/24", "dev", f"swv{k}{TAG}")
            sh("ip", "-n", ns(k), "link", "set", f"swv{k}{TAG}", "up")
            sh("ip", "-n", hub, "link", "set", f"swb{k}{TAG}", "master", "br0")
            sh("ip", "-n", hub, "link", "set", f"swb{k}{TAG}", "up")
        yield
    finally:
        for name in [*(ns(k) for k in range(1, HOSTS + 1)), hub]:
            subprocess.run(["ip", "netns", "del", name], capture_output=True, timeout=10)


def in_ns(k: int) -> list[str]:
    return ["ip", "netns", "exec", ns(k)]


def publish(endpoint_: str, first: int, count: int, beacon: str, seconds: float) -> None:
    """The light robots of one host (run inside its namespace by ``--publish``)."""
    import msgpack

    with open_client(endpoint_) as session:
        ids = [f"s{i}" for i in range(first, first + count)]
        tokens = [session.liveliness().declare_token(KEYS.alive("robot", rid)) for rid in ids]
        pubs = [(session.declare_publisher(KEYS.robot_pose_beacon(rid)),
                 session.declare_publisher(KEYS.robot_pose_in(rid, beacon))) for rid in ids]
        start, n, period = time.monotonic(), 0, 1.0 / (HZ * count)
        while time.monotonic() - start < seconds:
            wait = start + n * period - time.monotonic()
            if wait > 0.002:
                time.sleep(wait)  # pacing the publishers, not synchronisation
            contract, own = pubs[n % count]
            payload = msgpack.packb({"t": time.time_ns(), "beacon": beacon, "x": 0.5, "y": 0.25, "theta": 0.1,
                                     "q": 1.0, "seq": n // count + 1, "_v": 1})
            contract.put(payload)
            own.put(payload)
            n += 1
        for t in tokens:
            t.undeclare()


def probe(endpoint_: str, robots: int, seconds: float, out: str) -> None:
    """From host 1 (run inside its namespace by ``--probe``): wait for every robot in ``swarm/state``,
    then time 20 answers; the navigators' counters before and after the window. JSON to ``out``."""
    with open_client(endpoint_) as session:
        def status() -> dict[str, Any]:
            return {s["config"]["id"]: s for s in get_json(session, f"{KEYS.pattern('navigator_status')}?format=json",
                                                           timeout=5.0)}

        wait_until(lambda: len(status()) == HOSTS, 60.0, "every navigator answering")
        wait_until(lambda: (s := get_json(session, f"{KEYS.state()}?format=json", timeout=5.0))
                   and len(s[0]["robots"]) >= robots, 60.0, "every robot in swarm/state")
        before, t0 = status(), time.monotonic()
        Path(out + ".start").write_text("")  # the window begins: the parent reads the CPU times now
        times, listed = [], 0
        for _ in range(20):
            start = time.perf_counter()
            replies = get_json(session, f"{KEYS.state()}?format=json", timeout=5.0)
            times.append((time.perf_counter() - start) * 1e3)
            listed = len(replies[0]["robots"]) if replies else 0
            time.sleep(seconds / 20)  # spacing the queries over the window, not synchronisation
        after, elapsed = status(), time.monotonic() - t0
        converted = {n: (after[n]["counters"]["converted"] - before[n]["counters"]["converted"]) / elapsed
                     for n in after}
        Path(out).write_text(json.dumps({"state_ms": times, "listed": listed, "converted_per_s": converted,
                                         "elapsed": elapsed}))


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def run(tmp: Path, robots: int, seconds: float, pose_key: str) -> dict[str, Any]:
    procs: list[SwarmProcess] = []
    routers, navigators = [], []
    try:
        for k in range(1, HOSTS + 1):
            link = ["--connect", endpoint(1)] if k > 1 else []
            routers.append(SwarmProcess(["router", "--id", f"h{k}", "--listen", endpoint(k), *link],
                                        tmp / f"{pose_key}-router-{k}.log", prefix=in_ns(k)))
        procs += routers
        for k in range(1, HOSTS + 1):
            navigators.append(SwarmProcess(["navigator", "--id", f"n{k}", "--beacon-id", f"b{k}", "--connect",
                                            endpoint(k), f"pose_key={pose_key}", f"max_robots={robots + 100}",
                                            f"beacon_pose=[{3.0 * k},1.5,0.0]"],
                                           tmp / f"{pose_key}-navigator-{k}.log", prefix=in_ns(k)))
        procs += navigators
        share = robots // HOSTS
        window = 6.0 + 1.5 * seconds
        for k in range(1, HOSTS + 1):
            procs.append(SwarmProcess([], tmp / f"{pose_key}-robots-{k}.log", prefix=in_ns(k), command=[
                sys.executable, __file__, "--publish", endpoint(k), str((k - 1) * share), str(share), f"b{k}",
                str(window + 60.0)]))
        out = tmp / f"{pose_key}-probe.json"
        procs.append(SwarmProcess([], tmp / f"{pose_key}-probe.log", prefix=in_ns(1), command=[
            sys.executable, __file__, "--probe", endpoint(1), str(share * HOSTS), str(seconds), str(out)]))
        wait_until(lambda: Path(str(out) + ".start").exists(), 120.0, f"{pose_key}: the probe's window")
        cpu0, t0 = [cpu_seconds(p.pid) for p in procs[:2 * HOSTS]], time.monotonic()
        wait_until(out.exists, 120.0, f"{pose_key}: the probe's figures")
        elapsed = time.monotonic() - t0
        cores = [(cpu_seconds(p.pid) - c) / elapsed for p, c in zip(procs[:2 * HOSTS], cpu0)]
        figures = json.loads(out.read_text())
        return {"pose_key": pose_key, "router_cores": cores[:HOSTS], "navigator_cores": cores[HOSTS:],
                **figures}
    except WaitTimeout as exc:  # the machine could not carry it: said in the table, the logs' tails here
        for p in procs[-1:] + procs[HOSTS:HOSTS + 1]:  # the probe, navigator n1
            print(f"--- {p.log_path.name}:\n{p.output()[-1000:]}", file=sys.stderr)
        return {"pose_key": pose_key, "failed": str(exc)}
    finally:
        for p in reversed(procs):
            p.stop()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=1000, help="light robots in all (a quarter on each host)")
    ap.add_argument("--seconds", type=float, default=8.0)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--keys", default="contract,beacon", help="the navigators' pose_key runs (default both)")
    ap.add_argument("--publish", nargs=5, metavar=("ENDPOINT", "FIRST", "COUNT", "BEACON", "SECONDS"),
                    help=argparse.SUPPRESS)
    ap.add_argument("--probe", nargs=4, metavar=("ENDPOINT", "ROBOTS", "SECONDS", "OUT"), help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.publish:
        e, first, count, beacon, seconds = args.publish
        publish(e, int(first), int(count), beacon, float(seconds))
        return 0
    if args.probe:
        probe(args.probe[0], int(args.probe[1]), float(args.probe[2]), args.probe[3])
        return 0
    if os.geteuid() != 0:
        print("bench/hosts.py needs root (network namespaces)", file=sys.stderr)
        return 1
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench-hosts-") as tmp_dir, hosts():
        for key in args.keys.split(","):
            results[key] = run(Path(tmp_dir), args.robots, args.seconds, key)
    print(f"{args.robots} light robots at {HZ:.0f} Hz on {HOSTS} hosts (network namespaces on one bridge), "
          f"a quarter under each host's navigator and beacon; routers of hosts 2-{HOSTS} linked to host 1's\n")
    print("| pose_key | navigators' cores (each) | sum | poses converted/s (each) | routers' cores (each) | "
          "swarm/state from host 1: robots, median / p99 |")
    print("| --- | --- | --- | --- | --- | --- |")
    for key, r in results.items():
        if "failed" in r:
            print(f"| {key} | not measured: {r['failed']} | | | | |")
            continue
        conv = ", ".join(f"{v:.0f}" for v in r["converted_per_s"].values())
        print(f"| {key} | {', '.join(f'{c:.2f}' for c in r['navigator_cores'])} | {sum(r['navigator_cores']):.2f} "
              f"| {conv} | {', '.join(f'{c:.2f}' for c in r['router_cores'])} | {r['listed']}, "
              f"{np.median(r['state_ms']):.1f} / {np.percentile(r['state_ms'], 99):.1f} ms |")
    if all("failed" not in r for r in results.values()) and len(results) == 2:
        ratio = sum(results["beacon"]["navigator_cores"]) / max(sum(results["contract"]["navigator_cores"]), 1e-9)
        print(f"\nthe navigators' cores, beacon / contract: x{ratio:.2f}")
    if args.json:
        print(json.dumps(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
