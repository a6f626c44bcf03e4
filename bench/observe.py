"""Benchmark of the offline observer (``swarm observe``): identification quality in the ideal and the
realistic world and on independent renders, and speed beside a same-run floor. All cases, one run.

Clips are simulated (``swarm.sim.overhead.make_clip``: robots wandering a 3 x 3 m arena, lamps, a
reflection, a light blinking a rhythm of its own, a board hiding part of the arena for the middle
third of the clip), written as MJPG video (as a USB camera sends it) and read back:

- ``ideal``: frame-locked LEDs, every frame on time, no lens, no compression, static distractors
  (``swarm.sim.realism.IDEAL``, for debugging);
- ``realistic`` (the default world): each LED on its own clock (rate within +-1 %, any sub-frame
  phase), exposure half a frame so a switch frame mixes both colours, capture jitter, 1 % dropped
  and 0.3 % doubled frames (missing or repeated in the video, unknown to the observer), JPEG at
  quality 75, a wide lens (k1 = -0.2; the observer gets the camera file, as ``--camera-file``), a
  moving glare, robots passing 3-5 cm apart.

Quality, scored as the independent data's README scores ``swarm observe``: a line is right when
within 6 px of its robot's LED; frames from a robot's first visible frame to its first right
line; recall after identification (visible robot-frames with a right line); wrong-id rate (lines
farther than 6 px from their robot); lines at a distractor (within 6 px of one, moving ones
included); median world error of the right lines.

Independent data: ``../shared/data/observer-async`` from the project's root (8 robots rendered by
other code: LEDs on their own clocks, dropped frames, lamps, a foreign blinker, a moving
reflection, an occluder), scored by its README's rule (recall over every visible robot-frame from
frame 60 on). Skipped, saying so, when absent.

Speed at 640x480, 8 and 40 robots, each world: frames per second of the whole offline pipeline as
``swarm observe`` runs it (decoding, spots, tracking, identification, JSON lines) beside a floor
measured in the same run on the same video: decoding plus one grey conversion, threshold and
contour pass per frame. ``swarm observe`` decodes ahead on a second thread (OpenCV decodes
without the GIL); the same pipeline with each frame decoded in turn on one thread is shown beside
it. Best of ``--repeats`` runs, alternating floor and pipelines.

    .venv/bin/python bench/observe.py [--repeats 3] [--frames 600] [--json]     # about 3 min
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
import tempfile
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from observer.blink_codes import load_blink_codes  # noqa: E402
from observer.evaluate import Quality, evaluate  # noqa: E402
from observer.homography import load_homography  # noqa: E402
from observer.observer import Observer, ObserverParams  # noqa: E402
from observer.video import observe_video  # noqa: E402
from swarm.core.camera import CameraInfo  # noqa: E402
from swarm.sim.overhead import IDEAL, REALISTIC, Clip, OverheadWorld, make_clip  # noqa: E402

WORLDS: dict[str, OverheadWorld] = {"ideal": IDEAL, "realistic": REALISTIC}
INDEPENDENT = ROOT.parent / "shared" / "data" / "observer-async"
TARGETS = {"recall": 0.995, "wrong": 0.0005, "f2id": 60, "ratio_8": 0.5, "ratio_40": 0.4}


@dataclass(frozen=True)
class Truth:
    id: str
    u: float
    v: float
    x: float
    y: float
    visible: bool


def lens_of(clip: Clip) -> CameraInfo | None:
    return clip.camera.camera_info() if clip.camera.K is not None else None


def write(clip: Clip, path: Path) -> Path:
    clip.write(path, "MJPG")
    return path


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
        cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        n += 1
    elapsed = time.perf_counter() - start
    cap.release()
    return n / elapsed


def run_observer(path: Path, codes: Sequence[object], H: object, fps: float, lens: CameraInfo | None,
                 ahead: bool = True) -> tuple[float, list[list[dict[str, float]]]]:
    """Pipeline fps and the lines of every frame, as ``swarm observe`` writes them (``ahead``:
    decoding on a thread of its own, as it does; else each frame in turn on one thread)."""
    cap = cv2.VideoCapture(str(path))
    observer = Observer(codes=codes, H_image_to_world=H, params=ObserverParams(fps=fps), lens=lens)  # type: ignore[arg-type]
    out = io.StringIO()
    summary = observe_video(cap, observer, out, fps=fps, ahead=ahead)
    cap.release()
    lines: list[list[dict[str, float]]] = [[] for _ in range(summary.frames)]
    for text in out.getvalue().splitlines():
        d = json.loads(text)
        lines[d["frame"]].append(d)
    return summary.fps, lines


def clip_quality(clip: Clip, path: Path) -> tuple[Quality, Quality, int]:
    """The clip's quality, the same over the LEDs not washed out by a glare, and how many robot-frames were."""
    _, lines = run_observer(path, clip.codes, clip.camera.H_image_to_world, clip.fps, lens_of(clip))
    lines += [[] for _ in range(len(clip) - len(lines))]
    distractors = [clip.distractor_px_at(i) for i in range(len(clip))]
    seen, washed = washed_out(path, clip.truth)
    return (evaluate(lines[:len(clip)], clip.truth, distractors), evaluate(lines[:len(clip)], seen, distractors),
            washed)


def washed_out(path: Path, truth: Sequence[Sequence[Any]], radius_px: float = 6.0, level: float = 245.0
               ) -> tuple[list[list[Truth]], int]:
    """The truth with every LED washed out by a glare made invisible, and how many robot-frames were:
    measured on the video itself, an LED is washed out when most of a circle of ``radius_px``
    (1.5 LED radii) around it is saturated (grey >= ``level``): no camera sees a light there."""
    cap = cv2.VideoCapture(str(path))
    ring = np.exp(1j * np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False))
    out: list[list[Truth]] = []
    washed = 0
    for rows in truth:
        ok, frame = cap.read()
        grey = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY) if ok else None
        kept = []
        for r in rows:
            visible = bool(r.visible)
            if visible and grey is not None:
                h, w = grey.shape
                u = np.clip(np.rint(r.u + radius_px * ring.real), 0, w - 1).astype(int)
                v = np.clip(np.rint(r.v + radius_px * ring.imag), 0, h - 1).astype(int)
                if float(np.mean(grey[v, u] >= level)) >= 0.5:
                    visible = False
                    washed += 1
            kept.append(Truth(r.id, r.u, r.v, r.x, r.y, visible))
        out.append(kept)
    cap.release()
    return out, washed


def independent_quality() -> Quality | None:
    folder = INDEPENDENT
    if not (folder / "video.avi").exists():
        return None
    codes = load_blink_codes(folder / "keys.yaml")
    H = load_homography(folder / "homography.yaml")
    meta = json.loads((folder / "meta.json").read_text())
    _, lines = run_observer(folder / "video.avi", codes, H, float(meta["fps"]), None)
    frames = int(meta["frames"])
    truth: list[list[Truth]] = [[] for _ in range(frames)]
    for text in (folder / "truth.jsonl").read_text().splitlines():
        d = json.loads(text)
        truth[d["frame"]].append(Truth(d["id"], d["u"], d["v"], d["x"], d["y"], bool(d["visible"])))
    distractors: list[list[tuple[float, float]]] = [[] for _ in range(frames)]
    for text in (folder / "distractors.jsonl").read_text().splitlines():
        d = json.loads(text)
        if d["visible"]:
            distractors[d["frame"]].append((d["u"], d["v"]))
    lines += [[] for _ in range(frames - len(lines))]
    return evaluate(lines[:frames], truth, [np.array(d).reshape(-1, 2) for d in distractors], recall_from=60)


def mark(ok: bool) -> str:
    return "met" if ok else "MISSED"


def row(name: str, q: Quality) -> str:
    f2id = q.max_frames_to_id
    return (f"  {name:<34}{'never' if f2id is None else f2id:>6}{100 * q.recall:>9.2f}{100 * q.wrong_rate:>9.3f}"
            f"{q.at_distractors:>7}{1e3 * q.world_err_median_m:>8.1f}")


def totals(qs: Sequence[Quality]) -> dict[str, float | int | None]:
    visible = sum(q.visible_after_id for q in qs)
    missed = sum(q.missed_after_id for q in qs)
    lines = sum(q.lines for q in qs)
    f2ids = [q.max_frames_to_id for q in qs]
    return {"recall": 1.0 - missed / visible if visible else 0.0,
            "wrong_rate": sum(q.wrong for q in qs) / max(lines, 1),
            "at_distractors": sum(q.at_distractors for q in qs),
            "max_frames_to_id": None if any(f is None for f in f2ids) else max(f for f in f2ids if f is not None),
            "world_err_median_m": max(q.world_err_median_m for q in qs)}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=3, help="speed runs per case, best kept (default 3)")
    ap.add_argument("--frames", type=int, default=600, help="frames of each quality clip (default 600)")
    ap.add_argument("--seeds", type=int, default=3, help="8-robot clips per world (default 3; 40 robots: 1)")
    ap.add_argument("--json", action="store_true", help="also print one JSON line of the figures")
    args = ap.parse_args()
    t_start = time.perf_counter()
    figures: dict[str, object] = {}
    results: dict[str, list[tuple[str, Quality]]] = {w: [] for w in WORLDS}
    speed: dict[str, dict[str, float]] = {}
    seen: dict[str, tuple[Quality, int]] = {}
    with tempfile.TemporaryDirectory(prefix="bench-observe-") as tmp:
        folder = Path(tmp)
        for wname, world in WORLDS.items():
            cases = [(8, seed) for seed in range(1, args.seeds + 1)] + [(40, 4)]
            for n, seed in cases:
                clip = make_clip(n, args.frames, seed=seed, world=world)
                path = write(clip, folder / f"{wname}-{n}-{seed}.avi")
                q, q_seen, washed = clip_quality(clip, path)
                results[wname].append((f"{wname} {n} robots seed {seed}", q))
                seen[f"{wname} {n} robots seed {seed}"] = (q_seen, washed)
                if seed in (1, 4):  # the speed cases: 8 and 40 robots
                    best_floor = best_pipe = best_one = 0.0
                    for _ in range(args.repeats):
                        best_floor = max(best_floor, floor_fps(path))
                        fps, _ = run_observer(path, clip.codes, clip.camera.H_image_to_world, clip.fps, lens_of(clip))
                        best_pipe = max(best_pipe, fps)
                        fps, _ = run_observer(path, clip.codes, clip.camera.H_image_to_world, clip.fps, lens_of(clip),
                                              ahead=False)
                        best_one = max(best_one, fps)
                    speed[f"{wname} {n} robots"] = {"pipeline_fps": best_pipe, "floor_fps": best_floor,
                                                    "ratio": best_pipe / best_floor, "one_thread_fps": best_one,
                                                    "one_thread_ratio": best_one / best_floor}
    independent = independent_quality()
    print(f"observe benchmark: MJPG clips of {args.frames} frames at 640x480, 30 fps (quality), best of "
          f"{args.repeats} runs (speed)")
    print(f"  {'clip':<34}{'f2id':>6}{'recall%':>9}{'wrong%':>9}{'@dist':>7}{'err mm':>8}{'seen%':>8}{'washed':>8}")
    for wname in WORLDS:
        for name, q in results[wname]:
            q_seen, washed = seen[name]
            print(f"{row(name, q)}{100 * q_seen.recall:>8.2f}{washed:>8}")
    if independent is not None:
        print(row("independent observer-async *", independent))
        print("  * ../shared/data/observer-async (other code's renders), recall over every visible robot-frame "
              "from frame 60")
    else:
        print(f"  (independent data not found at {INDEPENDENT}: skipped)")
    print("  seen%: recall over the LEDs not washed out by a glare (most of a circle of 1.5 LED radii around the\n"
          "  LED saturated in the video); washed: robot-frames the clip's truth counts visible that were")
    print(f"  {'totals':<34}{'f2id':>6}{'recall%':>9}{'wrong%':>9}{'@dist':>7}{'seen%':>16}")
    for wname in WORLDS:
        for n in (8, 40):
            t = totals([q for name, q in results[wname] if f" {n} robots" in name])
            ts = totals([seen[name][0] for name, _ in results[wname] if f" {n} robots" in name])
            print(f"  {f'{wname}, {n} robots':<34}{t['max_frames_to_id']!s:>6}{100 * t['recall']:>9.2f}"  # type: ignore[operator]
                  f"{100 * t['wrong_rate']:>9.3f}{t['at_distractors']:>7}{100 * ts['recall']:>16.2f}")  # type: ignore[operator]
    print(f"  {'speed':<34}{'pipeline fps':>14}{'floor fps':>11}{'ratio':>8}{'one thread':>12}{'ratio':>8}")
    for name, sp in speed.items():
        print(f"  {name:<34}{sp['pipeline_fps']:>14.0f}{sp['floor_fps']:>11.0f}{sp['ratio']:>8.2f}"
              f"{sp['one_thread_fps']:>12.0f}{sp['one_thread_ratio']:>8.2f}")
    print("  (pipeline: swarm observe, decoding ahead on a second thread; one thread: each frame decoded in turn)")
    print("  targets")
    groups = {w: totals([q for _, q in results[w]]) for w in WORLDS}
    if independent is not None:
        groups["independent"] = totals([independent])
    for gname, t in groups.items():
        f2id = t["max_frames_to_id"]
        for ok, text in [
            (f2id is not None and f2id <= TARGETS["f2id"], f"{gname}: every robot identified within 60 frames: {f2id}"),
            (t["recall"] >= TARGETS["recall"], f"{gname}: recall >= 99.5 %: {100 * t['recall']:.2f} %"),  # type: ignore[operator]
            (t["wrong_rate"] <= TARGETS["wrong"], f"{gname}: wrong ids <= 0.05 %: {100 * t['wrong_rate']:.3f} %"),  # type: ignore[operator]
            (t["at_distractors"] == 0, f"{gname}: no line at a distractor: {t['at_distractors']}"),
        ]:
            print(f"    [{mark(ok):>6}] {text}")
    for wname in WORLDS:
        r8, r40 = speed[f"{wname} 8 robots"]["ratio"], speed[f"{wname} 40 robots"]["ratio"]
        print(f"    [{mark(r8 >= TARGETS['ratio_8']):>6}] {wname}: 8 robots at least 0.5x the floor: {r8:.2f}")
        print(f"    [{mark(r40 >= TARGETS['ratio_40']):>6}] {wname}: 40 robots at least 0.4x the floor: {r40:.2f}")
    print(f"  (whole run {time.perf_counter() - t_start:.0f} s)")
    if args.json:
        figures["quality"] = {name: {**q.as_dict(), "recall_seen": seen[name][0].recall, "washed": seen[name][1]}
                              for w in WORLDS for name, q in results[w]}
        if independent is not None:
            figures["independent"] = independent.as_dict()
        figures["speed"] = speed
        figures["totals"] = groups
        print(json.dumps(figures, default=lambda v: None if isinstance(v, float) and math.isnan(v) else v))
    return 0


if __name__ == "__main__":
    np.seterr(all="ignore")
    sys.exit(main())
