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
import json
import os
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path

import cv2

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from bench.locate_bench.measure import Row, run_case  # noqa: E402
from bench.locate_bench.report import collect_notes, format_table, targets  # noqa: E402
from bench.locate_bench.scenes import build_cases, clutter_layout  # noqa: E402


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
