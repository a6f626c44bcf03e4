"""Benchmark of the offline observer (``swarm observe``): speed beside a same-run floor, and identification quality.

Every clip is simulated (``swarm.sim.overhead.make_clip``: robots wandering a 3 x 3 m arena, a
lamp, a reflection and a light blinking a pattern of its own just outside it, a board hiding part
of the arena for the middle third of the clip), written as an mp4v video, and read back.

Speed, at 640x480 and 1280x720 with 8 and 40 robots: frames per second of the whole offline
pipeline as ``swarm observe`` runs it (decoding, spots, tracking, identification, JSON lines),
beside a floor measured in the same run on the same video: decoding plus one grey conversion,
threshold and connected-components pass per frame (cv2.connectedComponentsWithStats at full
resolution). Best of ``--repeats`` runs each, alternating floor and pipeline; the ratio is
pipeline fps / floor fps.

Quality, on clips with ground truth: frames from a robot's first visible frame to its first
right line; identity recall after that (share of the visible robot-frames with a line carrying
the right id within 6 px); wrong-id rate (lines farther than 6 px from their robot); lines at
distractors; world position error of the right lines.

    .venv/bin/python bench/observe.py [--repeats 3] [--json] [--world realistic|ideal]
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from observer.evaluate import Quality, evaluate  # noqa: E402
from observer.observer import Observer, ObserverParams  # noqa: E402
from swarm.cli.observe import observe_video  # noqa: E402
from swarm.sim.overhead import IDEAL, REALISTIC, Clip, default_overhead_camera, make_clip  # noqa: E402

SIZES = {"640x480": (640, 480), "1280x720": (1280, 720)}


WORLD = REALISTIC  # --world


def clip_file(folder: Path, name: str, n: int, frames: int, size: tuple[int, int], seed: int) -> tuple[Path, Clip]:
    camera = default_overhead_camera(width=size[0], height=size[1], distortion=WORLD.distortion)
    clip = make_clip(n, frames, seed=seed, camera=camera, world=WORLD)
    path = folder / f"{name}.mp4"
    clip.write(path, "mp4v")
    return path, clip


def floor_fps(path: Path) -> float:
    cap = cv2.VideoCapture(str(path))
    n = 0
    start = time.perf_counter()
    while True:
        ok, frame = cap.read()
        if not ok:
            break
        grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        _, binary = cv2.threshold(grey, 128, 255, cv2.THRESH_BINARY)
        cv2.connectedComponentsWithStats(binary)
        n += 1
    elapsed = time.perf_counter() - start
    cap.release()
    return n / elapsed


def pipeline(path: Path, clip: Clip) -> tuple[float, str]:
    cap = cv2.VideoCapture(str(path))
    observer = Observer(keys=clip.keys, H_image_to_world=clip.camera.H_image_to_world,  # type: ignore[arg-type]
                        params=ObserverParams(fps=clip.fps))
    out = io.StringIO()
    summary = observe_video(cap, observer, out, fps=clip.fps)
    cap.release()
    return summary.fps, out.getvalue()


def quality(text: str, clip: Clip) -> Quality:
    lines: list[list[dict]] = [[] for _ in range(len(clip))]
    for line in text.splitlines():
        d = json.loads(line)
        lines[d["frame"]].append(d)
    return evaluate(lines, clip.truth, clip.distractor_px)


def mark(ok: bool) -> str:
    return "met" if ok else "MISSED"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3, help="speed runs per case, best kept (default 3)")
    ap.add_argument("--frames", type=int, default=300, help="frames of each speed clip (default 300)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    ap.add_argument("--world", choices=["realistic", "ideal"], default="realistic",
                    help="the simulated world (swarm.sim.realism; default realistic: LED clocks, drops, lens, JPEG...)")
    args = ap.parse_args()
    global WORLD
    WORLD = REALISTIC if args.world == "realistic" else IDEAL
    figures: dict[str, object] = {}
    qualities: list[tuple[str, Quality]] = []
    t_start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="bench-observe-") as tmp:
        folder = Path(tmp)
        print(f"observe benchmark: mp4v clips of {args.frames} frames, best of {args.repeats} runs")
        print(f"  {'case':<22}{'pipeline fps':>14}{'floor fps':>12}{'ratio':>8}   (ms/frame pipeline, floor)")
        speed: dict[str, dict[str, float]] = {}
        for size_name, size in SIZES.items():
            for n in (8, 40):
                name = f"{size_name} {n} robots"
                path, clip = clip_file(folder, f"speed-{size_name}-{n}", n, args.frames, size, seed=100 + n)
                best_floor = best_pipe = 0.0
                text = ""
                for _ in range(args.repeats):
                    best_floor = max(best_floor, floor_fps(path))
                    fps, text = pipeline(path, clip)
                    best_pipe = max(best_pipe, fps)
                speed[name] = {"pipeline_fps": best_pipe, "floor_fps": best_floor, "ratio": best_pipe / best_floor}
                qualities.append((f"speed clip {name}", quality(text, clip)))
                print(f"  {name:<22}{best_pipe:>14.0f}{best_floor:>12.0f}{best_pipe / best_floor:>8.2f}"
                      f"   ({1e3 / best_pipe:.2f}, {1e3 / best_floor:.2f})")
        figures["speed"] = speed
        cases = [("640x480 8 robots seed 1", 8, 900, SIZES["640x480"], 1),
                 ("640x480 8 robots seed 2", 8, 900, SIZES["640x480"], 2),
                 ("640x480 8 robots seed 3", 8, 900, SIZES["640x480"], 3),
                 ("640x480 40 robots seed 4", 40, 600, SIZES["640x480"], 4),
                 ("1280x720 40 robots seed 5", 40, 600, SIZES["1280x720"], 5)]
        for name, n, frames, size, seed in cases:
            path, clip = clip_file(folder, f"quality-{seed}", n, frames, size, seed)
            _, text = pipeline(path, clip)
            qualities.append((f"{name}, {frames} frames", quality(text, clip)))
    print("  identification quality (6 px radius; distractors: lamp, reflection, unknown blinker; occluder)")
    print(f"  {'clip':<44}{'max f2id':>9}{'recall %':>10}{'wrong %':>9}{'at dist':>8}{'err mm':>8}{'p95 mm':>8}")
    for name, q in qualities:
        f2id = q.max_frames_to_id
        print(f"  {name:<44}{'never' if f2id is None else f2id:>9}{100 * q.recall:>10.3f}"
              f"{100 * q.wrong_rate:>9.3f}{q.at_distractors:>8}{1e3 * q.world_err_median_m:>8.2f}"
              f"{1e3 * q.world_err_p95_m:>8.2f}")
    figures["quality"] = {name: q.as_dict() for name, q in qualities}
    visible = sum(q.visible_after_id for _, q in qualities)
    missed = sum(q.missed_after_id for _, q in qualities)
    lines = sum(q.lines for _, q in qualities)
    wrong = sum(q.wrong for _, q in qualities)
    at_dist = sum(q.at_distractors for _, q in qualities)
    f2ids = [q.max_frames_to_id for _, q in qualities]
    worst = None if any(f is None for f in f2ids) else max(f for f in f2ids if f is not None)
    errs = [q.world_err_median_m for _, q in qualities]
    recall = 1.0 - missed / visible if visible else 0.0
    s = speed
    print("  targets")
    for ok, text in [
        (s["640x480 8 robots"]["pipeline_fps"] >= 250, f"640x480, 8 robots >= 250 fps: "
                                                       f"{s['640x480 8 robots']['pipeline_fps']:.0f}"),
        (s["640x480 40 robots"]["pipeline_fps"] >= 150, f"640x480, 40 robots >= 150 fps: "
                                                        f"{s['640x480 40 robots']['pipeline_fps']:.0f}"),
        (all(v["ratio"] >= 0.5 for k, v in s.items() if k.startswith("640x480")),
         "640x480 at least half the floor's speed: ratios "
         + ", ".join(f"{v['ratio']:.2f}" for k, v in s.items() if k.startswith("640x480"))),
        (worst is not None and worst <= 60, f"every robot identified within 60 frames of first visible: worst {worst}"),
        (recall >= 0.995, f"recall after identification >= 99.5 %: {100 * recall:.3f} % ({missed} of {visible} "
                          "robot-frames missed)"),
        (wrong <= 0.001 * lines, f"wrong ids <= 0.1 %: {100 * wrong / max(lines, 1):.4f} % ({wrong} of {lines} lines)"),
        (at_dist == 0, f"no line at a distractor: {at_dist}"),
        (max(errs) <= 0.01, f"median world error <= 1 cm: {1e3 * max(errs):.2f} mm (worst clip)"),
    ]:
        print(f"    [{mark(ok):>6}] {text}")
    print("  (1280x720 ratios, no target: "
          + ", ".join(f"{v['ratio']:.2f}" for k, v in s.items() if k.startswith("1280x720"))
          + f"; whole run {time.perf_counter() - t_start:.0f} s)")
    if args.json:
        figures["totals"] = {"recall": recall, "wrong": wrong, "lines": lines, "at_distractors": at_dist,
                             "max_frames_to_id": worst, "world_err_median_m_worst": max(errs)}
        print(json.dumps(figures, default=lambda v: None if isinstance(v, float) and math.isnan(v) else v))
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
