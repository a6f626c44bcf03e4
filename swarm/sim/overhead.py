"""The observer's fixed overhead camera, simulated: a tilted view of the arena with robots' blinking LEDs.

Pure: LED positions in, an image out. World points are metres in G; the LEDs sit on a plane
``led_height`` above the floor, and ``OverheadCamera.H_image_to_world`` is the homography of
conventions.md for that plane. A camera from ``default_overhead_camera`` also knows its full
projection (``P``), so the floor is drawn on the floor plane and the tilt shows as perspective.

What a frame holds, back to front: a dim textured floor (tiles, grain, a darker surround, a
vignette), a dark disk per robot body under its LED, each LED as an anti-aliased bright spot
(a near-saturated core and a coloured halo: blue about BGR (255, 120, 40), green about
(60, 255, 80)), distractor lights (``Distractor``: a steady lamp, a diffuse reflection, a light
blinking a pattern of its own), occluders (``Occluder``: a dark board hiding everything under it
for some frames), then sensor noise.

``make_clip`` simulates robots driving smoothly in the arena (differential-drive-like, staying
inside, keeping apart), each LED blinking its key from a random phase, and returns the frames
(rendered on demand) with the ground truth of every frame.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Literal, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from swarm.errors import ConfigError
from swarm.sim.frame_timing import Capture, FrameFaults
from swarm.sim.led_clock import Colour, LedClock, blink_colour
from swarm.sim.realism import IDEAL, REALISTIC, OverheadWorld

if TYPE_CHECKING:
    from pathlib import Path

FloatArray = npt.NDArray[np.float64]
U8Image = npt.NDArray[np.uint8]
__all__ = ["IDEAL", "REALISTIC", "Capture", "Colour", "FrameFaults", "LedClock", "OverheadWorld", "blink_colour"]
Arena = tuple[float, float, float, float]

BLUE_HALO = (255.0, 120.0, 40.0)
BLUE_CORE = (255.0, 205.0, 170.0)
GREEN_HALO = (60.0, 255.0, 80.0)
GREEN_CORE = (175.0, 255.0, 185.0)
BODY_BGR = (24.0, 23.0, 26.0)
NOISE_MARGIN = 16  # pixels of slack in the noise bank, for random offsets


# --- the camera ----------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class OverheadCamera:
    """The observer camera: image size, H_image_to_world for the LED plane, optionally its projection.

    ``P`` (3, 4) maps homogeneous world points (x, y, z, 1) to pixels; when given, the floor
    (z = 0) is drawn through it, else through the LED plane's homography.
    """

    width: int
    height: int
    H_image_to_world: FloatArray
    P: FloatArray | None = None
    led_height: float = 0.08

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ConfigError(f"overhead camera: image must be at least 16x16, got {self.width}x{self.height}")
        H = np.asarray(self.H_image_to_world, dtype=np.float64)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-15:
            raise ConfigError("overhead camera: H_image_to_world must be an invertible 3x3 matrix")
        object.__setattr__(self, "H_image_to_world", H / H[2, 2])

    @property
    def H_world_to_image(self) -> FloatArray:
        H = np.linalg.inv(self.H_image_to_world)
        return np.asarray(H / H[2, 2])

    def plane_to_image(self, z: float) -> FloatArray:
        """Homography from world (x, y) on the plane at height ``z`` to pixels."""
        if self.P is None:
            return self.H_world_to_image
        P = self.P
        H = np.column_stack([P[:, 0], P[:, 1], P[:, 2] * z + P[:, 3]])
        return np.asarray(H / H[2, 2])

    def world_to_image(self, points: npt.ArrayLike, z: float | None = None) -> FloatArray:
        """Pixels (N, 2) of world points (N, 2) on the LED plane (or on the plane at height ``z``)."""
        H = self.H_world_to_image if z is None else self.plane_to_image(z)
        return _apply(H, points)

    def image_to_world(self, points: npt.ArrayLike) -> FloatArray:
        """World points (N, 2) on the LED plane of pixels (N, 2)."""
        return _apply(self.H_image_to_world, points)

    def pixels_per_metre(self, point: tuple[float, float]) -> float:
        """Image scale at a world point of the LED plane (geometric mean of the two axes)."""
        x, y = point
        d = 0.01
        p = self.world_to_image(np.array([[x, y], [x + d, y], [x, y + d]]))
        ax, ay = p[1] - p[0], p[2] - p[0]
        return math.sqrt(abs(float(ax[0] * ay[1] - ax[1] * ay[0]))) / d


def _apply(H: FloatArray, points: npt.ArrayLike) -> FloatArray:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    hom = p @ H[:, :2].T + H[:, 2]
    return np.asarray(hom[:, :2] / hom[:, 2:3])


def default_overhead_camera(arena: Arena = (0.0, 0.0, 3.0, 3.0), width: int = 640, height: int = 480,
                            tilt_deg: float = 25.0, led_height: float = 0.08,
                            distance: float = 3.5, margin: float = 0.35) -> OverheadCamera:
    """A plausible fixed camera: above the arena's near (low y) side, its optical axis tilted
    ``tilt_deg`` from the vertical towards +y, aimed at the arena's centre, ``distance`` metres
    from it, with a focal length that fits the arena and ``margin`` metres around it in the image.
    World +x runs to the right of the image, +y upwards (away from the camera)."""
    x0, y0, x1, y1 = arena
    if not (x1 > x0 and y1 > y0):
        raise ConfigError(f"arena must be (x0, y0, x1, y1) with x1 > x0 and y1 > y0, got {arena}")
    if not 0.0 <= tilt_deg < 80.0:
        raise ConfigError(f"tilt_deg must be in [0, 80), got {tilt_deg}")
    tau = math.radians(tilt_deg)
    s, c = math.sin(tau), math.cos(tau)
    axis = np.array([0.0, s, -c])  # optical axis, down and towards +y
    R = np.array([[1.0, 0.0, 0.0], [0.0, -c, -s], axis])  # rows: camera axes in world (x right, y down)
    target = np.array([(x0 + x1) / 2, (y0 + y1) / 2, led_height])
    centre = target - distance * axis
    Rt = np.column_stack([R, -R @ centre])
    corners = np.array([[x, y, z, 1.0] for x in (x0 - margin, x1 + margin) for y in (y0 - margin, y1 + margin)
                        for z in (0.0, led_height)])
    cam = corners @ Rt.T
    n = cam[:, :2] / cam[:, 2:3]
    lo, hi = n.min(axis=0), n.max(axis=0)
    f = min(width / (hi[0] - lo[0]), height / (hi[1] - lo[1]))
    mid = (lo + hi) / 2
    K = np.array([[f, 0.0, width / 2 - f * mid[0]], [0.0, f, height / 2 - f * mid[1]], [0.0, 0.0, 1.0]])
    P = K @ Rt
    H_wi = np.column_stack([P[:, 0], P[:, 1], P[:, 2] * led_height + P[:, 3]])
    H_iw = np.linalg.inv(H_wi)
    return OverheadCamera(width=width, height=height, H_image_to_world=H_iw / H_iw[2, 2], P=P, led_height=led_height)


# --- what is drawn -------------------------------------------------------------------------------


@dataclass(frozen=True)
class Led:
    """A robot's LED at (x, y) on the LED plane (metres, G); colour None: off or hidden. A dark
    robot body is drawn under it. ``blue_share`` (0..1): the share of the exposure the LED was
    blue, drawn as the additive light blue_share * blue + (1 - blue_share) * green; None: all
    ``colour``."""

    x: float
    y: float
    colour: Colour | None
    intensity: float = 1.0
    blue_share: float | None = None

    def light(self) -> tuple[tuple[float, float, float], tuple[float, float, float]] | None:
        """(halo, core) BGR of the light this exposure recorded, None when off."""
        if self.colour is None:
            return None
        beta = (1.0 if self.colour == "blue" else 0.0) if self.blue_share is None else self.blue_share
        return mix_light(beta)


def mix_light(beta: float) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(halo, core) BGR of an LED blue for the share ``beta`` of the exposure, green for the rest."""
    if beta >= 1.0:
        return BLUE_HALO, BLUE_CORE
    if beta <= 0.0:
        return GREEN_HALO, GREEN_CORE
    halo = tuple(beta * b + (1.0 - beta) * g for b, g in zip(BLUE_HALO, GREEN_HALO))
    core = tuple(beta * b + (1.0 - beta) * g for b, g in zip(BLUE_CORE, GREEN_CORE))
    return (halo[0], halo[1], halo[2]), (core[0], core[1], core[2])


@dataclass(frozen=True)
class Distractor:
    """A light that is not a robot, at (x, y) on the LED plane (metres, G).

    kind "lamp": a steady bright light of colour ``bgr``; "reflection": a dim, diffuse, steady
    spot of colour ``bgr``; "blinker": an LED-like light blue (+1) / green (-1) per frame
    following ``pattern`` (repeating), a code that is nobody's key.
    """

    kind: Literal["lamp", "reflection", "blinker"]
    x: float
    y: float
    bgr: tuple[float, float, float] = (200.0, 240.0, 255.0)
    pattern: tuple[int, ...] = ()
    size: float = 1.0  # relative to the renderer's LED radius

    def __post_init__(self) -> None:
        if self.kind not in ("lamp", "reflection", "blinker"):
            raise ConfigError(f"distractor kind {self.kind!r} is not one of lamp, reflection, blinker")
        if self.kind == "blinker" and (not self.pattern or any(p not in (1, -1) for p in self.pattern)):
            raise ConfigError("a blinker distractor needs a pattern of +1 (blue) / -1 (green) values")

    def colour_at(self, frame: int) -> Colour | None:
        if self.kind != "blinker":
            return None
        return "blue" if self.pattern[frame % len(self.pattern)] > 0 else "green"


@dataclass(frozen=True)
class Occluder:
    """A dark board over the rectangle [x0, x1] x [y0, y1] of the LED plane (metres, G), in the
    frames ``start`` <= frame < ``stop``: whatever is under it cannot be seen."""

    x0: float
    y0: float
    x1: float
    y1: float
    start: int = 0
    stop: int = 1 << 62

    def active(self, frame: int) -> bool:
        return self.start <= frame < self.stop

    def hides(self, x: float, y: float, frame: int) -> bool:
        return self.active(frame) and self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1


class OverheadRenderer:
    """Frames of the overhead camera. Deterministic: the same ``seed`` and frame number give the same image."""

    def __init__(self, camera: OverheadCamera, *, seed: int, noise_sigma: float = 2.0,
                 led_radius_px: float | None = None, arena: Arena = (0.0, 0.0, 3.0, 3.0),
                 body_radius_m: float = 0.03, floor_level: float = 45.0) -> None:
        if noise_sigma < 0:
            raise ConfigError(f"noise_sigma must be >= 0, got {noise_sigma}")
        self.camera = camera
        self.seed = seed
        self.noise_sigma = noise_sigma
        self.led_radius_px = led_radius_px if led_radius_px is not None else 4.0 * camera.width / 640.0
        if self.led_radius_px <= 0.5:
            raise ConfigError(f"led_radius_px must be > 0.5, got {self.led_radius_px}")
        self.arena = arena
        self.body_radius_m = body_radius_m
        self.background = self._floor(floor_level)
        rng = np.random.default_rng([seed, 7])
        h, w = camera.height, camera.width
        self._noise = (rng.standard_normal((2, h + NOISE_MARGIN, w + NOISE_MARGIN, 3)) * noise_sigma).round()
        self._noise = self._noise.astype(np.int16)

    # background, once
    def _floor(self, level: float) -> U8Image:
        cam = self.camera
        x0, y0, x1, y1 = self.arena
        m, res = 0.8, 0.005  # texture margin around the arena and its resolution (m)
        nx, ny = int((x1 - x0 + 2 * m) / res), int((y1 - y0 + 2 * m) / res)
        rng = np.random.default_rng([self.seed, 1])
        xs = x0 - m + (np.arange(nx) + 0.5) * res
        ys = y0 - m + (np.arange(ny) + 0.5) * res
        gx, gy = np.meshgrid(xs, ys)
        inside = (gx >= x0) & (gx <= x1) & (gy >= y0) & (gy <= y1)
        tiles = ((np.floor((gx - x0) / 0.5) + np.floor((gy - y0) / 0.5)) % 2) * 4.0
        grain = cv2.GaussianBlur(rng.standard_normal((ny, nx)).astype(np.float32), (0, 0), 2.0) * 6.0
        grey = np.where(inside, level + tiles, level * 0.45) + grain
        tex = np.dstack([grey * 0.92, grey * 1.0, grey * 1.08]).astype(np.float32)  # a warm floor
        for v in (x0, x1):  # arena border lines
            col = int((v - (x0 - m)) / res)
            tex[:, max(col - 1, 0):col + 2] += 12.0
        for v in (y0, y1):
            row = int((v - (y0 - m)) / res)
            tex[max(row - 1, 0):row + 2, :] += 12.0
        tex_to_world = np.array([[res, 0.0, x0 - m + res / 2], [0.0, res, y0 - m + res / 2], [0.0, 0.0, 1.0]])
        M = cam.plane_to_image(0.0) @ tex_to_world
        img = cv2.warpPerspective(tex, M, (cam.width, cam.height), flags=cv2.INTER_LINEAR,
                                  borderMode=cv2.BORDER_CONSTANT, borderValue=(level * 0.3,) * 3)
        cols = (np.arange(cam.width) - cam.width / 2) / cam.width
        rows = (np.arange(cam.height) - cam.height / 2) / cam.height
        vignette = 1.0 - 0.5 * (cols[None, :] ** 2 + rows[:, None] ** 2)
        return np.clip(img * vignette[:, :, None], 0, 255).astype(np.uint8)

    # one frame
    def render(self, leds: Sequence[Led], *, distractors: Sequence[Distractor] = (),
               occluders: Sequence[Occluder] = (), frame: int = 0) -> U8Image:
        """The BGR frame (H, W, 3) uint8 showing ``leds`` (with robot bodies), distractors and the
        occluders active at ``frame``."""
        cam = self.camera
        img = self.background.copy()
        if leds:
            pts = cam.world_to_image(np.array([[d.x, d.y] for d in leds]))
            for d, (u, v) in zip(leds, pts):
                r = self.body_radius_m * cam.pixels_per_metre((d.x, d.y))
                cv2.circle(img, (round(u * 16), round(v * 16)), max(round(r * 16), 16), BODY_BGR, -1,
                           cv2.LINE_AA, 4)
        spots: list[tuple[float, float, tuple[float, float, float], tuple[float, float, float], float, float]] = []
        if leds:
            for d, (u, v) in zip(leds, pts):
                light = d.light()
                if light is not None:
                    spots.append((u, v, light[0], light[1], d.intensity, 1.0))
        for dist in distractors:
            (u, v), = cam.world_to_image(np.array([[dist.x, dist.y]]))
            if dist.kind == "blinker":
                blue = dist.colour_at(frame) == "blue"
                spots.append((u, v, BLUE_HALO if blue else GREEN_HALO, BLUE_CORE if blue else GREEN_CORE,
                              1.0, dist.size))
            elif dist.kind == "lamp":
                spots.append((u, v, dist.bgr, (255.0, 255.0, 255.0), 1.0, 1.6 * dist.size))
            else:
                self._draw_glow(img, u, v, dist.bgr, 2.6 * dist.size * self.led_radius_px)
        for u, v, halo, core, intensity, size in spots:
            self._draw_spot(img, u, v, halo, core, intensity, size * self.led_radius_px)
        for occ in occluders:
            if occ.active(frame):
                corners = np.array([[occ.x0, occ.y0], [occ.x1, occ.y0], [occ.x1, occ.y1], [occ.x0, occ.y1]])
                poly = np.round(cam.world_to_image(corners, z=cam.led_height + 0.05) * 16).astype(np.int32)
                cv2.fillPoly(img, [poly], (52.0, 58.0, 66.0), cv2.LINE_AA, 4)
        if self.noise_sigma > 0:
            rng = np.random.default_rng([self.seed, 11, frame])
            k = int(rng.integers(2))
            dy, dx = (int(a) for a in rng.integers(NOISE_MARGIN, size=2))
            noise = self._noise[k, dy:dy + cam.height, dx:dx + cam.width]
            img = np.asarray(cv2.add(img, noise, dtype=cv2.CV_8U), dtype=np.uint8)
        return img

    def _patch(self, img: U8Image, u: float, v: float, reach: float
               ) -> tuple[slice, slice, FloatArray] | None:
        h, w = img.shape[:2]
        R = math.ceil(reach)
        cu, cv_ = round(u), round(v)
        u0, u1 = max(cu - R, 0), min(cu + R + 1, w)
        v0, v1 = max(cv_ - R, 0), min(cv_ + R + 1, h)
        if u0 >= u1 or v0 >= v1:
            return None
        du = np.arange(u0, u1) - u
        dv = np.arange(v0, v1) - v
        dist = np.sqrt(du[None, :] ** 2 + dv[:, None] ** 2)
        return slice(v0, v1), slice(u0, u1), dist

    def _draw_spot(self, img: U8Image, u: float, v: float, halo: tuple[float, float, float],
                   core: tuple[float, float, float], intensity: float, radius: float) -> None:
        found = self._patch(img, u, v, 3.0 * radius)
        if found is None:
            return
        rows, cols, dist = found
        core_w = np.clip(0.55 * radius + 0.5 - dist, 0.0, 1.0)  # anti-aliased disk
        halo_w = np.exp(-0.5 * (dist / (0.75 * radius)) ** 2)
        add = (intensity * (core_w[:, :, None] * np.array(core) * 0.8 + halo_w[:, :, None] * np.array(halo)))
        region = img[rows, cols].astype(np.float32)
        img[rows, cols] = np.clip(region + add, 0, 255).astype(np.uint8)

    def _draw_glow(self, img: U8Image, u: float, v: float, bgr: tuple[float, float, float], sigma: float) -> None:
        found = self._patch(img, u, v, 2.5 * sigma)
        if found is None:
            return
        rows, cols, dist = found
        w = np.exp(-0.5 * (dist / sigma) ** 2) * 0.62
        region = img[rows, cols].astype(np.float32)
        img[rows, cols] = np.clip(region + w[:, :, None] * np.array(bgr), 0, 255).astype(np.uint8)


# --- simulated clips -----------------------------------------------------------------------------


class KeyLike(Protocol):
    @property
    def id(self) -> str: ...
    @property
    def blue(self) -> int: ...
    @property
    def green(self) -> int: ...


@dataclass(frozen=True)
class TruthRow:
    """One robot in one video frame: its LED in the image (u, v) and in G (x, y), heading, and whether
    the LED can be seen. ``odom_theta`` is its heading in its own odometry frame, ``w`` its turn rate,
    ``speed`` its forward speed (m/s). ``colour`` is the LED's colour for most of the exposure,
    ``blue_share`` the share of the exposure it was blue; ``t`` the frame's capture time (its
    exposure start, s from the clip's start, jitter included) and ``k`` the camera's capture index
    (k > video frame index after dropped frames)."""

    id: str
    u: float
    v: float
    x: float
    y: float
    theta: float
    visible: bool
    colour: Colour
    odom_theta: float
    w: float
    speed: float
    t: float = 0.0
    blue_share: float = 1.0
    k: int = 0


@dataclass
class Clip:
    """A simulated overhead video: frames rendered on demand, ground truth per VIDEO frame.

    ``captures[i]`` says when video frame i was captured (a dropped capture is simply missing, a
    doubled one appears twice: ``duplicate``); ``clocks`` are the LEDs' clocks
    (swarm.sim.led_clock), ``phases`` their phases phi; ``exposure_s`` the exposure time.
    """

    camera: OverheadCamera
    renderer: OverheadRenderer
    keys: list[KeyLike]
    fps: float
    truth: list[list[TruthRow]]
    phases: dict[str, float]
    distractors: list[Distractor] = field(default_factory=list)
    occluders: list[Occluder] = field(default_factory=list)
    clocks: dict[str, LedClock] = field(default_factory=dict)
    captures: list[Capture] = field(default_factory=list)
    world: OverheadWorld = REALISTIC
    exposure_s: float = 0.0

    def __len__(self) -> int:
        return len(self.truth)

    @property
    def dropped(self) -> int:
        """Captures the camera lost within the clip."""
        return (self.captures[-1].k + 1 - len({c.k for c in self.captures})) if self.captures else 0

    @property
    def duplicates(self) -> int:
        """Video frames that repeat the previous one."""
        return sum(c.duplicate for c in self.captures)

    @property
    def distractor_px(self) -> FloatArray:
        """Image positions (D, 2) of the distractors."""
        if not self.distractors:
            return np.zeros((0, 2))
        return self.camera.world_to_image(np.array([[d.x, d.y] for d in self.distractors]))

    def frame(self, i: int) -> U8Image:
        if self.captures and self.captures[i].duplicate and i > 0:
            return self.frame(i - 1)  # the same image, delivered again
        leds = [Led(r.x, r.y, r.colour if not any(o.hides(r.x, r.y, i) for o in self.occluders) else None,
                    blue_share=r.blue_share)
                for r in self.truth[i]]
        return self.renderer.render(leds, distractors=self.distractors, occluders=self.occluders, frame=i)

    def frames(self) -> Iterator[U8Image]:
        for i in range(len(self.truth)):
            yield self.frame(i)

    def write(self, path: str | Path, fourcc: str = "mp4v") -> None:
        """Write the clip as a video file (``mp4v`` for .mp4, ``MJPG`` for .avi)."""
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*fourcc), self.fps,
                                 (self.camera.width, self.camera.height))
        if not writer.isOpened():
            raise ConfigError(f"{path}: OpenCV cannot write {fourcc} video here")
        try:
            for img in self.frames():
                writer.write(img)
        finally:
            writer.release()


def random_pattern(rng: np.random.Generator, length: int = 29) -> tuple[int, ...]:
    """A blink pattern that is no key: runs of 1..4 frames of alternating colours, irregular."""
    out: list[int] = []
    colour = 1
    while len(out) < length:
        out.extend([colour] * int(rng.integers(1, 5)))
        colour = -colour
    return tuple(out[:length])


def default_distractors(arena: Arena, rng: np.random.Generator) -> list[Distractor]:
    """A lamp, a reflection and a blinker, each just outside a random side of the arena."""
    x0, y0, x1, y1 = arena
    out: list[Distractor] = []
    sides = rng.permutation(4)
    for kind, side in zip(("lamp", "reflection", "blinker"), sides[:3]):
        off = float(rng.uniform(0.12, 0.22))
        along = float(rng.uniform(0.15, 0.85))
        x, y = [(x0 + along * (x1 - x0), y0 - off), (x1 + off, y0 + along * (y1 - y0)),
                (x0 + along * (x1 - x0), y1 + off), (x0 - off, y0 + along * (y1 - y0))][int(side)]
        if kind == "lamp":
            out.append(Distractor("lamp", x, y, bgr=(170.0, 235.0, 255.0)))
        elif kind == "reflection":
            out.append(Distractor("reflection", x, y, bgr=(175.0, 190.0, 205.0)))
        else:
            out.append(Distractor("blinker", x, y, pattern=random_pattern(rng)))
    return out


def _simulate(n: int, frames: int, fps: float, arena: Arena, rng: np.random.Generator, speed: float,
              body_radius: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Poses (frames, n, 3), forward speeds and turn rates (frames, n) of n robots wandering the arena."""
    x0, y0, x1, y1 = arena
    dt = 1.0 / fps
    margin = 0.1
    min_sep = 2 * body_radius + 0.06
    pos = np.zeros((n, 2))
    placed = 0
    for _ in range(100000):
        if placed == n:
            break
        p = rng.uniform([x0 + 0.2, y0 + 0.2], [x1 - 0.2, y1 - 0.2])
        if placed == 0 or np.min(np.hypot(*(pos[:placed] - p).T)) > 2.2 * min_sep:
            pos[placed] = p
            placed += 1
    if placed < n:
        raise ConfigError(f"make_clip: cannot place {n} robots apart in arena {arena}")
    theta = rng.uniform(-math.pi, math.pi, n)
    v_target = rng.uniform(0.6, 1.2, n) * speed
    v = v_target.copy()
    w = np.zeros(n)
    turn_left = np.zeros(n)  # seconds left of a turn in place
    turn_rate = np.zeros(n)
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    poses = np.zeros((frames, n, 3))
    speeds = np.zeros((frames, n))
    rates = np.zeros((frames, n))
    for f in range(frames):
        poses[f, :, :2], poses[f, :, 2] = pos, theta
        # smooth random steering (Ornstein-Uhlenbeck on w), occasional turns in place
        w += (-w / 1.5) * dt + rng.normal(0.0, 1.0, n) * math.sqrt(dt)
        start_turn = (turn_left <= 0) & (rng.random(n) < 0.04 * dt)
        turn_left[start_turn] = rng.uniform(1.0, 2.5, int(start_turn.sum()))
        turn_rate[start_turn] = rng.choice([-1.5, 1.5], int(start_turn.sum()))
        heading = np.column_stack([np.cos(theta), np.sin(theta)])
        ahead = pos + 0.3 * heading
        v_cmd = v_target.copy()
        w_cmd = np.clip(w, -1.2, 1.2)
        out = (ahead[:, 0] < x0 + margin + 0.1) | (ahead[:, 0] > x1 - margin - 0.1) | \
              (ahead[:, 1] < y0 + margin + 0.1) | (ahead[:, 1] > y1 - margin - 0.1)
        to_centre = np.arctan2(centre[1] - pos[:, 1], centre[0] - pos[:, 0])
        err = np.angle(np.exp(1j * (to_centre - theta)))
        w_cmd = np.where(out, np.clip(3.0 * err, -2.0, 2.0), w_cmd)
        v_cmd = np.where(out, v_cmd * np.clip(np.cos(err), 0.2, 1.0), v_cmd)
        # keep apart: slow down and turn away from the nearest robot ahead
        d = pos[None, :, :] - pos[:, None, :]  # (i, j): j relative to i
        dist = np.hypot(d[..., 0], d[..., 1]) + np.eye(n) * 1e9
        bearing = np.angle(np.exp(1j * (np.arctan2(d[..., 1], d[..., 0]) - theta[:, None])))
        close = (dist < 0.35) & (np.abs(bearing) < 1.2)
        nearest = np.where(close, dist, np.inf).argmin(axis=1)
        has = close.any(axis=1)
        nb = bearing[np.arange(n), nearest]
        nd = dist[np.arange(n), nearest]
        w_cmd = np.where(has, -np.sign(nb + 1e-9) * 2.0, w_cmd)
        v_cmd = np.where(has, v_cmd * np.clip((nd - min_sep) / 0.2, 0.0, 1.0), v_cmd)
        turning = turn_left > 0
        v_cmd = np.where(turning, 0.0, v_cmd)
        w_cmd = np.where(turning, turn_rate, w_cmd)
        turn_left -= dt
        v += np.clip(v_cmd - v, -0.5 * dt, 0.5 * dt)  # acceleration limit 0.5 m/s^2
        speeds[f], rates[f] = v, w_cmd
        new_theta = theta + w_cmd * dt
        mid = theta + 0.5 * w_cmd * dt
        new_pos = pos + (v * dt)[:, None] * np.column_stack([np.cos(mid), np.sin(mid)])
        new_pos[:, 0] = np.clip(new_pos[:, 0], x0 + 0.05, x1 - 0.05)
        new_pos[:, 1] = np.clip(new_pos[:, 1], y0 + 0.05, y1 - 0.05)
        dd = new_pos[None, :, :] - new_pos[:, None, :]
        nd2 = np.hypot(dd[..., 0], dd[..., 1]) + np.eye(n) * 1e9
        blocked = (nd2 < min_sep).any(axis=1)  # would bump: stay put this step
        new_pos[blocked] = pos[blocked]
        pos = new_pos
        theta = np.angle(np.exp(1j * new_theta))
    return poses, speeds, rates


def _interpolate(poses: FloatArray, tau: float) -> tuple[FloatArray, int]:
    """Poses (n, 3) at ``tau`` simulation steps (linear in x, y and the heading), and the step below."""
    k0 = min(max(math.floor(tau), 0), len(poses) - 1)
    frac = min(max(tau - k0, 0.0), 1.0)
    if frac == 0.0 or k0 + 1 >= len(poses):
        return poses[k0], k0
    a, b = poses[k0], poses[k0 + 1]
    out = a + frac * (b - a)
    out[:, 2] = np.angle(np.exp(1j * (a[:, 2] + frac * np.angle(np.exp(1j * (b[:, 2] - a[:, 2]))))))
    return out, k0


def make_clip(n_robots: int = 8, frames: int = 300, *, seed: int = 0, fps: float = 30.0,
              camera: OverheadCamera | None = None, keys: Sequence[KeyLike] | None = None,
              distractors: bool | Sequence[Distractor] = True, occluder: bool | Occluder | None = True,
              arena: Arena = (0.0, 0.0, 3.0, 3.0), speed: float = 0.15, noise_sigma: float = 2.0,
              led_radius_px: float | None = None, world: OverheadWorld = REALISTIC) -> Clip:
    """Simulate ``n_robots`` wandering the arena for ``frames`` video frames, each LED blinking its
    key on its own clock; with ``distractors`` (True: a lamp, a reflection and a blinker just
    outside the arena) and an ``occluder`` (True: a 0.7 m board over a random robot and its
    surroundings for the middle third of the clip). ``keys`` default to ``observer.keys.generate_keys``.

    ``world`` (swarm.sim.realism): REALISTIC (default) or IDEAL, or any mix: LED clocks off the
    camera's rate with a random phase, an exposure of ``exposure_frac`` of a frame (switch frames
    mix blue and green), jittered capture times, dropped frames (missing from the video: the truth
    is per video frame, with each frame's capture time ``t``) and doubled frames.
    """
    rng = np.random.default_rng(seed)
    cam = camera or default_overhead_camera(arena)
    if keys is None:
        from observer.keys import generate_keys

        keys = generate_keys(n_robots)
    if len(keys) < n_robots:
        raise ConfigError(f"make_clip: {n_robots} robots but only {len(keys)} keys")
    keys = list(keys[:n_robots])
    renderer = OverheadRenderer(cam, seed=seed, noise_sigma=noise_sigma, led_radius_px=led_radius_px, arena=arena)
    body = renderer.body_radius_m
    timing = FrameFaults(fps, world.jitter_ms / 1e3, world.drop_rate, world.dup_rate)
    captures = timing.schedule(frames, np.random.default_rng([seed, 23]))
    steps = (captures[-1].k + 1 if captures else 0) + (1 if world.jitter_ms > 0 else 0)
    poses, speeds, rates = _simulate(n_robots, steps, fps, arena, rng, speed, body)
    clocks = {k.id: LedClock.random(k.blue, k.green, rng, world.led_rate_error, whole_phase=not world.led_async)
              for k in keys}
    odom_offset = rng.uniform(-math.pi, math.pi, n_robots)
    if distractors is True:
        dist_list = default_distractors(arena, rng)
    elif distractors is False:
        dist_list = []
    else:
        dist_list = list(distractors)
    occ_list: list[Occluder] = []
    if isinstance(occluder, Occluder):
        occ_list = [occluder]
    elif occluder is True:
        x0, y0, x1, y1 = arena
        size = 0.7
        start = frames // 3
        under = poses[captures[start].k if captures else 0, int(rng.integers(n_robots)), :2]  # over a robot
        ox = float(np.clip(under[0] - size * rng.uniform(0.3, 0.7), x0, x1 - size))
        oy = float(np.clip(under[1] - size * rng.uniform(0.3, 0.7), y0, y1 - size))
        occ_list = [Occluder(ox, oy, ox + size, oy + size, start, 2 * frames // 3)]
    truth: list[list[TruthRow]] = []
    margin = renderer.led_radius_px
    for f, cap in enumerate(captures):
        if cap.duplicate and truth:
            truth.append(list(truth[-1]))
            continue
        tau = cap.tau  # the exposure's start in nominal frames: the LED clocks' time base
        here, step = _interpolate(poses, tau)
        uv = cam.world_to_image(here[:, :2])
        rows = []
        for i, k in enumerate(keys):
            x, y, th = (float(a) for a in here[i])
            u, v = float(uv[i, 0]), float(uv[i, 1])
            in_image = margin <= u < cam.width - margin and margin <= v < cam.height - margin
            hidden = any(o.hides(x, y, f) for o in occ_list)
            beta = clocks[k.id].blue_share(tau, tau + world.exposure_frac)
            rows.append(TruthRow(id=k.id, u=u, v=v, x=x, y=y, theta=th, visible=in_image and not hidden,
                                 colour="blue" if beta >= 0.5 else "green",
                                 odom_theta=float(np.angle(np.exp(1j * (th + odom_offset[i])))),
                                 w=float(rates[step, i]), speed=float(speeds[step, i]),
                                 t=cap.t, blue_share=beta, k=cap.k))
        truth.append(rows)
    return Clip(camera=cam, renderer=renderer, keys=list(keys), fps=fps, truth=truth,
                phases={i: c.phase for i, c in clocks.items()}, distractors=dist_list, occluders=occ_list,
                clocks=clocks, captures=captures, world=world, exposure_s=world.exposure_frac / fps)
