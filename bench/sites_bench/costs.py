"""The costs of bench/sites.py: time per recognition among 4, 8 and 20 sites, beside one template correlation.

One core is the target's (the bench sets OpenCV's threads); the same-run baseline is one 64x64
template correlated over the whole 320x240 image (the paper's unit cost "t"), so a busy machine
shows in the unit, not only in the milliseconds.
"""

from __future__ import annotations

import math
import statistics
import time
from typing import Any

import numpy as np

from bench.sites_bench.cases import SIZE, jitter, learn_map, learning_frames
from robot.sites.correlation import best_match
from robot.sites.model import SitesMap
from robot.sites.recognition import METHODS, Params, Recognizer
from swarm.core.geometry import Pose2
from swarm.sim.ceilings import SiteViews

PAPER_S_4 = 2.8  # s, one site among 4 with 3 templates each (the paper's implementation of S)
PAPER_S_20 = 16.0
SITE_COUNTS = (4, 8, 20)


def median_ms(rec: Recognizer, images: list[np.ndarray], rounds: int = 3) -> float:
    rec.recognize(images[0])
    times = []
    for _ in range(rounds):
        for image in images:
            start = time.perf_counter()
            rec.recognize(image)
            times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def unit_ms(image: np.ndarray, rounds: int = 30) -> float:
    """The same-run baseline: one 64x64 template correlated over the whole 320x240 image."""
    patch = np.ascontiguousarray(image[88:152, 128:192])
    best_match(image, patch)
    times = []
    for _ in range(rounds):
        start = time.perf_counter()
        best_match(image, patch)
        times.append((time.perf_counter() - start) * 1e3)
    return statistics.median(times)


def costs(views: SiteViews, rng: np.random.Generator) -> dict[str, Any]:
    # 20 places over the ceiling, seeded, headings free: a site each
    spots = {f"c{i:02d}": Pose2(float(rng.uniform(-1.0, 4.0)), float(rng.uniform(-1.0, 4.0)),
                                float(rng.uniform(-math.pi, math.pi))) for i in range(20)}
    m20 = learn_map(learning_frames(views, spots, rng))
    images = [views.render(jitter(pose, rng), "C1", SIZE) for pose in list(spots.values())[:10]]
    out: dict[str, Any] = {"unit_ms": unit_ms(images[0])}
    for n in SITE_COUNTS:
        m = SitesMap(m20.width, m20.height, dict(list(m20.sites.items())[:n]))
        for method in METHODS:
            out[f"{method}_{n}_ms"] = median_ms(Recognizer(m, Params(method=method)), images)
        out[f"S2flat_{n}_ms"] = median_ms(Recognizer(m, Params(method="S2", pyramid=False)), images)
        out[f"S2grey_{n}_ms"] = median_ms(Recognizer(m, Params(method="S2", features="grey")), images)
        out[f"gain_{n}"] = out[f"S_{n}_ms"] / out[f"S2_{n}_ms"]
    out["paper_gain"] = SIZE[0] * SIZE[1] / 32**2
    return out
