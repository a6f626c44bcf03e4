"""The measurement of bench/locate.py: a case's frames rendered once, each method timed and scored on them.

A fix is correct within ``TOL_M`` and ``TOL_DEG`` of the true pose, else wrong (a false accept);
a ``NoBeacon`` is a rejection, counted by its reason. Ratios are against the default method
(``robot.locators.DEFAULT_METHOD``) in the same case.
"""

from __future__ import annotations

import gc
import math
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from bench.aruco_baseline import ArucoLocator, Solver
from bench.locate_bench.scenes import (
    BEACON_IN_WORLD,
    GEOMETRY,
    H_CAM,
    SIM,
    Case,
    H,
    beacon_outline,
    marker_outline,
    outline_in_view,
    render_params,
)
from robot.beacon_locator import BeaconFix, NoBeacon
from robot.locators import DEFAULT_METHOD, make_locator
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.geometry import angle_diff
from swarm.sim.aruco_marker import ArucoMarker
from swarm.sim.render import CeilingRenderer

U8Image = npt.NDArray[np.uint8]
Locate = Callable[[U8Image], BeaconFix | NoBeacon]

TOL_M, TOL_DEG = 0.05, 5.0  # a fix is "correct" within 5 cm and 5 deg of truth
ARUCO_METHODS: dict[str, tuple[Solver, int | None]] = {  # solver, sub-pixel window (None: OpenCV's)
    "aruco": ("fit", None), "aruco-pnp": ("pnp", None), "aruco-w15": ("fit", 15),
}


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
