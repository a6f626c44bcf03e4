"""Lights in the overhead camera's view that are not robots, over time (pure, seeded).

``default_distractors``: a steady lamp, a dim diffuse reflection and a light blinking a frame
pattern that is nobody's code, each just outside the arena (the ideal world's set). A realistic
world (swarm.sim.realism) adds, in ``DistractorScene``:

- ``ClockedBlinker``: the foreign blinker on a clock of its own (swarm.sim.led_clock), its blue and
  green intervals not whole numbers of frames, so its code is no robot's at any rate;
- ``MovingGlare``: a specular reflection of a lamp on the floor that drifts across the arena at a
  robot's speed, whitish, swelling and fading (bright enough to saturate);
- more steady lamps (``lamps``).

``DistractorScene.at`` resolves all of them for one exposure into the renderer's ``Distractor``
primitives (swarm.sim.overhead_render).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from swarm.sim.led_clock import LedClock
from swarm.sim.overhead_camera import Arena
from swarm.sim.overhead_render import Distractor


def random_pattern(rng: np.random.Generator, length: int = 29) -> tuple[int, ...]:
    """A blink pattern that is no robot's code: runs of 1..4 frames of alternating colours, irregular."""
    out: list[int] = []
    colour = 1
    while len(out) < length:
        out.extend([colour] * int(rng.integers(1, 5)))
        colour = -colour
    return tuple(out[:length])


def _outside(arena: Arena, side: int, rng: np.random.Generator) -> tuple[float, float]:
    """A random point 0.12..0.22 m outside ``side`` (0..3) of the arena."""
    x0, y0, x1, y1 = arena
    off = float(rng.uniform(0.12, 0.22))
    along = float(rng.uniform(0.15, 0.85))
    return [(x0 + along * (x1 - x0), y0 - off), (x1 + off, y0 + along * (y1 - y0)),
            (x0 + along * (x1 - x0), y1 + off), (x0 - off, y0 + along * (y1 - y0))][side]


def default_distractors(arena: Arena, rng: np.random.Generator) -> list[Distractor]:
    """A lamp, a reflection and a blinker, each just outside a random side of the arena."""
    out: list[Distractor] = []
    sides = rng.permutation(4)
    for kind, side in zip(("lamp", "reflection", "blinker"), sides[:3]):
        x, y = _outside(arena, int(side), rng)
        if kind == "lamp":
            out.append(Distractor("lamp", x, y, bgr=(170.0, 235.0, 255.0)))
        elif kind == "reflection":
            out.append(Distractor("reflection", x, y, bgr=(175.0, 190.0, 205.0)))
        else:
            out.append(Distractor("blinker", x, y, pattern=random_pattern(rng)))
    return out


@dataclass(frozen=True)
class ClockedBlinker:
    """A foreign LED at (x, y) (m, G) blinking blue and green on its own ``clock``."""

    x: float
    y: float
    clock: LedClock

    @staticmethod
    def random(x: float, y: float, rng: np.random.Generator, rate_error: float = 0.01) -> ClockedBlinker:
        """Intervals of 1.3..4.7 frames that are not whole numbers (at least 0.2 frame off one)."""
        def interval() -> float:
            whole = int(rng.integers(1, 5))
            return whole + float(rng.choice([-1.0, 1.0])) * float(rng.uniform(0.3, 0.7))

        return ClockedBlinker(x, y, LedClock.random(interval(), interval(), rng, rate_error))

    def at(self, tau: float, exposure_frames: float) -> Distractor:
        return Distractor("blinker", self.x, self.y, blue_share=self.clock.blue_share(tau, tau + exposure_frames))


def _bounce(p: float, lo: float, hi: float) -> float:
    """``p`` folded into [lo, hi] as a ball bouncing between two walls."""
    span = hi - lo
    q = (p - lo) % (2 * span)
    return lo + (q if q <= span else 2 * span - q)


@dataclass(frozen=True)
class MovingGlare:
    """A specular reflection drifting across ``region`` (x0, y0, x1, y1, m) from (x, y) with velocity
    (vx, vy) m/s, bouncing off the region's edges; its size (LED radii) and brightness swell and
    fade with period ``period_s``."""

    x: float
    y: float
    vx: float
    vy: float
    region: Arena
    size: float = 2.5
    brightness: float = 1.0
    period_s: float = 9.0
    phase: float = 0.0
    bgr: tuple[float, float, float] = (225.0, 240.0, 250.0)

    @staticmethod
    def random(arena: Arena, rng: np.random.Generator) -> MovingGlare:
        x0, y0, x1, y1 = arena
        speed = float(rng.uniform(0.08, 0.25))  # a robot's speed
        heading = float(rng.uniform(-math.pi, math.pi))
        return MovingGlare(x=float(rng.uniform(x0 + 0.3, x1 - 0.3)), y=float(rng.uniform(y0 + 0.3, y1 - 0.3)),
                           vx=speed * math.cos(heading), vy=speed * math.sin(heading),
                           region=(x0 + 0.1, y0 + 0.1, x1 - 0.1, y1 - 0.1), size=float(rng.uniform(2.0, 3.2)),
                           brightness=float(rng.uniform(0.9, 1.2)), period_s=float(rng.uniform(6.0, 12.0)),
                           phase=float(rng.uniform(0.0, 2 * math.pi)),
                           bgr=(float(rng.uniform(205, 235)), float(rng.uniform(225, 245)), 250.0))

    def position(self, t: float) -> tuple[float, float]:
        x0, y0, x1, y1 = self.region
        return _bounce(self.x + self.vx * t, x0, x1), _bounce(self.y + self.vy * t, y0, y1)

    def at(self, t: float) -> Distractor:
        swell = math.sin(2 * math.pi * t / self.period_s + self.phase)
        x, y = self.position(t)
        return Distractor("glare", x, y, bgr=self.bgr, size=self.size * (1.0 + 0.35 * swell),
                          brightness=max(self.brightness * (1.0 + 0.4 * swell), 0.2))


@dataclass
class DistractorScene:
    """Every distractor of a clip or a live camera: ``static`` ones, clocked blinkers, moving glares."""

    static: list[Distractor] = field(default_factory=list)
    blinkers: list[ClockedBlinker] = field(default_factory=list)
    glares: list[MovingGlare] = field(default_factory=list)

    def at(self, t: float, tau: float, exposure_frames: float) -> list[Distractor]:
        """The distractors of the exposure starting at ``t`` (s) = ``tau`` (nominal frames)."""
        return [*self.static, *(b.at(tau, exposure_frames) for b in self.blinkers), *(g.at(t) for g in self.glares)]

    def fixed_points(self) -> list[tuple[float, float]]:
        """Where the distractors that do not move are (m, G)."""
        return [(d.x, d.y) for d in self.static] + [(b.x, b.y) for b in self.blinkers]


def distractor_scene(arena: Arena, rng: np.random.Generator, *, led_async: bool, led_rate_error: float,
                     glare: bool, lamps: int) -> DistractorScene:
    """The default distractors (``default_distractors``), their blinker on its own clock when
    ``led_async``, plus a moving glare when ``glare`` and ``lamps`` steady lamps in all."""
    static = default_distractors(arena, rng)
    scene = DistractorScene(static=static)
    if led_async:
        blinker = next(d for d in static if d.kind == "blinker")
        scene.static = [d for d in static if d is not blinker]
        scene.blinkers.append(ClockedBlinker.random(blinker.x, blinker.y, rng, led_rate_error))
    for i in range(max(lamps - 1, 0)):
        x, y = _outside(arena, int(rng.integers(4)), rng)
        scene.static.append(Distractor("lamp", x, y, bgr=(190.0, 225.0, 250.0), size=0.8 + 0.3 * (i % 2)))
    if glare:
        scene.glares.append(MovingGlare.random(arena, rng))
    return scene
