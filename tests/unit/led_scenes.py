"""Synthetic LED scenes for the tracker's tests: robots gliding over the overhead image, each
LED on its own clock (a rate off the camera's, a sub-frame phase, half-frame exposure), and
what id the tracker reports at each robot, frame by frame."""


from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from observer.blink_codes import generate_blink_codes
from observer.tracker import IdentityTracker, TrackerParams
from swarm.sim.overhead import default_overhead_camera

CODES = generate_blink_codes(8)
H = default_overhead_camera().H_image_to_world
FPS = 30.0
EXPOSURE = 0.5  # of a frame


def blue_share(blue: int, green: int, position: float, rate: float) -> float:
    """Share of an exposure (centred on LED pattern ``position``, LED frames) during which the LED is blue."""
    period = blue + green
    half = 0.5 * EXPOSURE * rate

    def blue_time(s: float) -> float:  # LED frames of blue in [0, s)
        n, r = divmod(s, period)
        return n * blue + min(r, blue)

    return (blue_time(position + half) - blue_time(position - half)) / (2 * half)


@dataclass
class Robot:
    code: int
    start: tuple[float, float]
    vel: tuple[float, float]  # pixels per second
    phase: float  # LED frames at frame 0
    rate: float = 1.0  # LED frames per camera frame

    def at(self, f: float) -> tuple[float, float]:
        return self.start[0] + self.vel[0] * f / FPS, self.start[1] + self.vel[1] * f / FPS

    def share(self, f: float) -> float:
        k = CODES[self.code]
        return blue_share(k.blue, k.green, self.phase + f * self.rate, self.rate)


def logit(share: float, rng: np.random.Generator | None = None) -> float:
    """The default classifier's logit of a spot with this blue share (pure colours at about +-2)."""
    return -2.0 + 4.0 * share + (0.0 if rng is None else float(rng.normal(0.0, 0.1)))


def make(**params: float) -> IdentityTracker:
    return IdentityTracker(codes=CODES, H_image_to_world=H, px_per_m=140.0, params=TrackerParams(**params))  # type: ignore[arg-type]


Hidden = Callable[[int, int], bool]


def run(tr: IdentityTracker, robots: list[Robot], frames: range, hidden: Hidden = lambda f, i: False,
        extra: Callable[[int], list[tuple[float, float, float]]] = lambda f: [], *, drops: frozenset[int] = frozenset(),
        seed: int = 0, time_of: Callable[[int], float] = lambda f: f) -> list[dict[int, str | None]]:
    """Step the tracker; per camera frame (``drops``: frames the camera lost, unknown to the tracker), which
    id (or None) the reported track at each visible robot carries. ``extra``: other lights (u, v, share)."""
    rng = np.random.default_rng(seed)
    out = []
    for f in frames:
        if f in drops:
            continue
        s = time_of(f)
        spots = [(*r.at(s), r.share(s)) for i, r in enumerate(robots) if not hidden(f, i)] + extra(f)
        uv = np.array([p[:2] for p in spots]).reshape(-1, 2)
        lg = np.array([logit(p[2], rng) for p in spots])
        tr.step(f / FPS, 1, uv, lg, np.zeros((len(spots), 3)))
        T = tr.table
        seen = tr.seen_rows()
        shown, uv = tr.reported(seen)
        ids: dict[int, str | None] = {}
        for i, r in enumerate(robots):
            if hidden(f, i) or len(seen) == 0:
                continue
            d = np.hypot(*(uv - np.array(r.at(s))).T)
            j = int(d.argmin())
            ids[i] = CODES[int(T.code[seen[j]])].id if shown[j] and d[j] < 3 else None
        out.append(ids)
    return out


def spread(n: int, seed: int = 0, rate_error: float = 0.01) -> list[Robot]:
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        vx, vy = (float(a) for a in rng.uniform(-20, 20, 2))
        out.append(Robot(i, (100.0 + 110 * (i % 4), 120.0 + 120 * (i // 4)), (vx, vy),
                         float(rng.uniform(0, CODES[i].period)), 1.0 + float(rng.uniform(-rate_error, rate_error))))
    return out


def wrong(seen: list[dict[int, str | None]]) -> int:
    return sum(1 for ids in seen for i, v in ids.items() if v is not None and v != CODES[i].id)
