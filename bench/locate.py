"""Benchmark of the beacon locators on simulated frames: time per frame and error against truth.

One run, one table, with ratios against the default method (``disks``). Frames come from
``swarm.sim.render`` with a fixed seed; each frame is rendered once and every method of its
scene runs on that same frame (``aruco`` runs on a frame of the same pose, camera, noise and
blur in which a printed ArUco marker lies where the beacon is, instead of the beacon).

Cases: clean frames at 640x480 and 2592x1944 (robots uniform in a disc of 0.8 m around the
beacon, random headings, sensor noise sigma 2, defocus 0.8 px at 640 scaled with the
resolution), then at 640x480: lens distortion (rendered and known to the locator), a known
camera tilt (the camera file's mount), the same tilt left out of the camera file, clutter
(lamps, neon tubes, disks of other sizes, a fourth beacon-sized disk), partial views (robots
1.2-2.0 m away so that a disk is cut or out of view), and motion blur (30 ms exposure).

    .venv/bin/python bench/locate.py [--frames 200] [--seed 0] [--quick] [--json]

Columns are explained in bench/README.md. Progress goes to stderr, the table (or JSON) to stdout.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import os
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.aruco_baseline import ArucoLocator, Solver  # noqa: E402
from robot.beacon_locator import BeaconFix, LocatorParams, NoBeacon  # noqa: E402
from robot.locators import DEFAULT_METHOD, make_locator  # noqa: E402
from swarm.core.beacon import BeaconGeometry  # noqa: E402
from swarm.core.camera import CameraInfo, Mount, UpwardCamera, dump_camera_info, load_camera_info  # noqa: E402
from swarm.core.geometry import FloatArray, Pose2, angle_diff  # noqa: E402
from swarm.sim.aruco_marker import ArucoMarker  # noqa: E402
from swarm.sim.clutter import Clutter  # noqa: E402
from swarm.sim.config import SimConfig  # noqa: E402
from swarm.sim.render import CeilingRenderer, RenderParams  # noqa: E402

U8Image = npt.NDArray[np.uint8]
Locate = Callable[[U8Image], BeaconFix | NoBeacon]

SIM = SimConfig()
BEACON_IN_WORLD = Pose2(*SIM.beacon.pose)
GEOMETRY = BeaconGeometry(SIM.beacon.a, SIM.beacon.b, SIM.beacon.r)
H = SIM.ceiling  # 2.70 m
H_CAM = 0.07
NOISE_SIGMA = 2.0
BLUR_640 = 0.8  # defocus sigma at 640 px wide; scaled with the width
TOL_M, TOL_DEG = 0.05, 5.0  # a fix is "correct" within 5 cm and 5 deg of truth
DISC_RADIUS = 0.8
ANNULUS = (1.2, 2.0)
DISTORTION = (-0.28, 0.08, 0.0, 0.0, 0.0)
TILT = Mount(roll=math.radians(1.5), pitch=math.radians(1.0))
MOTION_EXPOSURE = 0.030
BEACON_METHODS = ("disks", "paper")
ARUCO_METHODS: dict[str, tuple[Solver, int | None]] = {  # solver, sub-pixel window (None: OpenCV's)
    "aruco": ("fit", None), "aruco-pnp": ("pnp", None), "aruco-w15": ("fit", 15),
}


@dataclass(frozen=True)
class Case:
    """One scene and the methods measured on it; ``truths`` are the robots' poses in B (= marker frame)."""

    name: str
    info: CameraInfo  # the camera the frames are rendered with
    truths: tuple[Pose2, ...]
    methods: tuple[str, ...]
    locator_info: CameraInfo | None = None  # the camera the locators are given (None: the same)
    clutter: tuple[Clutter, ...] = ()
    velocity: tuple[float, float] = (0.0, 0.0)
    exposure: float = 0.0


@dataclass
class Row:
    case: str
    method: str
    resolution: str
    frames: int
    in_view: int  # frames with the whole beacon (or marker sheet) inside the image
    found: int
    rejected: int
    correct: int  # fixes within TOL of truth
    correct_in_view: int
    wrong: int  # fixes outside TOL of truth: false accepts
    ms_median: float
    ms_p95: float
    pos_median_cm: float | None
    pos_p95_cm: float | None
    hdg_median_deg: float | None
    hdg_p95_deg: float | None
    render_ms: float
    time_ratio: float | None = None  # vs the default method in the same case
    pos_ratio: float | None = None
    hdg_ratio: float | None = None
    reasons: dict[str, int] = field(default_factory=dict)  # the most frequent NoBeacon reasons
    wrong_examples: list[str] = field(default_factory=list)

    @property
    def ok_percent(self) -> float | None:
        return 100.0 * self.correct_in_view / self.in_view if self.in_view else None

    @property
    def false_accept_percent(self) -> float:
        return 100.0 * self.wrong / self.frames


# --- scenes ----------------------------------------------------------------------------------------


def random_truths(rng: np.random.Generator, n: int, r_min: float, r_max: float) -> list[Pose2]:
    """Robot poses in B: positions uniform in the annulus r_min..r_max around M, headings uniform."""
    out = []
    for _ in range(n):
        radius = math.sqrt(rng.uniform(r_min**2, r_max**2))
        bearing = rng.uniform(-math.pi, math.pi)
        out.append(Pose2(radius * math.cos(bearing), radius * math.sin(bearing), rng.uniform(-math.pi, math.pi)))
    return out


def clutter_layout() -> tuple[Clutter, ...]:
    """A lit office ceiling around the beacon, placed in B and given in G."""
    b = BEACON_IN_WORLD

    def at(x: float, y: float) -> tuple[float, float]:
        p = b.apply(np.array([x, y]))
        return float(p[0]), float(p[1])

    items = [Clutter.disk(*at(x, y), radius=0.15, level=255.0) for x, y in ((1.0, 0.9), (-0.9, -0.8),
                                                                            (1.1, -1.0), (-0.8, 1.0))]
    items += [Clutter.tube(*at(x, y), length=1.2, width=0.05, theta=b.theta + t, level=250.0)
              for x, y, t in ((0.2, -0.75, 0.0), (-0.75, 0.1, math.pi / 2), (1.0, -0.1, math.pi / 2))]
    items += [Clutter.disk(*at(x, y), radius=0.07) for x, y in ((0.5, 0.45), (-0.4, -0.35))]
    items += [Clutter.disk(*at(x, y), radius=0.02) for x, y in ((0.25, -0.3), (-0.25, 0.4), (0.75, -0.3))]
    items.append(Clutter.disk(*at(0.45, 0.6), radius=GEOMETRY.r))  # a fourth disk of the beacon's size
    return tuple(items)


def nearest_wrong_triangle(clutter: Sequence[Clutter]) -> float:
    """Smallest relative side error (the disks locator's shape test) of any wrong disk triple."""
    pts = [BEACON_IN_WORLD.apply(GEOMETRY.points_in_beacon())[i] for i in range(3)]
    pts += [np.array([c.x, c.y]) for c in clutter if c.shape == "disk" and 0.4 <= c.radius / GEOMETRY.r <= 2.5]
    leg, base = GEOMETRY.leg, GEOMETRY.b
    best = math.inf
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            for k in range(j + 1, len(pts)):
                if (i, j, k) == (0, 1, 2):
                    continue
                p = (pts[i], pts[j], pts[k])
                s = [float(np.linalg.norm(p[(m + 1) % 3] - p[(m + 2) % 3])) for m in range(3)]
                err = min(max(abs(s[(a + 1) % 3] - leg) / leg, abs(s[(a + 2) % 3] - leg) / leg, abs(s[a] - base) / base)
                          for a in range(3))
                best = min(best, err)
    return best


def outline_in_view(camera: UpwardCamera, points_in_world: FloatArray, robot_in_world: Pose2) -> bool:
    px = camera.ceiling_to_pixels(robot_in_world.inverse().apply(points_in_world), H)
    w, h = camera.info.width, camera.info.height
    inside = np.all(px >= 1.0) and np.all(px[:, 0] <= w - 2) and np.all(px[:, 1] <= h - 2)
    return bool(np.all(np.isfinite(px)) and inside)


def beacon_outline() -> FloatArray:
    a = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    ring = GEOMETRY.r * np.column_stack((np.cos(a), np.sin(a)))
    return np.vstack([BEACON_IN_WORLD.apply(c + ring) for c in GEOMETRY.points_in_beacon()])


def marker_outline(marker: ArucoMarker) -> FloatArray:
    h = (marker.modules / 2.0 + marker.quiet_modules) * marker.module_m
    s = np.linspace(-h, h, 9)
    local = np.vstack([np.column_stack((s, np.full(9, e))) for e in (-h, h)]
                      + [np.column_stack((np.full(9, e), s)) for e in (-h, h)])
    return marker.marker_in_world.apply(local)


def render_params(info: CameraInfo) -> RenderParams:
    return RenderParams(noise_sigma=NOISE_SIGMA, blur_sigma=BLUR_640 * info.width / 640.0)


# --- measurement -----------------------------------------------------------------------------------


def make_locate(method: str, info: CameraInfo) -> Locate:
    camera = UpwardCamera(info, h_cam=H_CAM)
    if method in ARUCO_METHODS:
        solver, window = ARUCO_METHODS[method]
        return ArucoLocator(camera=camera, ceiling_height=H, side=0.45, solver=solver, refine_window=window).locate
    return make_locator(method, camera=camera, geometry=GEOMETRY, ceiling_height=H).locate


def render_frames(case: Case, *, marker: ArucoMarker | None, seed: int) -> tuple[list[U8Image], list[bool], float]:
    """The case's frames (beacon scene, or marker scene if ``marker``), which are fully in view, median ms."""
    camera = UpwardCamera(case.info, h_cam=H_CAM)
    renderer = CeilingRenderer(
        camera=camera, ceiling_height=H, geometry=GEOMETRY, beacon_in_world=BEACON_IN_WORLD, extent=SIM.arena,
        params=render_params(case.info), seed=seed, clutter=case.clutter, marker=marker, show_beacon=marker is None,
    )
    outline = beacon_outline() if marker is None else marker_outline(marker)
    frames, in_view, times = [], [], []
    for truth in case.truths:
        robot_in_world = BEACON_IN_WORLD.compose(truth)
        t0 = time.perf_counter()
        frames.append(renderer.render(robot_in_world, velocity=case.velocity, exposure=case.exposure))
        times.append(time.perf_counter() - t0)
        in_view.append(outline_in_view(camera, outline, robot_in_world))
    return frames, in_view, 1000.0 * float(np.median(times))


def measure(case: Case, method: str, frames: list[U8Image], in_view: list[bool], render_ms: float) -> Row:
    locate = make_locate(method, case.locator_info or case.info)
    locate(frames[0])  # warm-up: first-call allocations and caches
    results: list[BeaconFix | NoBeacon] = []
    times = []
    gc.collect()
    gc.disable()
    try:
        for image in frames:
            t0 = time.perf_counter()
            results.append(locate(image))
            times.append(time.perf_counter() - t0)
    finally:
        gc.enable()
    pos, hdg = [], []
    correct = correct_in_view = wrong = 0
    reasons: Counter[str] = Counter()
    examples: list[str] = []
    for result, truth, seen in zip(results, case.truths, in_view):
        if isinstance(result, NoBeacon):
            reasons[result.reason.split(" (")[0]] += 1
            continue
        got = result.robot_in_beacon
        e_m = math.hypot(got.x - truth.x, got.y - truth.y)
        e_deg = math.degrees(abs(angle_diff(got.theta, truth.theta)))
        pos.append(100.0 * e_m)
        hdg.append(e_deg)
        if e_m <= TOL_M and e_deg <= TOL_DEG:
            correct += 1
            correct_in_view += seen
        else:
            wrong += 1
            if len(examples) < 3:
                examples.append(f"truth ({truth.x:.3f}, {truth.y:.3f}, {math.degrees(truth.theta):.1f} deg) got "
                                f"({got.x:.3f}, {got.y:.3f}, {math.degrees(got.theta):.1f} deg), in view {seen}")
    found = len(pos)

    def q(values: list[float], p: float) -> float | None:
        return float(np.percentile(values, p)) if values else None

    return Row(
        case=case.name, method=method, resolution=f"{case.info.width}x{case.info.height}", frames=len(frames),
        in_view=sum(in_view), found=found, rejected=len(frames) - found, correct=correct,
        correct_in_view=correct_in_view, wrong=wrong,
        ms_median=1000.0 * float(np.median(times)), ms_p95=1000.0 * float(np.percentile(times, 95)),
        pos_median_cm=q(pos, 50), pos_p95_cm=q(pos, 95), hdg_median_deg=q(hdg, 50), hdg_p95_deg=q(hdg, 95),
        render_ms=render_ms, reasons=dict(reasons.most_common(3)), wrong_examples=examples,
    )


def run_case(case: Case, seed: int, log: Callable[[str], None]) -> list[Row]:
    rows: list[Row] = []
    t0 = time.perf_counter()
    beacon = [m for m in case.methods if m not in ARUCO_METHODS]
    aruco = [m for m in case.methods if m in ARUCO_METHODS]
    if beacon:
        frames, in_view, render_ms = render_frames(case, marker=None, seed=seed)
        rows += [measure(case, m, frames, in_view, render_ms) for m in beacon]
        del frames
    if aruco:
        marker = ArucoMarker(BEACON_IN_WORLD, side=0.45, marker_id=0)
        frames, in_view, render_ms = render_frames(case, marker=marker, seed=seed)
        rows += [measure(case, m, frames, in_view, render_ms) for m in aruco]
        del frames
    base = next((r for r in rows if r.method == DEFAULT_METHOD), None)
    for r in rows:
        if base is not None:
            r.time_ratio = r.ms_median / base.ms_median if base.ms_median > 0 else None
            r.pos_ratio = _ratio(r.pos_median_cm, base.pos_median_cm)
            r.hdg_ratio = _ratio(r.hdg_median_deg, base.hdg_median_deg)
    log(f"{case.name}: {len(case.truths)} frames, {', '.join(case.methods)}: {time.perf_counter() - t0:.1f} s")
    return rows


def _ratio(a: float | None, b: float | None) -> float | None:
    return a / b if a is not None and b else None


def build_cases(frames: int, frames_full: int, seed: int, tmp: Path) -> list[Case]:
    rng = np.random.default_rng(seed)
    disc = tuple(random_truths(rng, frames, 0.0, DISC_RADIUS))
    vga = CameraInfo.reference(640, 480, h_cam=H_CAM)
    full = CameraInfo.reference(2592, 1944, h_cam=H_CAM)
    # the tilt goes through a camera file, as a user would give it
    path = tmp / "tilted.yaml"
    path.write_text(dump_camera_info(replace(vga, mount=TILT)))
    tilted = load_camera_info(path)
    # partial views: robots 1.2-2.0 m away, kept only if a beacon disk is cut or out of view
    cam = UpwardCamera(vga, h_cam=H_CAM)
    outline = beacon_outline()
    partial: list[Pose2] = []
    while len(partial) < frames:
        truth = random_truths(rng, 1, *ANNULUS)[0]
        if not outline_in_view(cam, outline, BEACON_IN_WORLD.compose(truth)):
            partial.append(truth)
    clutter = clutter_layout()
    every = (*BEACON_METHODS, "aruco")
    return [
        Case("clean 640x480", vga, disc, (*BEACON_METHODS, "aruco", "aruco-pnp")),
        Case("clean 2592x1944", full, disc[:frames_full], (*BEACON_METHODS, "aruco", "aruco-pnp", "aruco-w15")),
        Case("distortion k1 -0.28 k2 0.08", replace(vga, distortion=DISTORTION), disc, every),
        Case("tilt 1.5/1.0 deg, in camera file", tilted, disc, every),
        Case("tilt 1.5/1.0 deg, not in file", tilted, disc, ("disks", "aruco"), locator_info=vga),
        Case("clutter", vga, disc, every, clutter=clutter),
        Case("partial view (1.2-2.0 m)", vga, tuple(partial), every),
        Case("partial view + clutter", vga, tuple(partial), every, clutter=clutter),
        Case("motion 0.12 m/s, 30 ms", vga, disc, every, velocity=(0.12, 0.0), exposure=MOTION_EXPOSURE),
        Case("motion 0.12 m/s + 0.5 rad/s", vga, disc, every, velocity=(0.12, 0.5), exposure=MOTION_EXPOSURE),
    ]


# --- report ----------------------------------------------------------------------------------------


def targets(rows: list[Row]) -> list[dict[str, Any]]:
    """The issue's targets for the default method, each with the measured value and pass/miss."""

    def row(case: str, method: str = DEFAULT_METHOD) -> Row | None:
        return next((r for r in rows if r.case == case and r.method == method), None)

    out: list[dict[str, Any]] = []

    def check(name: str, value: float | None, limit: float, at_most: bool = True) -> None:
        ok = value is not None and (value <= limit if at_most else value >= limit)
        out.append({"target": name, "value": value, "limit": limit, "pass": ok})

    for res, limit in (("640x480", 0.5), ("2592x1944", 6.0)):
        d = row(f"clean {res}")
        check(f"{DEFAULT_METHOD} median ms/frame at {res} <= {limit}", d.ms_median if d else None, limit)
        for other, factor in (("aruco", 4.0), ("paper", 5.0)):
            o = row(f"clean {res}", other)
            speedup = o.ms_median / d.ms_median if o and d else None
            check(f"{DEFAULT_METHOD} >= {factor:.0f}x faster than {other} at {res}", speedup, factor, at_most=False)
    clean = row("clean 640x480")
    check("clean 640x480 median position error <= 0.05 cm", clean.pos_median_cm if clean else None, 0.05)
    check("clean 640x480 median heading error <= 0.05 deg", clean.hdg_median_deg if clean else None, 0.05)
    dist = row("distortion k1 -0.28 k2 0.08")
    check("distortion median position error <= 0.1 cm", dist.pos_median_cm if dist else None, 0.1)
    tilt = row("tilt 1.5/1.0 deg, in camera file")
    check("known tilt median position error <= 0.2 cm", tilt.pos_median_cm if tilt else None, 0.2)
    clut = row("clutter")
    check("clutter: % of in-view frames correct >= 99.5", clut.ok_percent if clut else None, 99.5, at_most=False)
    known = [r for r in rows if r.method == DEFAULT_METHOD and "not in file" not in r.case]
    check("false accepts (all cases but the unknown tilt) == 0", float(sum(r.wrong for r in known)), 0.0)
    return out


def _f(value: float | None, digits: int, width: int) -> str:
    return f"{'-':>{width}}" if value is None else f"{value:>{width}.{digits}f}"


def format_table(rows: list[Row], meta: dict[str, Any], goals: list[dict[str, Any]], notes: list[str]) -> str:
    lines = [
        f"bench/locate.py  seed {meta['seed']}  frames {meta['frames']} (2592x1944: {meta['frames_full']})  "
        f"OpenCV {meta['opencv']}, OpenCV threads {meta['cv_threads']}, CPUs {meta['cpus']}",
        f"beacon a={GEOMETRY.a} b={GEOMETRY.b} r={GEOMETRY.r} m at {BEACON_IN_WORLD.as_tuple()} in G, H {H} m, "
        f"h_cam {H_CAM} m, noise sigma {NOISE_SIGMA}, defocus {BLUR_640} px at 640 (scaled with width); "
        f"correct = within {100 * TOL_M:.0f} cm and {TOL_DEG:.0f} deg",
        "",
    ]
    head = (f"{'method':<10} {'frames':>6} {'inview':>6} {'found':>5} {'rej':>4} {'wrong':>5} {'FA%':>5} {'ok%':>6} "
            f"{'ms med':>7} {'ms p95':>7} {'pos med':>8} {'pos p95':>8} {'hdg med':>8} {'hdg p95':>8} "
            f"{'x time':>7} {'x pos':>6} {'x hdg':>6}")
    units = (f"{'':<10} {'':>6} {'':>6} {'':>5} {'':>4} {'':>5} {'':>5} {'':>6} {'':>7} {'':>7} {'cm':>8} {'cm':>8} "
             f"{'deg':>8} {'deg':>8} {'/disks':>7} {'/disks':>6} {'/disks':>6}")
    lines += [head, units]
    case = None
    for r in rows:
        if r.case != case:
            case = r.case
            lines.append(f"-- {case} (render {r.render_ms:.1f} ms/frame)")
        lines.append(
            f"{r.method:<10} {r.frames:>6} {r.in_view:>6} {r.found:>5} {r.rejected:>4} {r.wrong:>5} "
            f"{r.false_accept_percent:>5.1f} "
            f"{_f(r.ok_percent, 1, 6)} {r.ms_median:>7.3f} {r.ms_p95:>7.3f} {_f(r.pos_median_cm, 3, 8)} "
            f"{_f(r.pos_p95_cm, 3, 8)} {_f(r.hdg_median_deg, 3, 8)} {_f(r.hdg_p95_deg, 3, 8)} "
            f"{_f(r.time_ratio, 2, 7)} {_f(r.pos_ratio, 2, 6)} {_f(r.hdg_ratio, 2, 6)}"
        )
    lines += ["", f"targets ({DEFAULT_METHOD}):"]
    for g in goals:
        value = "-" if g["value"] is None else f"{g['value']:.4g}"
        lines.append(f"  {'PASS' if g['pass'] else 'MISS'}  {g['target']}: {value}")
    lines += ["", "notes:", *(f"  {n}" for n in notes)]
    return "\n".join(lines)


def collect_notes(rows: list[Row], clutter: Sequence[Clutter]) -> list[str]:
    notes = [f"clutter layout: {len(clutter)} items; its most beacon-like wrong disk triple has sides off by "
             f"{100 * nearest_wrong_triangle(clutter):.0f} % (the disks locator accepts up to "
             f"{100 * LocatorParams().side_tolerance:.0f} %)"]
    for r in rows:
        if r.method == DEFAULT_METHOD and r.wrong:
            notes.append(f"{r.case} / {r.method}: {r.wrong} wrong fixes, e.g. " + "; ".join(r.wrong_examples))
    for r in rows:
        if r.reasons:
            top = ", ".join(f"{k} x{v}" for k, v in r.reasons.items())
            notes.append(f"{r.case} / {r.method} rejections: {top}")
    return notes


def main(*, frames: int, frames_full: int, seed: int, as_json: bool, threads: int | None = None) -> int:
    def log(msg: str) -> None:
        print(msg, file=sys.stderr, flush=True)

    if threads is not None:
        cv2.setNumThreads(threads)

    start = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        cases = build_cases(frames, frames_full, seed, Path(tmp))
    rows: list[Row] = []
    for i, case in enumerate(cases):
        rows += run_case(case, seed + i, log)
    meta = {"seed": seed, "frames": frames, "frames_full": frames_full, "opencv": cv2.__version__,
            "cv_threads": cv2.getNumThreads(), "cpus": os.cpu_count(), "seconds": time.perf_counter() - start}
    goals = targets(rows)
    notes = collect_notes(rows, clutter_layout())
    if as_json:
        doc = {"meta": meta, "rows": [{**asdict(r), "ok_percent": r.ok_percent,
                                       "false_accept_percent": r.false_accept_percent} for r in rows],
               "targets": goals, "notes": notes}
        print(json.dumps(doc, indent=2))
    else:
        print(format_table(rows, meta, goals, notes))
        print(f"\n(total {meta['seconds']:.0f} s)")
    return 0


def parse_args(argv: Sequence[str] | None = None) -> argparse.Namespace:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--frames", type=int, default=200, help="poses per case (default 200)")
    parser.add_argument("--frames-full", type=int, default=None,
                        help="poses at 2592x1944 (default: --frames)")
    parser.add_argument("--seed", type=int, default=0, help="seed of poses, ceiling and noise (default 0)")
    parser.add_argument("--quick", action="store_true", help="20 frames per case (10 at 2592x1944): a smoke run")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.add_argument("--threads", type=int, default=None,
                        help="OpenCV threads (default: OpenCV's, one per CPU); 1 for a single-core robot")
    args = parser.parse_args(argv)
    if args.quick:
        args.frames, args.frames_full = 20, 10
    if args.frames < 1 or (args.frames_full is not None and args.frames_full < 1):
        parser.error("--frames and --frames-full must be >= 1")
    if args.threads is not None and args.threads < 1:
        parser.error("--threads must be >= 1")
    if args.frames_full is None:
        args.frames_full = args.frames
    args.frames_full = min(args.frames_full, args.frames)
    return args


if __name__ == "__main__":
    a = parse_args()
    sys.exit(main(frames=a.frames, frames_full=a.frames_full, seed=a.seed, as_json=a.json, threads=a.threads))
