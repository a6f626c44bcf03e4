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
import bisect
import json
import math
import sys
import tempfile
import threading
import time
from contextlib import suppress
from pathlib import Path

import numpy as np
import zenoh

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm.core.errors import WaitTimeout
from swarm.core.geometry import Pose2, angle_diff, interpolate_pose
from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon, PoseGlobal, SwarmState
from swarm.core.sim_messages import Truth
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, get_one, open_client, wait_until


def pct(values: list[float], q: float) -> float:
    return float(np.percentile(values, q)) if values else float("nan")


class Recorder:
    """What the bench listens to: sim truth, both poses, and the baseline's hops (raw stamped bytes)."""

    def __init__(self, session: zenoh.Session, keys: Keys) -> None:
        self.truth = SampleRecorder(session, keys.pattern("sim_truth"), Truth, keys=keys)
        self.global_poses = SampleRecorder(session, keys.pattern("robot_pose_global"), PoseGlobal, keys=keys)
        self.beacon_poses = SampleRecorder(session, keys.pattern("robot_pose_beacon"), PoseBeacon, keys=keys)
        self.lock = threading.Lock()
        self.hops: dict[str, list[float]] = {"64 B": [], "frame": []}
        self.hop_sub = session.declare_subscriber("bench/hop", self.on_hop)

    def on_hop(self, s: zenoh.Sample) -> None:
        now = time.time_ns()
        data = s.payload.to_bytes()
        sent = int.from_bytes(data[:8], "little")
        with self.lock:
            self.hops["64 B" if len(data) <= 64 else "frame"].append((now - sent) * 1e-6)

    def close(self) -> None:
        for rec in (self.truth, self.global_poses, self.beacon_poses):
            rec.close()
        self.hop_sub.undeclare()

    def beacon_latency(self) -> list[float]:
        return [(r.received_ns - r.value.t) * 1e-6 for r in self.beacon_poses.snapshot()]

    def errors(self) -> tuple[list[float], list[float]]:
        truth: dict[str, dict[int, Pose2]] = {}
        for r in self.truth.snapshot():
            truth.setdefault(r.id, {})[r.value.t] = Pose2(r.value.x, r.value.y, r.value.theta)
        times = {robot: sorted(by_t) for robot, by_t in truth.items()}
        pos, ang = [], []
        for rec in self.global_poses.snapshot():
            robot, pose = rec.id, rec.value
            samples = truth.get(robot, {})
            if pose.t in samples:
                true = samples[pose.t]
            else:
                at = bisect.bisect_left(times.get(robot, []), pose.t)
                if at == 0 or at >= len(times.get(robot, [])):
                    continue
                t0, t1 = times[robot][at - 1], times[robot][at]
                true = interpolate_pose(samples[t0], t0, samples[t1], t1, pose.t)
            pos.append(math.hypot(pose.x - true.x, pose.y - true.y) * 100)
            ang.append(abs(math.degrees(angle_diff(pose.theta, true.theta))))
        return pos, ang


def localized(session: zenoh.Session, keys: Keys, robots: int) -> bool:
    """Every robot has a global pose in swarm/state."""
    state = get_one(session, SwarmState, keys.state(), timeout=2.0)
    return state is not None and len([r for r in state.robots.values() if r.x is not None]) >= robots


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
        logs = Path(tempfile.mkdtemp(prefix="bench-spine-"))
        up = SwarmProcess(["up", "--listen", endpoint, "--quiet", "--robots", str(args.robots), "--explorer", "none",
                           "--log-dir", str(logs), *args.up_arg], logs / "up.log", new_session=True)
    listener, sender = open_client(endpoint, timeout=15.0), open_client(endpoint, timeout=15.0)
    try:
        with suppress(WaitTimeout):  # measured anyway, as before: fewer robots then
            wait_until(lambda: localized(listener, keys, args.robots), 60.0, "every robot's global pose", 0.2)
        rec = Recorder(listener, keys)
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
        rec.close()
        small.undeclare()
    finally:
        listener.close()
        sender.close()
        if up is not None:
            up.stop(timeout=10.0)
    pos, ang = rec.errors()
    glob_lat = [(r.received_ns - r.value.t) * 1e-6 for r in rec.global_poses.snapshot()]
    hop_small, hop_frame = rec.hops["64 B"], rec.hops["frame"]
    beacon_lat = rec.beacon_latency()
    figures = {
        "global_poses": len(glob_lat), "matched": len(pos),
        "pos_err_cm_median": pct(pos, 50), "pos_err_cm_p95": pct(pos, 95), "pos_err_cm_max": max(pos, default=0),
        "head_err_deg_median": pct(ang, 50), "head_err_deg_p95": pct(ang, 95),
        "latency_beacon_ms_median": pct(beacon_lat, 50), "latency_beacon_ms_p95": pct(beacon_lat, 95),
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
