"""The report of bench/locate.py: the targets the default method is held to, the table and its notes."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from bench.locate_bench.measure import TOL_DEG, TOL_M, Row
from bench.locate_bench.scenes import BEACON_IN_WORLD, BLUR_640, GEOMETRY, H_CAM, NOISE_SIGMA, H, nearest_wrong_triangle
from robot.beacon_locator import LocatorParams
from robot.locators import DEFAULT_METHOD
from swarm.sim.clutter import Clutter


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
