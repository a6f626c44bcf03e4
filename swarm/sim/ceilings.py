"""Ceilings with fixtures at self-positioning sites, and their lighting. Pure: arrays in and out.

The simulated ceiling is an albedo map (the renderer's tile texture divided by its mean level,
with fixtures painted in) times an illumination field, plus the lamps' own light:

- fixtures (``Fixture``): lamps (a diffuser in a dark housing; lit, it saturates; off, it is a
  grey panel), ventilation grilles, access panels, smoke detectors, ducts and exit signs;
- sites (``SPOTS``): robot poses in G near the arena's walls, outside the beacon's area, each with
  its own group of fixtures; s1/s4 and s2/s3 are look-alikes (the same fixtures, one detail
  differs) and ``DECOYS`` are unknown places with the look-alikes' common fixtures;
- a second building for benches and tests (``HALL_SPOTS``, ``hall_fixtures``,
  ``default_site_views(hall=True)``): one array of bare tubes on the tile grid (off, a tube all
  but vanishes), sites told apart by one small detail each, unknown places under the same tubes;
- lighting (``LIGHTINGS``), the paper's five configurations: C1 every lamp on, curtains closed;
  C2 every lamp on plus daylight; C3 only the eastern lamps (x > 1.5 m); C4 only the western
  ones; C5 every lamp off, daylight only; and beyond the paper: C6 every lamp dimmed to 35 %,
  C7 a bright morning (lamps off, strong daylight), C8 dusk (lamps off, little daylight).
  Daylight comes through windows along the y = -0.3 m wall and falls off away from it; each
  lamp lights the ceiling around it;
- effects on a lighting at one instant (``LightState``): every lamp's output (aged or dimmed
  tubes), one failing tube (dark, or flickering from frame to frame) and the daylight's level
  through the day (``light_at``: the simulator's ``scene.*`` keys). The camera's auto-exposure
  is ``swarm.sim.auto_exposure.AutoExposure``.

``CeilingScene.texture(state)`` gives the renderer's texture under one lighting state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2
from swarm.sim.auto_exposure import AutoExposure
from swarm.sim.config import SimConfig
from swarm.sim.lighting import Lighting, lighting
from swarm.sim.render import CeilingRenderer

U8Image = npt.NDArray[np.uint8]
F32Image = npt.NDArray[np.float32]
LAMP_ON_LEVEL = 250.0
# A lit tube's near field: the ceiling beside a lamp gets light at grazing incidence from its
# whole length, which falls off within a few tens of cm of the fixture (the scalloping of a lit
# ceiling). (amplitude relative to the far glow at the lamp, reach in m) by kind: a bare tube on a
# batten lights the ceiling around it strongly, a recessed diffuser in its housing less.
NEAR_FIELD: dict[str, tuple[float, float]] = {"tube": (6.0, 0.15), "lamp": (2.5, 0.15)}
FixtureKind = Literal["lamp", "tube", "grille", "panel", "detector", "duct", "sign"]


@dataclass(frozen=True)
class Fixture:
    """A fixture on the ceiling: centre (x, y) in G, ``length`` along ``theta``, ``width`` across (m)."""

    kind: FixtureKind
    x: float
    y: float
    length: float = 0.6
    width: float = 0.3
    theta: float = 0.0


@dataclass(frozen=True)
class LightState:
    """What lights the ceiling at one instant: a lighting configuration and the effects on it.

    ``failing`` is the index of one lamp in ``CeilingScene.lamps`` (-1: none) whose output is
    ``failing_level`` of the others' (0: dark; a flickering tube changes it from frame to frame).
    """

    lighting: str = "C1"
    lamp_level: float = 1.0  # every lamp's output, relative to new tubes (dimmed or aged below 1)
    daylight: float = 1.0  # factor on the lighting's daylight: the time of day
    failing: int = -1
    failing_level: float = 1.0

    def __post_init__(self) -> None:
        lighting(self.lighting)
        if not (0.0 <= self.lamp_level <= 2.0 and 0.0 <= self.daylight <= 5.0 and 0.0 <= self.failing_level <= 1.0):
            raise ConfigError(f"light state: lamp_level in [0, 2], daylight in [0, 5], failing_level in [0, 1], "
                              f"got {self.lamp_level}, {self.daylight}, {self.failing_level}")

    def key(self) -> tuple[str, float, float, int, float]:
        """The state rounded as far as the eye (and the cache) tells states apart."""
        day = round(self.daylight * 50) / 50 if lighting(self.lighting).daylight > 0 else 0.0
        failing = self.failing if self.failing >= 0 and self.failing_level < 0.995 else -1
        level = round(self.failing_level, 1) if failing >= 0 else 1.0
        return (self.lighting, round(self.lamp_level, 2), day, failing, level)


def light_at(name: str, t_s: float, rng: np.random.Generator, *, lamp_level: float = 1.0, failing_lamp: int = -1,
             flicker: float = 0.0, day_swing: float = 0.0, day_period_s: float = 600.0) -> LightState:
    """The light state of lighting ``name`` at time ``t_s`` (seconds): lamps at ``lamp_level``;
    lamp ``failing_lamp`` (-1: none) lit in a share ``flicker`` of the frames (0: dark for good,
    each frame drawn from ``rng``); daylight swinging by +-``day_swing`` over ``day_period_s``."""
    failing_level = 1.0
    if failing_lamp >= 0:
        failing_level = 1.0 if rng.random() < flicker else 0.0  # a failing tube strikes, or it does not
    day = 1.0 + day_swing * math.sin(2 * math.pi * t_s / day_period_s) if day_period_s > 0 else 1.0
    return LightState(name, lamp_level=lamp_level, daylight=max(0.0, day), failing=failing_lamp,
                      failing_level=failing_level)


def _on(fx: Fixture, light: Lighting) -> bool:
    return (fx.x > 1.5 and light.east) or (fx.x <= 1.5 and light.west)


def _group(base: Pose2, items: list[tuple[FixtureKind, float, float, float, float, float]]) -> list[Fixture]:
    """Fixtures given in a site's own frame (x forward, y left of the robot there), placed in G."""
    out = []
    for kind, x, y, length, width, theta in items:
        gx, gy = base.apply(np.array([[x, y]]))[0]
        out.append(Fixture(kind, float(gx), float(gy), length, width, base.theta + theta))
    return out


# the look-alikes' common fixtures, in the site's frame
_COMMON_A: list[tuple[FixtureKind, float, float, float, float, float]] = [
    ("lamp", 0.55, 0.45, 1.2, 0.3, 0.0), ("grille", -0.45, -0.35, 0.5, 0.5, 0.0),
    ("detector", 0.15, -0.55, 0.1, 0.1, 0.0), ("panel", -0.9, 0.55, 0.6, 0.6, 0.0),
]
_COMMON_B: list[tuple[FixtureKind, float, float, float, float, float]] = [
    ("lamp", -0.5, -0.5, 1.2, 0.3, math.pi / 2), ("duct", 0.3, 0.1, 1.8, 0.25, 0.0),
    ("grille", 0.75, -0.6, 0.4, 0.4, 0.0), ("detector", -0.8, 0.6, 0.1, 0.1, 0.0),
]

# name -> robot pose in G at the site
SPOTS: dict[str, Pose2] = {
    "s1": Pose2(0.40, 0.40, 0.0), "s2": Pose2(2.60, 0.40, math.pi / 2), "s3": Pose2(0.40, 2.60, -math.pi / 2),
    "s4": Pose2(2.60, 2.60, math.pi), "s5": Pose2(1.50, 0.30, 0.0), "s6": Pose2(1.50, 2.70, math.pi),
    "s7": Pose2(0.30, 1.50, math.pi / 2), "s8": Pose2(2.70, 1.50, -math.pi / 2),
}
# unknown places: decoys carry the look-alikes' common fixtures; the others are plain spots
DECOYS: dict[str, Pose2] = {"u1": Pose2(-1.2, 1.5, 0.0), "u2": Pose2(4.2, 1.5, 0.0)}
UNKNOWN: dict[str, Pose2] = {
    **DECOYS,
    "u3": Pose2(0.40, 0.90, 0.0),  # 0.5 m from s1
    "u4": Pose2(2.10, 0.40, math.pi / 2),  # 0.5 m from s2
    "u5": Pose2(0.40, 0.40, math.pi / 2),  # s1's place, another heading
    "u6": Pose2(1.50, 1.50, 0.0),  # under the beacon
    "u7": Pose2(2.60, 2.10, math.pi),  # 0.5 m from s4
    "u8": Pose2(1.50, 2.70, 0.0),  # s6's place, the opposite heading
}


def default_fixtures() -> list[Fixture]:
    """Every fixture of the default ceiling (all sites, the decoys), in G."""
    f: list[Fixture] = []
    f += _group(SPOTS["s1"], [*_COMMON_A, ("sign", -0.2, 0.75, 0.3, 0.15, 0.0)])
    f += _group(SPOTS["s4"], [*_COMMON_A, ("detector", -0.55, -0.9, 0.1, 0.1, 0.0)])
    f += _group(SPOTS["s2"], [*_COMMON_B, ("panel", -0.2, -1.0, 0.5, 0.5, 0.3)])
    f += _group(SPOTS["s3"], [*_COMMON_B, ("sign", 1.0, 0.75, 0.3, 0.15, 0.0)])
    f += _group(SPOTS["s5"], [("lamp", 0.0, -0.6, 1.2, 0.3, 0.0), ("grille", 0.8, 0.2, 0.6, 0.3, 0.0),
                              ("detector", -0.7, 0.3, 0.1, 0.1, 0.0), ("panel", 0.2, 0.75, 0.4, 0.8, 0.0)])
    f += _group(SPOTS["s6"], [("lamp", 0.7, 0.0, 1.2, 0.3, math.pi / 2), ("duct", -0.4, 0.5, 1.4, 0.2, 0.4),
                              ("sign", -0.6, -0.5, 0.3, 0.15, math.pi / 2), ("grille", 0.1, -0.8, 0.3, 0.3, 0.0)])
    f += _group(SPOTS["s7"], [("lamp", 0.6, -0.7, 1.2, 0.3, 0.0), ("lamp", 0.6, 0.7, 1.2, 0.3, 0.0),
                              ("panel", -0.6, 0.0, 0.6, 0.6, 0.0), ("detector", 0.1, 0.05, 0.1, 0.1, 0.0)])
    f += _group(SPOTS["s8"], [("grille", 0.5, 0.5, 0.8, 0.2, 0.0), ("grille", 0.5, -0.5, 0.8, 0.2, 0.0),
                              ("lamp", -0.6, 0.0, 1.2, 0.3, math.pi / 2), ("detector", 0.9, 0.0, 0.1, 0.1, 0.0)])
    f += _group(DECOYS["u1"], _COMMON_A)
    f += _group(DECOYS["u2"], _COMMON_B)
    return f


# A second building: a hall under one array of tubes on one tile grid, as the independent renders'
# halls and labs, where sites differ by a small detail and a place between them shows the same array.
HALL_EXTENT = (0.0, 0.0, 6.0, 4.0)
HALL_SPOTS: dict[str, Pose2] = {"h1": Pose2(1.2, 1.5, 0.0), "h2": Pose2(3.6, 1.5, 0.0), "h3": Pose2(2.4, 2.5, 0.0),
                                "h4": Pose2(4.8, 1.5, 0.0)}  # h4: a 6 cm detector is all it has
HALL_UNKNOWN: dict[str, Pose2] = {
    "hu1": Pose2(2.4, 1.5, 0.0),  # between h1 and h2: the same tubes, no detail
    "hu2": Pose2(4.8, 2.5, 0.0),  # 1 m from h4: the same tubes, no detail
    "hu3": Pose2(1.2, 2.0, 0.0),  # 0.5 m from h1
    "hu4": Pose2(3.6, 1.5, math.pi),  # h2's place, the opposite heading
}


def hall_fixtures() -> list[Fixture]:
    """Tubes every 1.2 m along x and 1.0 m along y over the hall, and each site's one small detail."""
    f = [Fixture("tube", 0.6 + 1.2 * i, 0.5 + 1.0 * j, 1.0, 0.12) for i in range(5) for j in range(4)]
    f += _group(HALL_SPOTS["h1"], [("grille", -0.3, 0.35, 0.3, 0.3, 0.0)])
    f += _group(HALL_SPOTS["h2"], [("detector", 0.35, -0.3, 0.1, 0.1, 0.0), ("panel", -0.5, -0.4, 0.3, 0.3, 0.0)])
    f += _group(HALL_SPOTS["h3"], [("sign", 0.0, -0.35, 0.3, 0.15, 0.0)])
    f += _group(HALL_SPOTS["h4"], [("detector", 0.2, 0.25, 0.06, 0.06, 0.0)])
    return f


def _distance_to_box(gx: npt.NDArray[np.float64], gy: npt.NDArray[np.float64], fx: Fixture
                     ) -> npt.NDArray[np.float64]:
    """Distance (m) from the points (gx, gy) in G to the fixture's rectangle (0 inside it)."""
    c, s = math.cos(fx.theta), math.sin(fx.theta)
    along = (gx - fx.x) * c + (gy - fx.y) * s
    across = -(gx - fx.x) * s + (gy - fx.y) * c
    out: npt.NDArray[np.float64] = np.hypot(np.maximum(np.abs(along) - fx.length / 2, 0.0),
                                            np.maximum(np.abs(across) - fx.width / 2, 0.0))
    return out


def _polygon(fx: Fixture, length: float, width: float) -> npt.NDArray[np.float64]:
    c, s = math.cos(fx.theta), math.sin(fx.theta)
    half = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=np.float64) * [length / 2, width / 2]
    return np.column_stack((fx.x + c * half[:, 0] - s * half[:, 1], fx.y + s * half[:, 0] + c * half[:, 1]))


class CeilingScene:
    """Fixtures painted on a tile texture, lit by one lighting configuration at a time.

    ``base`` is the renderer's texture (h, w) uint8 over ``extent`` = (x_min, y_min, x_max, y_max)
    in G at ``m_per_px``; ``level`` its mean grey under C1.
    """

    def __init__(self, *, base: U8Image, extent: tuple[float, float, float, float], m_per_px: float,
                 level: float, fixtures: list[Fixture]) -> None:
        self.extent = extent
        self.mpp = m_per_px
        self.level = level
        self.fixtures = list(fixtures)
        h, w = base.shape
        self.shape = (h, w)
        albedo = base.astype(np.float32) / np.float32(level)
        for fx in self.fixtures:
            self._paint(albedo, fx)
        self.albedo = albedo
        self.lamps = [fx for fx in self.fixtures if fx.kind in ("lamp", "tube")]  # LightState.failing indexes these
        self._cache: dict[tuple[str, float, float, int, float], U8Image] = {}

    def _px(self, points: npt.NDArray[np.float64]) -> npt.NDArray[np.int32]:
        """G points (n, 2) to texture pixels, fixed point with 4 fractional bits (cv2's ``shift``)."""
        x0, y0 = self.extent[0], self.extent[1]
        px = np.column_stack(((points[:, 0] - x0) / self.mpp - 0.5, (points[:, 1] - y0) / self.mpp - 0.5))
        out: npt.NDArray[np.int32] = np.round(px * 16).astype(np.int32)
        return out

    def _rect(self, img: npt.NDArray[np.float32] | npt.NDArray[np.uint8], fx: Fixture, length: float, width: float,
              value: float) -> None:
        cv2.fillConvexPoly(img, self._px(_polygon(fx, length, width)), value, cv2.LINE_8, 4)

    def _paint(self, a: F32Image, fx: Fixture) -> None:
        if fx.kind == "lamp":
            self._rect(a, fx, fx.length, fx.width, 0.45)  # housing
            self._rect(a, fx, fx.length - 0.04, fx.width - 0.04, 1.25)  # diffuser, unlit
        elif fx.kind == "tube":  # a bare tube in a white batten: off, it all but vanishes into the tiles
            self._rect(a, fx, fx.length, fx.width, 1.08)
            self._rect(a, fx, fx.length - 0.04, fx.width - 0.04, 1.15)
        elif fx.kind == "grille":
            self._rect(a, fx, fx.length, fx.width, 0.5)
            slots = max(2, int(fx.width / 0.05))
            for i in range(slots):
                off = (i + 0.5) / slots - 0.5
                c, s = math.cos(fx.theta), math.sin(fx.theta)
                bar = Fixture("panel", fx.x - s * off * fx.width, fx.y + c * off * fx.width, theta=fx.theta)
                self._rect(a, bar, fx.length - 0.04, 0.015, 0.15)
        elif fx.kind == "panel":
            self._rect(a, fx, fx.length, fx.width, 0.4)
            self._rect(a, fx, fx.length - 0.03, fx.width - 0.03, 0.9)
        elif fx.kind == "duct":
            self._rect(a, fx, fx.length, fx.width, 0.45)
            self._rect(a, fx, fx.length, fx.width - 0.06, 0.7)
        elif fx.kind == "sign":
            self._rect(a, fx, fx.length, fx.width, 1.6)
            tip = Fixture("panel", fx.x, fx.y, theta=fx.theta)
            self._rect(a, tip, fx.length * 0.5, fx.width * 0.35, 0.25)
        elif fx.kind == "detector":
            centre = self._px(np.array([[fx.x, fx.y]]))[0]
            r = round(fx.length / 2 / self.mpp * 16)
            cv2.circle(a, (int(centre[0]), int(centre[1])), r, 1.6, -1, cv2.LINE_8, 4)
            cv2.circle(a, (int(centre[0]), int(centre[1])), r // 3, 0.6, -1, cv2.LINE_8, 4)

    def _outputs(self, state: LightState) -> list[float]:
        """Each lamp's output under ``state`` (1: a new tube at full power, 0: off)."""
        light = lighting(state.lighting)
        out = []
        for i, fx in enumerate(self.lamps):
            level = state.lamp_level * light.lamp_level if _on(fx, light) else 0.0
            out.append(level * (state.failing_level if i == state.failing else 1.0))
        return out

    def illumination(self, light: Lighting | LightState) -> F32Image:
        """The light falling on the ceiling (1 = the mean of C1 over the arena), (h, w) float32."""
        state = light if isinstance(light, LightState) else LightState(light.name)
        outputs = self._outputs(state)
        day = lighting(state.lighting).daylight * state.daylight
        h, w = self.shape
        step = 8  # smooth: computed coarse, then resized
        xs = self.extent[0] + (np.arange(0, w, step) + 0.5) * self.mpp
        ys = self.extent[1] + (np.arange(0, h, step) + 0.5) * self.mpp
        gx, gy = np.meshgrid(xs, ys)
        lamps = np.zeros_like(gx)
        all_lamps = np.zeros_like(gx)
        for fx, output in zip(self.lamps, outputs):
            d2 = (gx - fx.x) ** 2 + (gy - fx.y) ** 2
            glow = 1.0 / (1.0 + d2 / 1.5**2) + 0.6 * np.exp(-d2 / (2 * 0.35**2))
            amplitude, reach = NEAR_FIELD[fx.kind]
            glow += amplitude * np.exp(-_distance_to_box(gx, gy, fx) / reach)
            all_lamps += glow
            lamps += output * glow
        ax = (gx >= 0) & (gx <= 3) & (gy >= 0) & (gy <= 3)
        norm = float(all_lamps[ax].mean()) if ax.any() else 1.0
        on_share = float(lamps[ax].mean()) / norm if norm > 0 else 0.0
        field = 0.85 * lamps / norm + 0.15 * on_share  # direct light plus the room's reflections
        field += day * (0.25 + 0.75 * np.exp(-np.maximum(gy + 0.3, 0.0) / 1.5))
        field = np.maximum(field, 0.03)  # never pitch black: the camera's auto-exposure floor
        out: F32Image = np.asarray(cv2.resize(field.astype(np.float32), (w, h), interpolation=cv2.INTER_LINEAR),
                                   dtype=np.float32)
        return out

    def texture(self, state: str | LightState) -> U8Image:
        """The lit ceiling texture (h, w) uint8 under a lighting (C1..C8) or a light state; the
        last ``CACHE`` states are kept."""
        state = LightState(state) if isinstance(state, str) else state
        key = state.key()
        if key not in self._cache:
            while len(self._cache) >= self.CACHE:
                self._cache.pop(next(iter(self._cache)))
            lit = self.level * self.albedo * self.illumination(state)
            for fx, output in zip(self.lamps, self._outputs(state)):
                if output <= 0.0:
                    continue
                # a lit diffuser is far brighter than what it lights: it saturates unless dimmed a lot
                mask = np.zeros(self.shape, np.uint8)
                self._rect(mask, fx, fx.length - 0.04, fx.width - 0.04, 1)
                lit[mask > 0] = np.maximum(lit[mask > 0], LAMP_ON_LEVEL * min(1.0, 2.5 * output))
            self._cache[key] = np.clip(lit + 0.5, 0, 255).astype(np.uint8)
        return self._cache[key]

    CACHE = 8  # textures kept (4 MB each for the default ceiling)


def scene_for(renderer: CeilingRenderer, fixtures: list[Fixture] | None = None) -> CeilingScene:
    """The lit-ceiling scene over ``renderer``'s own tile texture (the default fixtures if none given)."""
    p = renderer.params
    return CeilingScene(base=renderer.texture, extent=renderer.extent, m_per_px=p.texture_m_per_px,
                        level=p.ceiling_level, fixtures=default_fixtures() if fixtures is None else fixtures)


class SiteViews:
    """Upward-camera frames of the lit ceiling at given poses, as a robot would take them at a site.

    With an auto-exposure, ``SETTLE`` frames meter the view before the one returned.

    Frames are rendered at the camera's own size and, when ``size`` is given, reduced to it by
    area averaging (what the robot daemon does to frames before recognition).
    """

    def __init__(self, renderer: CeilingRenderer, scene: CeilingScene | None = None) -> None:
        self.renderer = renderer
        self.scene = scene or scene_for(renderer)
        self.lighting: tuple[str, float, float, int, float] | None = None

    SETTLE = 4

    def render(self, robot_in_world: Pose2, lighting_name: str | LightState = "C1",
               size: tuple[int, int] | None = (320, 240), auto_exposure: AutoExposure | None = None,
               settle: bool = True) -> U8Image:
        """The frame at ``robot_in_world`` under a lighting or light state. With ``auto_exposure``
        the frame is taken at that camera's gain, once settled on this view (a robot standing at
        a site) unless ``settle`` is false (the gain as the camera's last frames left it); the
        camera then meters this frame."""
        state = LightState(lighting_name) if isinstance(lighting_name, str) else lighting_name
        if state.key() != self.lighting:
            self.renderer.set_texture(self.scene.texture(state))
            self.lighting = state.key()
        if auto_exposure is not None and settle:
            for _ in range(self.SETTLE):
                auto_exposure.update(self.renderer.render(robot_in_world, gain=auto_exposure.gain))
        frame = self.renderer.render(robot_in_world, gain=1.0 if auto_exposure is None else auto_exposure.gain)
        if auto_exposure is not None:
            auto_exposure.update(frame)
        if size is None or (frame.shape[1], frame.shape[0]) == size:
            return frame
        out: U8Image = np.asarray(cv2.resize(frame, size, interpolation=cv2.INTER_AREA), dtype=np.uint8)
        return out


def default_site_views(seed: int = 0, *, hall: bool = False) -> SiteViews:
    """The default sim's robot camera (reference 640x480), ceiling, beacon and fixtures; with
    ``hall``, the camera under the hall of repeated tubes instead (``HALL_SPOTS``, no beacon)."""
    b = SimConfig().beacon
    renderer = CeilingRenderer(camera=UpwardCamera(CameraInfo.reference()), ceiling_height=SimConfig().ceiling,
                               geometry=BeaconGeometry(b.a, b.b, b.r), beacon_in_world=Pose2(*b.pose),
                               extent=HALL_EXTENT if hall else SimConfig().arena, seed=seed, show_beacon=not hall)
    return SiteViews(renderer, scene_for(renderer, hall_fixtures()) if hall else None)
