"""Benchmark of ``swarm record``: does it keep every sample at 10,000 samples per second?

A real router, a real ``swarm record`` process, and two publisher processes putting beacon-frame
poses of 100 robots (50 each) (``swarm/robot/b{i}/pose/beacon``) at a paced rate for a while; beside the recorder,
in the same run, a plain subscriber (this process: receive and count, nothing else) is the
baseline. Then the same with the publisher as fast as it goes (how far the recorder goes before it
drops). For each: samples published, received by the plain subscriber, kept in the file (read
back: every robot's every seq), dropped as the recorder says, the file's size and the recorder's
CPU, and the recorder's samples against the baseline's (a ratio).

    .venv/bin/python bench/record.py [--rate 10000] [--seconds 10] [--json]
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing
import os
import re
import signal
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

import zenoh

from swarm.core.errors import WaitTimeout
from swarm.core.messages import PoseBeacon
from swarm.core.schema import decode, pack
from swarm.core.testing import SwarmProcess, open_client, running_router, wait_until
from swarm.recording.run_reader import RunReader

ROBOTS = 100


def publish(endpoint: str, robots: range, rate: float, seconds: float, done: Any) -> None:
    """Put poses of ``robots`` round robin, ``rate`` per second (0: as fast as possible); the
    messages are plain maps of PoseBeacon's fields (``pack``: the dataclass costs more than the put)."""
    with open_client(endpoint) as session:
        pubs = [session.declare_publisher(f"swarm/robot/b{i}/pose/beacon",
                                          congestion_control=zenoh.CongestionControl.BLOCK) for i in robots]
        wait_until(lambda: all(p.matching_status.matching for p in pubs), 10.0, "subscribers")
        start = time.monotonic()
        n = 0
        while time.monotonic() - start < seconds:
            if rate > 0:
                due = start + n / rate
                wait = due - time.monotonic()
                if wait > 0.001:
                    time.sleep(wait)  # pacing, not synchronisation
            pubs[n % len(pubs)].put(pack({"t": time.time_ns(), "beacon": "b1", "x": 0.5, "y": 0.25, "theta": 0.1,
                                          "q": 1.0, "seq": n // len(pubs), "_v": 1}))
            n += 1
        done.value = n


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def case(endpoint: str, folder: Path, rate: float, seconds: float) -> dict[str, Any]:
    out = folder / f"run-{int(rate)}.mcap"
    rec = SwarmProcess(["record", "-o", str(out), "--connect", endpoint, "--quiet", "swarm/robot/**"],
                       folder / f"record-{int(rate)}.log")
    try:
        return measure(rec, endpoint, out, rate, seconds)
    finally:
        rec.stop(signal.SIGINT, timeout=120)


def measure(rec: SwarmProcess, endpoint: str, out: Path, rate: float, seconds: float) -> dict[str, Any]:
    counted = [0]
    lock = threading.Lock()

    def on_sample(_: zenoh.Sample) -> None:
        with lock:
            counted[0] += 1

    with open_client(endpoint) as session:
        probe = session.declare_publisher("swarm/robot/probe/pose/beacon")
        wait_until(lambda: probe.matching_status.matching, 20.0, "the recorder subscribed")
        probe.undeclare()
        sub = session.declare_subscriber("swarm/robot/*/pose/beacon", on_sample)
        cpu0 = cpu_seconds(rec.pid)
        ctx = multiprocessing.get_context("spawn")
        halves = [range(0, ROBOTS // 2), range(ROBOTS // 2, ROBOTS)]  # two publisher processes, 50 robots each
        dones = [ctx.Value("q", 0) for _ in halves]
        pubs = [ctx.Process(target=publish, args=(endpoint, h, rate / 2, seconds, d)) for h, d in zip(halves, dones)]
        t0 = time.monotonic()
        for p in pubs:
            p.start()
        for p in pubs:
            p.join(seconds + 60)
        elapsed = time.monotonic() - t0
        sent = sum(int(d.value) for d in dones)
        with contextlib.suppress(WaitTimeout):  # a loss is a figure, not an error
            wait_until(lambda: counted[0] >= sent, 30.0, "the plain subscriber's samples")
        sub.undeclare()
    cpu = cpu_seconds(rec.pid) - cpu0
    rec.stop(signal.SIGINT, timeout=120)
    line = rec.output()
    m = re.search(r"recorded (\d+) samples, ([\d.]+) MB, (\d+) dropped", line)
    seqs: dict[str, set[int]] = {}
    for s in RunReader(out).samples():
        if "/b" in s.key:
            seqs.setdefault(s.key, set()).add(decode(PoseBeacon, s.payload, s.key).seq)
    kept = sum(len(v) for v in seqs.values())
    return {"rate": rate, "published": sent, "publish_rate": sent / max(elapsed, 1e-9), "baseline": counted[0],
            "kept": kept, "dropped": int(m.group(3)) if m else -1, "file_mb": out.stat().st_size / 1e6,
            "recorder_cpu_s": cpu, "ratio": kept / max(counted[0], 1)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--rate", type=float, default=10_000.0, help="paced samples per second (default 10000)")
    ap.add_argument("--seconds", type=float, default=10.0, help="seconds of publishing per case (default 10)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-record-") as tmp, running_router(Path(tmp)) as endpoint:
        rows = [case(endpoint, Path(tmp), args.rate, args.seconds), case(endpoint, Path(tmp), 0.0, args.seconds / 2)]
    print(f"record benchmark: {ROBOTS} robots' beacon poses through one router into `swarm record` and a plain "
          "subscriber (the baseline) in the same run")
    print(f"  {'case':<16}{'published':>10}{'pub/s':>9}{'baseline':>10}{'kept':>9}{'dropped':>9}{'lost':>7}"
          f"{'file MB':>9}{'rec CPU s':>10}{'kept/baseline':>14}")
    for r in rows:
        name = f"paced {r['rate']:.0f}/s" if r["rate"] else "as fast as goes"
        print(f"  {name:<16}{r['published']:>10}{r['publish_rate']:>9.0f}{r['baseline']:>10}{r['kept']:>9}"
              f"{r['dropped']:>9}{r['published'] - r['kept']:>7}{r['file_mb']:>9.1f}{r['recorder_cpu_s']:>10.1f}"
              f"{r['ratio']:>14.3f}")
    paced = rows[0]
    ok = paced["kept"] == paced["published"]
    print(f"  target: zero loss at {args.rate:.0f} samples/s: {'met' if ok else 'MISSED'} "
          f"({paced['published'] - paced['kept']} lost of {paced['published']})")
    if args.json:
        print(json.dumps(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
