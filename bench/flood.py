"""Benchmark of one robot flooding the navigator: do the other robots' poses still all get through?

A real router and a real ``swarm navigator``; three well-behaved robots publish their beacon-frame
poses at 10 Hz each (this process), and a fourth (a process of its own) publishes its own key as
fast as one Python publisher can. The navigator queues each robot apart (``FairMailbox``), so the
flood should cost only the flooder's own poses. Two windows in one run: the baseline without the
flood, then with it; for each, the well-behaved robots' global poses lost (target 0) and their
added latency (pose ``t`` to ``pose/global`` received), and the flooder's poses in and out.

    .venv/bin/python bench/flood.py [--seconds 10] [--json]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon, PoseGlobal
from swarm.core.schema import encode
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, open_client, wait_until

KEYS = Keys()
GOOD = ("r1", "r2", "r3")
FLOODER = "r9"


def pose(rid: str, seq: int, x: float = 0.2) -> bytes:
    return encode(PoseBeacon(t=time.time_ns(), beacon="b1", x=x, y=0.1, theta=0.0, q=1.0, seq=seq))


def flood(endpoint: str, until: float, sent: Any) -> None:
    """The flooder: its own key, as fast as it goes, until ``until`` (wall clock)."""
    session = open_client(endpoint, timeout=15.0)
    pub = session.declare_publisher(KEYS.robot_pose_beacon(FLOODER))
    seq = 0
    try:
        while time.time() < until:
            seq += 1
            pub.put(pose(FLOODER, seq, x=0.3))
    finally:
        sent.value = seq
        pub.undeclare()
        session.close()


def window(endpoint: str, session: Any, seconds: float, with_flood: bool, seq0: int) -> dict[str, Any]:
    pubs = {r: session.declare_publisher(KEYS.robot_pose_beacon(r)) for r in GOOD}
    ctx = multiprocessing.get_context("spawn")  # a fresh interpreter: no zenoh session forked
    sent_flood = ctx.Value("q", 0)
    proc = None
    with SampleRecorder(session, KEYS.pattern("robot_pose_global"), PoseGlobal) as got:
        if with_flood:
            proc = ctx.Process(target=flood, args=(endpoint, time.time() + seconds, sent_flood))
            proc.start()
            time.sleep(1.0)  # the flood under way before the window counts (its session and publisher up)
        start_ns, sent, seq = time.time_ns(), 0, seq0
        end = time.monotonic() + seconds - (1.0 if with_flood else 0.0)
        next_t = time.monotonic()
        while time.monotonic() < end:
            seq += 1
            for r in GOOD:
                pubs[r].put(pose(r, seq))
            sent += 1
            next_t += 0.1
            time.sleep(max(0.0, next_t - time.monotonic()))  # the robots' 10 Hz, not a synchronisation
        stop_ns = time.time_ns()
        time.sleep(0.5)  # the last poses' way through the navigator (its latency is a few ms)
        if proc is not None:
            proc.join(30.0)
        recs = got.snapshot()
    for p in pubs.values():
        p.undeclare()
    good = [r for r in recs if r.id in GOOD and start_ns <= r.value.t <= stop_ns]
    lat = np.array([(r.received_ns - r.value.t) / 1e6 for r in good])
    received = {rid: len({r.value.seq for r in good if r.id == rid}) for rid in GOOD}
    flood_out = sum(1 for r in recs if r.id == FLOODER)
    return {"flood": with_flood, "sent_per_robot": sent, "received": received,
            "lost": sum(max(0, sent - n) for n in received.values()),
            "latency_ms_p50": float(np.median(lat)) if lat.size else None,
            "latency_ms_p99": float(np.percentile(lat, 99)) if lat.size else None,
            "flooder_in": int(sent_flood.value), "flooder_out": flood_out, "seq_end": seq}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="each window (default 10)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-flood-"))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    router = SwarmProcess(["router", "--listen", endpoint], tmp / "router.log")
    nav = SwarmProcess(["navigator", "--id", "n1", "--connect", endpoint], tmp / "navigator.log")
    session = open_client(endpoint, timeout=15.0)
    try:
        probe = session.declare_publisher(KEYS.robot_pose_beacon("r1"))
        with SampleRecorder(session, KEYS.robot_pose_global("r1"), PoseGlobal) as first:
            wait_until(lambda: (probe.put(pose("r1", 1)), bool(first.snapshot()))[1], 30.0, "the navigator serving")
        probe.undeclare()
        base = window(endpoint, session, args.seconds, False, 10)
        flooded = window(endpoint, session, args.seconds, True, base["seq_end"] + 10)
    finally:
        session.close()
        nav.stop()
        router.stop()
    print(f"one robot flooding the navigator: {len(GOOD)} robots at 10 Hz, windows of {args.seconds:g} s; "
          "a real router and navigator on loopback")
    print(f"  {'window':<10} {'their poses sent':>16} {'lost':>5} {'latency p50':>12} {'p99':>8} "
          f"{'flooder in':>11} {'flooder out':>12}")
    for w in (base, flooded):
        sent = w["sent_per_robot"] * len(GOOD)
        print(f"  {'flood' if w['flood'] else 'baseline':<10} {sent:>16} {w['lost']:>5} "
              f"{w['latency_ms_p50'] or float('nan'):>9.2f} ms {w['latency_ms_p99'] or float('nan'):>5.2f} ms "
              f"{w['flooder_in']:>11} {w['flooder_out']:>12}")
    print(f"  target: 0 of the others' poses lost under the flood; lost {flooded['lost']}")
    if args.json:
        print(json.dumps({"baseline": base, "flood": flooded}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
