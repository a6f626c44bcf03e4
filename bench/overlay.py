"""Benchmark of the observer's overlay: its cost per frame beside tracking alone (a ratio).

Simulated 640x480 overhead clips with 8, 40 and 100 robots (the LARS anchor: 100 robots at 35 fps;
issue 16's target: tracking at >= 60 fps with 100); each robot publishes 3 classes in its
own frame (a path LINESTRING, an uncertainty POLYGON, neighbours as a MULTIPOINT), 2 symbols
(a state name, a gauge) and log lines. For each frame: ``Observer.process`` (tracking alone, the
baseline measured in the same run), then ``draw_overlay`` on its reports; both timed with
time.perf_counter over the same frames once identification is done; frames per second of each,
and the labels the overlay hid because robots crowded (observer.declutter).

    .venv/bin/python bench/overlay.py [--frames 150]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from observer.observer import Observer  # noqa: E402
from observer.overlay import DrawStats, OverlaySettings, draw_overlay  # noqa: E402
from swarm.core.messages import Log, Symbol, Viz, VizItem  # noqa: E402
from swarm.sim.overhead import make_clip  # noqa: E402

T = 1_700_000_000_000_000_000


def robot_layers(ids: list[str]) -> tuple[dict[tuple[str, str], Viz], dict[tuple[str, str], Symbol],
                                          dict[str, list[Log]]]:
    viz, symbols, logs = {}, {}, {}
    for rid in ids:
        viz[(rid, "path")] = Viz(t=T, frame="robot", items=[VizItem(
            wkt="LINESTRING (0 0, 0.1 0.01, 0.2 0.04, 0.3 0.09)", style={"width": 2.0}, label="cruise")])
        ring = ", ".join(f"{0.03 * np.cos(a):.4f} {0.02 * np.sin(a):.4f}"
                         for a in np.linspace(0, 2 * np.pi, 17)[:-1])
        first = ring.split(", ")[0]
        viz[(rid, "uncertainty")] = Viz(t=T, frame="robot", items=[VizItem(
            wkt=f"POLYGON (({ring}, {first}))", style={"alpha": 0.6, "fill": True}, label="95 %")])
        viz[(rid, "neighbours")] = Viz(t=T, frame="robot", items=[VizItem(
            wkt="MULTIPOINT ((0.3 0.1), (-0.2 0.25), (0.1 -0.4))", label="neighbours")])
        symbols[(rid, "mode")] = Symbol(t=T, kind="text", text="cruise")
        symbols[(rid, "fix-rate")] = Symbol(t=T, kind="gauge", values=[8.0], lo=0.0, hi=10.0)
        logs[rid] = [Log(t=T, level="info", text="behaviour return -> cruise")]
    return viz, symbols, logs


def measure(n: int, frames: int) -> tuple[float, float, int, float]:
    # 100 robots do not fit apart in the 3 x 3 m arena: a 4.5 m one, seen by the same 640x480 camera
    arena = (0.0, 0.0, 3.0, 3.0) if n <= 40 else (0.0, 0.0, 4.5, 4.5)
    clip = make_clip(n, frames + 90, seed=n, distractors=True, occluder=False, arena=arena)
    images = [clip.frame(i) for i in range(len(clip))]
    obs = Observer(codes=clip.codes, H_image_to_world=clip.camera.H_image_to_world)
    viz, symbols, logs = robot_layers([k.id for k in clip.codes])
    settings = OverlaySettings()
    track_s, draw_s, drawn, hidden = 0.0, 0.0, 0, 0
    for i, image in enumerate(images):
        t0 = time.perf_counter()
        reports = obs.process(image, i / clip.fps)
        t1 = time.perf_counter()
        if i < 90:
            continue  # identification first: then every robot has layers to draw
        stats = DrawStats()
        draw_overlay(image, H_image_to_world=clip.camera.H_image_to_world, robots=reports, viz=viz,
                     symbols=symbols, logs=logs, settings=settings, stats=stats)
        t2 = time.perf_counter()
        track_s += t1 - t0
        draw_s += t2 - t1
        drawn += sum(1 for r in reports if r.id is not None)
        hidden += stats.labels_hidden
    return 1e3 * track_s / frames, 1e3 * draw_s / frames, drawn // frames, hidden / frames


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=150)
    args = ap.parse_args()
    print(f"overlay benchmark: 640x480, {args.frames} frames after identification, 3 classes + 2 symbols + logs each")
    print(f"  {'robots':>6}  {'drawn':>5}  {'tracking ms':>11}  {'fps':>5}  {'overlay ms':>10}  {'fps':>5}"
          f"  {'overlay / tracking':>18}  {'labels hidden':>13}")
    for n in (8, 40, 100):
        track, draw, drawn, hidden = measure(n, args.frames)
        print(f"  {n:>6}  {drawn:>5}  {track:>11.2f}  {1e3 / track:>5.0f}  {draw:>10.2f}  {1e3 / draw:>5.0f}"
              f"  {draw / track:>17.1f}x  {hidden:>13.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
