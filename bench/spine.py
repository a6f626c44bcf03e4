"""Benchmark of the spine: accuracy and latency of the running pipeline against the simulator's truth.

Starts its own ``swarm up`` on a free port (or uses ``--connect`` to measure a running one),
listens for ``--seconds``, and prints:

- global-pose error against ``sim/truth`` at the pose's capture time ``t``: median and p95 of
  position (cm) and heading (deg);
- latency from frame capture (``t``) to the pose received here: beacon-frame pose (robot) and
  global pose (navigator), median and p95 (ms);
- the baseline, measured in the same run through the same router: zenoh's one-way latency for a
  64-byte message and for a frame-sized (640x480 mono) message, and the ratio of the pipeline's
  latency to it.

    .venv/bin/python bench/spine.py --seconds 20 [--robots 4] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import zenoh

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from swarm.geometry import Pose2, angle_diff, interpolate_pose  # noqa: E402
from swarm.keys import Keys  # noqa: E402
from swarm.messages import PoseBeacon, PoseGlobal, SwarmState, Truth  # noqa: E402
from swarm.schema import decode  # noqa: E402


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def client(endpoint: str) -> zenoh.Session:
    conf = zenoh.Config.from_json5(json.dumps({
        "mode": "client", "connect": {"endpoints": [endpoint]}, "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
    }))
    deadline = time.monotonic() + 15
    while True:
        try:
            return zenoh.open(conf)
        except Exception:
            if time.monotonic() > deadline:
                raise
            time.sleep(0.1)


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


class Recorder:
    def __init__(self, keys: Keys) -> None:
        self.keys = keys
        self.lock = threading.Lock()
        self.truth: dict[str, dict[int, Pose2]] = {}
        self.global_poses: list[tuple[str, PoseGlobal, int]] = []
        self.beacon_latency: list[float] = []
        self.hops: dict[str, list[float]] = {"64 B": [], "frame": []}

    def on_truth(self, s: zenoh.Sample) -> None:
        key = str(s.key_expr)
        m = decode(Truth, s.payload.to_bytes(), key)
        with self.lock:
            self.truth.setdefault(self.keys.parse(key).ids["robot"], {})[m.t] = Pose2(m.x, m.y, m.theta)

    def on_global(self, s: zenoh.Sample) -> None:
        now = time.time_ns()
        key = str(s.key_expr)
        m = decode(PoseGlobal, s.payload.to_bytes(), key)
        with self.lock:
            self.global_poses.append((self.keys.parse(key).ids["robot"], m, now))

    def on_beacon_pose(self, s: zenoh.Sample) -> None:
        now = time.time_ns()
        m = decode(PoseBeacon, s.payload.to_bytes(), str(s.key_expr))
        with self.lock:
            self.beacon_latency.append((now - m.t) * 1e-6)

    def on_hop(self, s: zenoh.Sample) -> None:
        now = time.time_ns()
        data = s.payload.to_bytes()
        sent = int.from_bytes(data[:8], "little")
        with self.lock:
            self.hops["64 B" if len(data) <= 64 else "frame"].append((now - sent) * 1e-6)

    def errors(self) -> tuple[list[float], list[float]]:
        pos, ang = [], []
        with self.lock:
            for robot, pose, _ in self.global_poses:
                truth = self.truth.get(robot, {})
                if pose.t in truth:
                    true = truth[pose.t]
                else:
                    times = sorted(truth)
                    before = [t for t in times if t < pose.t]
                    after = [t for t in times if t > pose.t]
                    if not before or not after:
                        continue
                    true = interpolate_pose(truth[before[-1]], before[-1], truth[after[0]], after[0], pose.t)
                pos.append(math.hypot(pose.x - true.x, pose.y - true.y) * 100)
                ang.append(abs(math.degrees(angle_diff(pose.theta, true.theta))))
        return pos, ang


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--robots", type=int, default=4)
    ap.add_argument("--connect", help="measure a running swarm at this endpoint instead of starting one")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    ap.add_argument("--up-arg", action="append", default=[], metavar="ARG",
                    help="passed to swarm up, repeatable (e.g. --up-arg=--motors --up-arg=zenoh)")
    args = ap.parse_args()
    keys = Keys()
    up = None
    endpoint = args.connect
    if endpoint is None:
        endpoint = f"tcp/127.0.0.1:{free_port()}"
        logs = tempfile.mkdtemp(prefix="bench-spine-")
        up = subprocess.Popen([sys.executable, "-m", "swarm", "up", "--listen", endpoint, "--quiet",
                               "--robots", str(args.robots), "--explorer", "none", "--log-dir", logs, *args.up_arg],
                              stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT, cwd=ROOT)
    rec = Recorder(keys)
    listener, sender = client(endpoint), client(endpoint)
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # wait until every robot has a global pose
            replies = [r.ok for r in listener.get(keys.state(), timeout=2.0) if r.ok is not None]
            if replies:
                state = decode(SwarmState, replies[0].payload.to_bytes(), keys.state())
                if len([r for r in state.robots.values() if r.x is not None]) >= args.robots:
                    break
            time.sleep(0.2)
        subs = [
            listener.declare_subscriber(keys.pattern("sim_truth"), rec.on_truth),
            listener.declare_subscriber(keys.pattern("robot_pose_global"), rec.on_global),
            listener.declare_subscriber(keys.pattern("robot_pose_beacon"), rec.on_beacon_pose),
            listener.declare_subscriber("bench/hop", rec.on_hop),
        ]
        small = sender.declare_publisher("bench/hop")
        frame_pad = bytes(640 * 480)
        end = time.monotonic() + args.seconds
        i = 0
        while time.monotonic() < end:  # the baseline, interleaved with the pipeline's own traffic
            stamp = time.time_ns().to_bytes(8, "little")
            small.put(stamp + bytes(56))
            if i % 10 == 0:
                small.put(time.time_ns().to_bytes(8, "little") + frame_pad)
            i += 1
            time.sleep(0.01)  # pacing of the baseline probe, not synchronisation
        time.sleep(0.3)  # let in-flight samples land before counting
        for s in subs:
            s.undeclare()
        small.undeclare()
    finally:
        listener.close()
        sender.close()
        if up is not None:
            up.send_signal(signal.SIGTERM)
            up.wait(10)
    pos, ang = rec.errors()
    glob_lat = [(recv - p.t) * 1e-6 for _, p, recv in rec.global_poses]
    hop_small, hop_frame = rec.hops["64 B"], rec.hops["frame"]
    figures = {
        "global_poses": len(rec.global_poses), "matched": len(pos),
        "pos_err_cm_median": pct(pos, 50), "pos_err_cm_p95": pct(pos, 95), "pos_err_cm_max": max(pos, default=0),
        "head_err_deg_median": pct(ang, 50), "head_err_deg_p95": pct(ang, 95),
        "latency_beacon_ms_median": pct(rec.beacon_latency, 50), "latency_beacon_ms_p95": pct(rec.beacon_latency, 95),
        "latency_global_ms_median": pct(glob_lat, 50), "latency_global_ms_p95": pct(glob_lat, 95),
        "zenoh_hop_64B_ms_median": pct(hop_small, 50), "zenoh_hop_64B_ms_p95": pct(hop_small, 95),
        "zenoh_hop_frame_ms_median": pct(hop_frame, 50), "zenoh_hop_frame_ms_p95": pct(hop_frame, 95),
    }
    figures["latency_ratio_to_64B_hop"] = figures["latency_global_ms_median"] / figures["zenoh_hop_64B_ms_median"]
    f = figures
    print(f"spine benchmark: {args.robots} robots, {args.seconds:.0f} s, {f['global_poses']} global poses "
          f"({f['matched']} matched to truth)")
    print(f"  global pose error   position median {f['pos_err_cm_median']:.3f} cm, p95 {f['pos_err_cm_p95']:.3f} cm"
          f" (max {f['pos_err_cm_max']:.3f}); heading median {f['head_err_deg_median']:.3f} deg,"
          f" p95 {f['head_err_deg_p95']:.3f} deg")
    print(f"  latency capture ->  pose/beacon median {f['latency_beacon_ms_median']:.1f} ms, "
          f"p95 {f['latency_beacon_ms_p95']:.1f} ms;  pose/global median {f['latency_global_ms_median']:.1f} ms, "
          f"p95 {f['latency_global_ms_p95']:.1f} ms")
    print(f"  baseline (same run) zenoh one-way hop through the router: 64 B median {f['zenoh_hop_64B_ms_median']:.2f}"
          f" ms (p95 {f['zenoh_hop_64B_ms_p95']:.2f}); 300 KB frame median {f['zenoh_hop_frame_ms_median']:.2f} ms"
          f" (p95 {f['zenoh_hop_frame_ms_p95']:.2f})")
    print(f"  ratio               capture->global latency / 64 B hop = {f['latency_ratio_to_64B_hop']:.1f}x")
    if args.json:
        print(json.dumps(figures))
    return 0


if __name__ == "__main__":
    sys.exit(main())
