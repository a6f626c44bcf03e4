"""Benchmark of handovers between navigators: robots crossing a 15 x 5 m hall under three beacons that leapfrog.

Runs ``swarm up`` with three mobile navigators (``--navigator-plan`` x 3), beacons b1, b2, b3 of three
shapes, in a 15 x 5 m hall (2.7 m ceiling: one beacon's area is about 2 m across, so three standing
beacons cover 5 m of the 15). The beacons start 1.6 m apart (their areas overlap by about 0.4 m) at
x = 1.5, 3.1, 4.7; each navigator's plan is every third place of the chain 1.5, 3.1, ..., 14.3, with
``leave_empty``: once the robots it served at a stop have all gone on to the next beacons, it goes
dark, drives 4.8 m ahead of the others and projects there. The robots cross in legs, the operator
(this bench) sending each leg's global waypoint, the far end of the chain projected then: 4.7, 7.9,
11.1, then 14.0. Prints, per run: handovers (changes of the beacon a robot's served fixes are in),
wrong-beacon fixes (a served fix more than 5 cm from the sim's truth: a fix attributed to the wrong
beacon lands metres away), the largest jump at a handover (the served pose's step less the true
motion over it), the served poses' error against the sim's truth per beacon, the navigators' leaps
and the crossing's time. Two runs: the beacons at their size, and with the adaptive policy on
(``adaptive.far=0.9``: the small beacon while a robot is far out).

    .venv/bin/python bench/handover.py [--robots 3] [--json] [--plot docs/handover.png]

``--plot`` draws the first run: each place's effective area (``swarm coverage``'s full-turn
criterion, in G, coloured by the navigator that projects there) and the robots' served global
poses, coloured by the beacon they were in.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from robot.beacon_locator import BeaconFix
from robot.locators import make_locator
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.coverage import compute_coverage
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.messages import Beacon, PoseGlobal
from swarm.core.sim_messages import Truth
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, open_client, swarm_cli, wait_until
from swarm.sim.render import CeilingRenderer

KEYS = Keys()
HALL = (0.0, 0.0, 15.0, 5.0)
LANE_Y = 2.5  # the robots cross along y = 2.5 (0.25 m apart)
SPACING = 1.6  # m between consecutive places of the chain
CHAIN = [1.5 + SPACING * k for k in range(9)]  # x of the places, 1.5 .. 14.3; place k is navigator k % 3's
HEADINGS = (0.0, 0.3, -0.2)  # Phi_b of each navigator's beacon
LEGS = (4.7, 7.9, 11.1, 14.0)  # the robots' targets, x in G: the far end of the chain projected then
WRONG = 0.05  # m: a served fix this far from truth is attributed to the wrong beacon
LEAVE_EMPTY = 2.0  # s a navigator's robots must have been gone before it leaves
LEG_TIMEOUT = 300.0  # s


def write_plans(tmp: Path, name: str) -> list[str]:
    """Each navigator's plan: its places of the chain, each until its robots have gone (a 900 s dwell,
    the time-out)."""
    args = []
    for n in range(3):
        stops = "\n".join(f"  - [{x}, {LANE_Y}, {HEADINGS[n]}, 900]" for x in CHAIN[n::3])
        plan = tmp / f"{name}-n{n + 1}.yaml"
        plan.write_text(f"plan:\n{stops}\nleave_empty: {LEAVE_EMPTY}\n")
        args += ["--navigator-plan", str(plan)]
    return args


def projecting(beacons: SampleRecorder[Beacon], x: float) -> bool:
    """Some navigator's latest epoch is projected at (about) ``x`` now."""
    latest: dict[str, Beacon] = {}
    for s in beacons.snapshot():
        if s.value.navigator and (s.value.navigator not in latest or s.value.epoch >= latest[s.value.navigator].epoch):
            latest[s.value.navigator] = s.value
    now = time.time_ns()
    return any(abs(b.pose[0] - x) < 0.1 and b.since is not None and b.projected_at(now) for b in latest.values())


def run(tmp: Path, name: str, robots: int, navigator_args: list[str]) -> dict[str, Any]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    extra = [a for arg in navigator_args for a in ("--navigator-arg", arg)]
    lanes = [LANE_Y + 0.25 * (i - (robots - 1) / 2) for i in range(robots)]
    starts = ",".join(f"[1.2,{y:.3f},0.0]" for y in lanes)
    proc = SwarmProcess(["up", "--listen", endpoint, "--log-dir", str(tmp / f"logs-{name}"), "--robots", str(robots),
                         "--no-observer", "--http", "off", *write_plans(tmp, name), *extra,
                         "--robot-arg", "behaviour=idle", "--sim-arg", f"arena=[{','.join(map(str, HALL))}]",
                         "--sim-arg", f"robot_starts=[{starts}]"], tmp / f"{name}.log")
    session = open_client(endpoint)
    ids = [f"r{i}" for i in range(1, robots + 1)]
    legs: list[float] = []
    try:
        with SampleRecorder(session, KEYS.pattern("robot_pose_global"), PoseGlobal) as poses, \
                SampleRecorder(session, KEYS.pattern("sim_truth"), Truth) as truth, \
                SampleRecorder(session, KEYS.pattern("beacon"), Beacon) as beacons:
            wait_until(lambda: {p.id for p in poses.snapshot() if p.value.fix} >= set(ids), 90.0,
                       f"{name}: every robot localized")
            began = time.monotonic()
            for leg_x in LEGS:
                needed = [x for x in CHAIN if leg_x - 2 * SPACING - 0.2 < x < leg_x + 0.4]
                wait_until(lambda xs=needed: all(projecting(beacons, x) for x in xs), LEG_TIMEOUT,  # type: ignore[misc]
                           f"{name}: the beacons out to x = {leg_x} in place")
                for rid, y in zip(ids, lanes):
                    sent = swarm_cli("send", rid, "waypoint", str(leg_x), f"{y:.3f}", "--frame", "global",
                                     "--connect", endpoint)
                    if sent.returncode != 0:
                        raise RuntimeError(f"swarm send {rid}: {sent.stderr.strip()}")

                def arrived(x: float = leg_x) -> bool:
                    last = {}
                    for p in poses.snapshot():
                        last[p.id] = p.value
                    return all(rid in last and abs(last[rid].x - x) < 0.1 for rid in ids)

                wait_until(arrived, LEG_TIMEOUT, f"{name}: robots at x = {leg_x}")
                legs.append(time.monotonic() - began)
            epochs = {(s.value.navigator, s.value.epoch) for s in beacons.snapshot() if s.value.since is not None}
            return {"poses": poses.snapshot(), "truth": truth.snapshot(), "ids": ids, "legs": legs,
                    "epochs": len(epochs)}
    finally:
        session.close()
        proc.stop()


def measure(rec: dict[str, Any]) -> dict[str, Any]:
    truth: dict[str, list[Truth]] = {}
    for s in rec["truth"]:
        truth.setdefault(s.id, []).append(s.value)
    times = {rid: np.array([s.t for s in samples]) for rid, samples in truth.items()}

    def at(rid: str, t: int) -> Truth:
        i = int(np.clip(np.searchsorted(times[rid], t), 1, len(times[rid]) - 1))
        a, b = truth[rid][i - 1], truth[rid][i]
        return a if abs(a.t - t) <= abs(b.t - t) else b

    handovers, wrong, jumps = 0, 0, []
    errors: dict[str, list[float]] = {}
    fixes = 0
    for rid in rec["ids"]:
        served = [p.value for p in rec["poses"] if p.id == rid and p.value.fix]
        fixes += len(served)
        for p in served:
            tr = at(rid, p.t)
            e = math.hypot(p.x - tr.x, p.y - tr.y)
            errors.setdefault(p.beacon, []).append(e)
            wrong += e > WRONG
        for a, b in itertools.pairwise(served):
            if a.beacon != b.beacon:
                handovers += 1
                ta, tb = at(rid, a.t), at(rid, b.t)
                moved = math.hypot(tb.x - ta.x, tb.y - ta.y)
                jumps.append(abs(math.hypot(b.x - a.x, b.y - a.y) - moved))
    per_beacon = {b: {"fixes": len(v), "median_mm": 1e3 * float(np.median(v)),
                      "p95_mm": 1e3 * float(np.percentile(v, 95))} for b, v in sorted(errors.items())}
    return {"fixes": fixes, "handovers": handovers, "wrong": wrong, "jump_mm_max": 1e3 * max(jumps, default=math.nan),
            "per_beacon": per_beacon, "crossing_s": rec["legs"][-1], "legs_s": rec["legs"], "epochs": rec["epochs"]}


SHAPES = {"b1": (0.45, 0.30, 0.04), "b2": (0.45, 0.20, 0.04), "b3": (0.45, 0.40, 0.04),
          "b1 at 0.67": (0.30, 0.20, 0.0268), "b1 at 1.33": (0.60, 0.40, 0.0533)}


def shapes_table(frames: int = 150, seed: int = 0) -> dict[str, dict[str, Any]]:
    """Fixes by each shape's locator on ``frames`` renders of each shape (robots within 0.7 m of B),
    and each shape's own fixes' error against the rendered pose (``"error"``: median and p95, mm and
    degrees), with its effective area (``swarm coverage``'s full-turn criterion)."""
    camera = UpwardCamera(CameraInfo.reference())
    rng = np.random.default_rng(seed)
    beacon = Pose2(1.5, 1.5, 0.5)
    geometries = {k: BeaconGeometry(*v) for k, v in SHAPES.items()}
    locators = {k: make_locator("disks", camera=camera, geometry=g, ceiling_height=2.7) for k, g in geometries.items()}
    out: dict[str, dict[str, Any]] = {}
    for name, g in geometries.items():
        renderer = CeilingRenderer(camera=camera, ceiling_height=2.7, geometry=g, beacon_in_world=beacon,
                                   extent=(0, 0, 3, 3), seed=seed)
        counts: dict[str, Any] = dict.fromkeys(geometries, 0)
        pos, ang = [], []
        for _ in range(frames):
            radius, angle = 0.7 * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
            robot = Pose2(1.5 + radius * math.cos(angle), 1.5 + radius * math.sin(angle),
                          rng.uniform(-math.pi, math.pi))
            image = renderer.render(robot)
            truth = beacon.inverse().compose(robot)
            for k, locator in locators.items():
                found = locator.locate(image)
                counts[k] += isinstance(found, BeaconFix)
                if k == name and isinstance(found, BeaconFix):
                    p = found.robot_in_beacon
                    pos.append(math.hypot(p.x - truth.x, p.y - truth.y))
                    ang.append(abs(math.degrees(math.remainder(p.theta - truth.theta, 2 * math.pi))))
        area = compute_coverage(camera, g, 2.7, step=0.02).area_m2
        counts["error"] = (1e3 * float(np.median(pos)), 1e3 * float(np.percentile(pos, 95)),
                           float(np.median(ang)), float(np.percentile(ang, 95)), area)
        out[name] = counts
    return out


def plot(rec: dict[str, Any], path: Path) -> None:
    """The robots' served paths over the beacons' effective areas, in G (matplotlib, PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    colours = {"b1": "tab:blue", "b2": "tab:orange", "b3": "tab:green"}
    fig, ax = plt.subplots(figsize=(14, 5.4))
    camera = UpwardCamera(CameraInfo.reference())
    for k, x in enumerate(CHAIN):
        bid = f"b{k % 3 + 1}"
        shape, pose = SHAPES[bid], (x, LANE_Y, HEADINGS[k % 3])
        cov = compute_coverage(camera, BeaconGeometry(*shape), 2.7, step=0.02)
        gx, gy = np.meshgrid(cov.xs, cov.ys)
        b = Pose2(*pose)
        wx = b.x + math.cos(b.theta) * gx - math.sin(b.theta) * gy
        wy = b.y + math.sin(b.theta) * gx + math.cos(b.theta) * gy
        ax.contourf(wx, wy, cov.covered.astype(float), levels=[0.5, 1.5], colors=[colours[bid]], alpha=0.12)
        ax.contour(wx, wy, cov.covered.astype(float), levels=[0.5], colors=[colours[bid]], linewidths=1)
        disks = b.apply(BeaconGeometry(*shape).points_in_beacon())
        ax.plot(*np.vstack([disks, disks[:1]]).T, color=colours[bid], lw=2)
        ax.annotate(f"{bid}, stop {k // 3 + 1}", (b.x, b.y - 1.35), ha="center", color=colours[bid])
    for rid in rec["ids"]:
        served = [p.value for p in rec["poses"] if p.id == rid and p.value.fix]
        for bid, colour in colours.items():
            pts = np.array([(p.x, p.y) for p in served if p.beacon == bid])
            if len(pts):
                ax.plot(pts[:, 0], pts[:, 1], ".", ms=2, color=colour)
        truth = np.array([(s.value.x, s.value.y) for s in rec["truth"] if s.id == rid])
        ax.plot(truth[:, 0], truth[:, 1], "-", color="black", lw=0.4, alpha=0.6)
    ax.set_xlim(HALL[0], HALL[2])
    ax.set_ylim(HALL[1], HALL[3])
    ax.set_aspect("equal")
    ax.set_xlabel("X in G (m)")
    ax.set_ylabel("Y in G (m)")
    ax.set_title("Robots crossing a 15 x 5 m hall under three leapfrogging beacons: served poses by beacon (dots), "
                 "sim truth (line)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--plot", type=Path, metavar="PNG", help="draw the first run's paths over the beacons' areas")
    ap.add_argument("--shapes-only", action="store_true", help="only the first table (no swarm run)")
    ap.add_argument("--runs", choices=("both", "full", "adaptive"), default="both",
                    help="which crossings: the beacons at full size, with the adaptive size, or both (default)")
    args = ap.parse_args()
    shapes = shapes_table()
    results: dict[str, Any] = {}
    if args.shapes_only:
        args.robots = 0
    with tempfile.TemporaryDirectory(prefix="bench-handover-") as tmp_dir:
        tmp = Path(tmp_dir)
        runs = {"full": ("beacons at full size", []),
                "adaptive": ("adaptive size (far 0.9 m)", ["adaptive.far=0.9", "adaptive.near=0.6"])}
        chosen = [] if args.shapes_only else list(runs.values()) if args.runs == "both" else [runs[args.runs]]
        for name, nav_args in chosen:
            rec = run(tmp, name.split()[0], args.robots, nav_args)
            results[name] = measure(rec)
            if args.plot is not None and not nav_args:
                plot(rec, args.plot)
    if args.json:
        print(json.dumps({"shapes": shapes, **results}, indent=1))
        return
    print("Fixes by each beacon's locator (columns) on 150 renders of each beacon (rows), the own fixes' error\n"
          "against the rendered pose, and the beacon's effective area:\n")
    print("| rendered | " + " | ".join(shapes) + " | error, median / p95 | heading, median / p95 | area |")
    print("| --- |" + " --- |" * (len(shapes) + 3))
    for name, counts in shapes.items():
        e = counts["error"]
        print(f"| {name} | " + " | ".join(str(counts[k]) for k in shapes) +
              f" | {e[0]:.2f} / {e[1]:.2f} mm | {e[2]:.3f} / {e[3]:.3f} deg | {e[4]:.2f} m2 |")
    print()
    if args.shapes_only:
        return
    print(f"{args.robots} robots crossing a 15 x 5 m hall (x 1.2 -> 14.0) under three navigators leapfrogging along "
          f"a chain of {len(CHAIN)} places {SPACING} m apart\n")
    print("| run | crossing | beacon epochs | fixes served | handovers | wrong-beacon fixes (target 0) | "
          "largest jump at a handover (target 10 mm) | error b1 (median / p95) | b2 | b3 |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, r in results.items():
        cells = [f"{r['per_beacon'][b]['median_mm']:.1f} / {r['per_beacon'][b]['p95_mm']:.1f} mm"
                 if b in r["per_beacon"] else "-" for b in ("b1", "b2", "b3")]
        print(f"| {name} | {r['crossing_s']:.0f} s | {r['epochs']} | {r['fixes']} | {r['handovers']} | {r['wrong']} | "
              f"{r['jump_mm_max']:.1f} mm | "
              f"{' | '.join(cells)} |")


if __name__ == "__main__":
    main()
