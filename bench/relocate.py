"""Benchmark of a mobile navigator's relocations: is the swarm's global pose continuous when the beacon moves?

Runs ``swarm up --navigator-plan`` three times in a row (the machine has 2 cores: one swarm at a time),
8 robots standing near the beacon (``behaviour=idle``), in a 10 x 6 m hall:

1. **external fix**: the navigator relocates 5 times, its pose corrected by the sim's truth with noise
   (``motion.fix=sim``: 3 mm, 0.2 degrees, 10 Hz; averaged while it settles);
2. **odometry only**: the same plan, the navigator on its own odometry (``motion.fix=none``);
3. **fixed navigator** (the baseline, same run length): one stop, never moves.

Per relocation it prints the standing robots' served global-pose jump across it (last fix of the old
epoch to the first of the new: they did not move, so this is what the relocation cost them), the
time without a served pose, and the navigator's own pose error when it projected again (its
announced B in G against the sim's truth); per run, the robots' share of the time with a served pose
and with a fresh fix, against the fixed navigator's in the same run. The beacon moves 0.3-0.45 m
per relocation, so that standing robots keep it in view (its effective area is about 2 m across).

    .venv/bin/python bench/relocate.py [--robots 8] [--dwell 8] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from swarm.core.geometry import angle_diff
from swarm.core.keys import Keys
from swarm.core.messages import Beacon, PoseGlobal
from swarm.core.sim_messages import Truth
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, open_client, wait_until

KEYS = Keys()
HALL = (0.0, 0.0, 10.0, 6.0)
# beacon poses in G (X, Y, Phi): a start at the hall's centre and five relocations around it
STOPS = [(5.0, 3.0, 0.52), (5.4, 3.0, 0.52), (5.4, 3.35, 0.80), (5.0, 3.4, 0.30), (4.7, 3.05, 0.52),
         (5.05, 2.8, 0.60)]
CAMERA_HZ = 10.0


def plan_text(stops: list[tuple[float, float, float]], first_dwell: float, dwell: float, fix: str) -> str:
    rows = [f"  - [{x}, {y}, {phi}, {first_dwell if i == 0 else dwell}]" for i, (x, y, phi) in enumerate(stops)]
    rows[-1] = rows[-1].rsplit(",", 1)[0] + ", 600]"  # the last: for good
    return "plan:\n" + "\n".join(rows) + f"\nnotice: 1.0\nsettle: 1.0\nfix: {fix}\n"


def run(tmp: Path, name: str, robots: int, stops: list[tuple[float, float, float]], first_dwell: float,
        dwell: float, fix: str, seconds: float | None) -> dict[str, Any]:
    """One swarm up; returns the recorded poses, truth and beacon announcements, and the window measured."""
    plan = tmp / f"{name}.yaml"
    plan.write_text(plan_text(stops, first_dwell, dwell, fix))
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    args = ["up", "--listen", endpoint, "--log-dir", str(tmp / f"logs-{name}"), "--robots", str(robots),
            "--no-observer", "--http", "off", "--navigator-plan", str(plan), "--robot-arg", "behaviour=idle",
            "--sim-arg", f"arena=[{','.join(map(str, HALL))}]", "--sim-arg", f"camera_hz={CAMERA_HZ}"]
    proc = SwarmProcess(args, tmp / f"{name}.log")
    session = open_client(endpoint)
    try:
        with SampleRecorder(session, KEYS.pattern("robot_pose_global"), PoseGlobal) as poses, \
                SampleRecorder(session, KEYS.pattern("sim_truth"), Truth) as truth, \
                SampleRecorder(session, KEYS.pattern("beacon"), Beacon) as beacons:
            ids = [f"r{i}" for i in range(1, robots + 1)]
            wait_until(lambda: {p.id for p in poses.snapshot() if p.value.fix} >= set(ids), 120.0,
                       f"{name}: every robot localized")
            start = time.time_ns()
            last_epoch = len(stops) - 1
            if seconds is None:  # until every robot has re-fixed after the last relocation (and 2 s more)
                wait_until(lambda: {p.id for p in poses.snapshot() if p.value.epoch == last_epoch and p.value.fix}
                           >= set(ids), 60.0 + len(stops) * (dwell + 20.0), f"{name}: the last epoch's fixes")
                time.sleep(2.0)  # a tail of the last epoch: measured, not synchronised on
            else:
                time.sleep(seconds)
            end = time.time_ns()
            return {"poses": poses.snapshot(), "truth": truth.snapshot(), "beacons": beacons.snapshot(),
                    "start": start, "end": end, "ids": ids}
    finally:
        session.close()
        proc.stop()


def truth_at(samples: list[Truth], t: int) -> Truth:
    return min(samples, key=lambda s: abs(s.t - t))


def relocations(rec: dict[str, Any]) -> list[dict[str, Any]]:
    """Per relocation (epoch k >= 1): jumps, gaps, and the navigator's pose error."""
    truth: dict[str, list[Truth]] = {}
    for s in rec["truth"]:
        truth.setdefault(s.id, []).append(s.value)
    by_robot: dict[str, list[PoseGlobal]] = {}
    for p in rec["poses"]:
        by_robot.setdefault(p.id, []).append(p.value)
    announced: dict[int, Beacon] = {}
    for b in rec["beacons"]:
        announced[b.value.epoch] = b.value
    out = []
    for k in sorted(e for e in announced if e >= 1):
        jumps, gaps, moved = [], [], []
        for rid in rec["ids"]:
            mine = by_robot.get(rid, [])
            before = [p for p in mine if p.epoch == k - 1 and p.fix]
            after = [p for p in mine if p.epoch == k and p.fix]
            if not before or not after:
                continue
            a, b = before[-1], after[0]
            jumps.append(math.hypot(b.x - a.x, b.y - a.y))
            ta, tb = truth_at(truth[rid], a.t), truth_at(truth[rid], b.t)
            moved.append(math.hypot(tb.x - ta.x, tb.y - ta.y))
            served_before = [p.t for p in mine if p.epoch == k - 1]
            served_after = [p.t for p in mine if p.epoch == k]
            gaps.append((min(served_after) - max(served_before)) * 1e-9)
        beacon = announced[k]
        nav = truth_at(truth["n1"], beacon.since or beacon.t)
        out.append({"epoch": k, "robots": len(jumps), "jump_mm_max": 1e3 * max(jumps, default=math.nan),
                    "jump_mm_median": 1e3 * float(np.median(jumps)) if jumps else math.nan,
                    "robot_moved_mm_max": 1e3 * max(moved, default=math.nan),
                    "gap_s_median": float(np.median(gaps)) if gaps else math.nan,
                    "gap_s_max": max(gaps, default=math.nan),
                    "nav_err_mm": 1e3 * math.hypot(beacon.pose[0] - nav.x, beacon.pose[1] - nav.y),
                    "nav_err_deg": math.degrees(abs(angle_diff(beacon.pose[2], nav.theta)))})
    return out


def coverage(rec: dict[str, Any]) -> tuple[float, float]:
    """The robots' share of the window with a served pose (any), and with a fix (``fix``), by 0.1 s bins."""
    start, end = rec["start"], rec["end"]
    bins = max(1, int((end - start) / 1e8))
    served, fixed = np.zeros((len(rec["ids"]), bins), bool), np.zeros((len(rec["ids"]), bins), bool)
    row = {rid: i for i, rid in enumerate(rec["ids"])}
    for p in rec["poses"]:
        if p.id in row and start <= p.value.t < end:
            j = int((p.value.t - start) / 1e8)
            if j < bins:
                served[row[p.id], j] = True
                fixed[row[p.id], j] |= p.value.fix
    return float(served.mean()), float(fixed.mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=8)
    ap.add_argument("--dwell", type=float, default=8.0, help="s at each stop (default 8)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    results: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="bench-relocate-") as tmp_dir:
        tmp = Path(tmp_dir)
        for name, fix in (("external fix", "sim"), ("odometry only", "none")):
            rec = run(tmp, name.replace(" ", "-"), args.robots, STOPS, 15.0, args.dwell, fix, None)
            results[name] = {"relocations": relocations(rec), "coverage": coverage(rec),
                             "seconds": (rec["end"] - rec["start"]) * 1e-9}
        seconds = results["external fix"]["seconds"]
        rec = run(tmp, "fixed", args.robots, STOPS[:1], 15.0, args.dwell, "sim", seconds)
        results["fixed navigator"] = {"relocations": [], "coverage": coverage(rec), "seconds": seconds}
    if args.json:
        print(json.dumps(results, indent=1))
        return
    print(f"{args.robots} robots standing, 5 relocations of 0.3-0.45 m, dwell {args.dwell:g} s, notice 1 s, "
          f"settle 1 s, camera {CAMERA_HZ:g} Hz\n")
    print("| navigator pose | relocation | robots | served pose jump, median / max (mm) | robots' true motion "
          "(mm) | time without a served pose, median / max (s) | navigator's own error (mm, deg) |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name in ("external fix", "odometry only"):
        for r in results[name]["relocations"]:
            print(f"| {name} | {r['epoch']} | {r['robots']} | {r['jump_mm_median']:.1f} / {r['jump_mm_max']:.1f} | "
                  f"{r['robot_moved_mm_max']:.1f} | {r['gap_s_median']:.2f} / {r['gap_s_max']:.2f} | "
                  f"{r['nav_err_mm']:.1f}, {r['nav_err_deg']:.2f} |")
    print("\n| run | window (s) | time with a served pose | with a fix | ratio to the fixed navigator (served) |")
    print("| --- | --- | --- | --- | --- |")
    base = results["fixed navigator"]["coverage"][0]
    for name in ("fixed navigator", "external fix", "odometry only"):
        served, fixed = results[name]["coverage"]
        print(f"| {name} | {results[name]['seconds']:.0f} | {100 * served:.1f} % | {100 * fixed:.1f} % | "
              f"{served / base:.2f} |")


if __name__ == "__main__":
    main()
