"""The world of bench/sites.py: its lighting cases, the robots' self-positionings, and the frames learned and asked.

Every frame is rendered by the sim's site views (``swarm.sim.ceilings``) at 640x480 and reduced
to ``SIZE`` (320x240, the paper's size), at a pose drawn around the site's with the paper's
self-positioning accuracy (``SIGMA_XY``, ``SIGMA_THETA``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from robot.sites.features import Features
from robot.sites.learning import learn
from robot.sites.model import SitesMap
from robot.sites.recognition import DEFAULT_FEATURES
from swarm.core.geometry import Pose2
from swarm.sim.auto_exposure import AutoExposure
from swarm.sim.ceilings import SPOTS, UNKNOWN, LightState, SiteViews
from swarm.sim.lighting import LIGHTINGS, PAPER_LIGHTINGS

SIGMA_XY = 0.024  # m: the paper's self-positioning accuracy
SIGMA_THETA = math.radians(1.3)
SIZE = (320, 240)


@dataclass(frozen=True)
class Case:
    """A lighting case of the bench: its name, what it is, and how a query's frame is lit."""

    name: str
    description: str
    lighting: str
    auto_exposure: bool = False  # the camera's auto-exposure, settled (or a frame behind, ``lag``)
    failing: str = ""  # the tube nearest the site: "dark" or "flicker"
    daylight: tuple[float, float] = (1.0, 1.0)  # the time of day: the daylight's factor, drawn
    lamp_level: float = 1.0
    noise: float = 0.0  # extra sensor noise on the 320x240 query, grey levels (sigma): a noisier camera


NOISY = 3.5  # grey levels at 320x240: the independent renders' noise (3.3-4.3 measured), the sim's is about 1


CASES: tuple[Case, ...] = (
    *(Case(x.name, x.description, x.name) for x in LIGHTINGS if x.name in PAPER_LIGHTINGS),
    Case("C6", "lamps dimmed to 35 %, auto-exposure", "C6", True),
    Case("C7", "lamps off, morning sun (daylight x2.4), auto-exposure", "C7", True),
    Case("C8", "lamps off, dusk (daylight x0.3), auto-exposure", "C8", True),
    Case("tube", "C1, the tube nearest the site dark, auto-exposure", "C1", True, failing="dark"),
    Case("flick", "C1, that tube flickering, exposure metered a frame before", "C1", True, failing="flicker"),
    Case("day", "C2 through the day (daylight x0.4..1.6), lamps at 90 %, auto-exposure", "C2", True,
         daylight=(0.4, 1.6), lamp_level=0.9),
    Case("C3n", f"C3 through a noisier sensor (sigma {NOISY} grey levels at 320x240)", "C3", noise=NOISY),
    Case("C5n", f"C5 through a noisier sensor (sigma {NOISY} grey levels at 320x240)", "C5", noise=NOISY),
)


def jitter(pose: Pose2, rng: np.random.Generator) -> Pose2:
    return Pose2(pose.x + rng.normal(0, SIGMA_XY), pose.y + rng.normal(0, SIGMA_XY),
                 pose.theta + rng.normal(0, SIGMA_THETA))


def learning_frames(views: SiteViews, spots: dict[str, Pose2], rng: np.random.Generator) -> dict[str, np.ndarray]:
    """One self-positioned frame of each site under C1, as the paper (the camera's auto-exposure
    settled, as a robot learns)."""
    return {name: views.render(jitter(pose, rng), "C1", SIZE, auto_exposure=AutoExposure())
            for name, pose in spots.items()}


def learn_map(frames: dict[str, np.ndarray], features: Features = DEFAULT_FEATURES) -> SitesMap:
    m = SitesMap()
    for name, frame in frames.items():
        m = learn(m, name, frame, n=3, k=64, shift=32, learned_at="bench", features=features).map
    return m


def nearest_lamp(views: SiteViews, pose: Pose2) -> int:
    lamps = views.scene.lamps
    return min(range(len(lamps)), key=lambda i: math.hypot(lamps[i].x - pose.x, lamps[i].y - pose.y))


def query(views: SiteViews, case: Case, pose: Pose2, rng: np.random.Generator) -> np.ndarray:
    """One frame of ``case`` at a self-positioning near ``pose``."""
    failing = nearest_lamp(views, pose) if case.failing else -1
    day = float(rng.uniform(*case.daylight))
    state = LightState(case.lighting, lamp_level=case.lamp_level, daylight=day, failing=failing,
                       failing_level=0.0 if case.failing == "dark" else 1.0)
    at = jitter(pose, rng)
    if case.failing == "flicker":  # the tube strikes or not; the camera metered a frame of the other state
        lit = bool(rng.random() < 0.5)
        ae = AutoExposure()
        views.render(at, replace(state, failing_level=0.0 if lit else 1.0), SIZE, auto_exposure=ae)
        return views.render(at, replace(state, failing_level=1.0 if lit else 0.0), SIZE, auto_exposure=ae,
                            settle=False)
    frame = views.render(at, state, SIZE, auto_exposure=AutoExposure() if case.auto_exposure else None)
    if case.noise <= 0.0:
        return frame
    noisy = frame.astype(np.float32) + rng.normal(0.0, case.noise, frame.shape).astype(np.float32)
    out: np.ndarray = np.clip(noisy + 0.5, 0, 255).astype(np.uint8)
    return out


Query = tuple[str, str | None, np.ndarray]  # case, the true site (None: an unknown place), the frame


def queries(views: SiteViews, repeats: int, rng: np.random.Generator, spots: dict[str, Pose2] = SPOTS,
            unknown: dict[str, Pose2] = UNKNOWN) -> list[Query]:
    out: list[Query] = []
    for case in CASES:
        for name, pose in spots.items():
            out += [(case.name, name, query(views, case, pose, rng)) for _ in range(repeats)]
        for pose in unknown.values():
            out += [(case.name, None, query(views, case, pose, rng)) for _ in range(2)]
    return out
