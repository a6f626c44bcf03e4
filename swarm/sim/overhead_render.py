"""Frames of the simulated overhead camera (pure: what is in view in, a BGR image out).

What a frame holds, back to front: a dim textured floor (tiles, grain, a darker surround, a
vignette), a dark disk per robot body under its LED, each LED as an anti-aliased bright spot
(a near-saturated core and a coloured halo: blue about BGR (255, 120, 40), green about
(60, 255, 80); an exposure that straddles a switch records the additive mix), distractor lights
(``Distractor``: a steady lamp, a diffuse reflection, a moving specular glare, a light blinking
colours of its own), occluders (``Occluder``: a dark board hiding everything under it for some
frames), then sensor noise, and last the camera's JPEG compression (``jpeg_quality``).
Everything is placed through the camera's lens distortion (swarm.sim.overhead_camera): the floor
is warped through it once, spots and boards are drawn at their distorted positions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.errors import ConfigError
from swarm.sim.led_clock import Colour
from swarm.sim.overhead_camera import Arena, OverheadCamera

FloatArray = npt.NDArray[np.float64]
U8Image = npt.NDArray[np.uint8]
BGR = tuple[float, float, float]

BLUE_HALO = (255.0, 120.0, 40.0)
BLUE_CORE = (255.0, 205.0, 170.0)
GREEN_HALO = (60.0, 255.0, 80.0)
GREEN_CORE = (175.0, 255.0, 185.0)
BODY_BGR = (24.0, 23.0, 26.0)
NOISE_MARGIN = 16  # pixels of slack in the noise bank, for random offsets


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

    def light(self) -> tuple[BGR, BGR] | None:
        """(halo, core) BGR of the light this exposure recorded, None when off."""
        if self.colour is None:
            return None
        beta = (1.0 if self.colour == "blue" else 0.0) if self.blue_share is None else self.blue_share
        return mix_light(beta)


def mix_light(beta: float) -> tuple[BGR, BGR]:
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
    """A light that is not a robot, at (x, y) on the LED plane (metres, G), as it is in one frame.

    kind "lamp": a steady bright light of colour ``bgr``; "reflection": a dim, diffuse spot of
    colour ``bgr``; "glare": a specular reflection of a lamp on the floor, whitish ``bgr``, large and
    bright enough to saturate (``size``, ``brightness``); "blinker": an LED-like light, blue (+1) /
    green (-1) per frame following ``pattern`` (repeating), or blue for the share ``blue_share`` of
    this exposure (a light on its own clock, swarm.sim.distractors), a code that is nobody's.
    """

    kind: Literal["lamp", "reflection", "blinker", "glare"]
    x: float
    y: float
    bgr: BGR = (200.0, 240.0, 255.0)
    pattern: tuple[int, ...] = ()
    size: float = 1.0  # relative to the renderer's LED radius
    blue_share: float | None = None
    brightness: float = 1.0

    def __post_init__(self) -> None:
        if self.kind not in ("lamp", "reflection", "blinker", "glare"):
            raise ConfigError(f"distractor kind {self.kind!r} is not one of lamp, reflection, blinker, glare")
        if self.kind == "blinker" and self.blue_share is None and (
                not self.pattern or any(p not in (1, -1) for p in self.pattern)):
            raise ConfigError("a blinker distractor needs a pattern of +1 (blue) / -1 (green) values or a blue_share")

    def colour_at(self, frame: int) -> Colour | None:
        if self.kind != "blinker":
            return None
        if self.blue_share is not None:
            return "blue" if self.blue_share >= 0.5 else "green"
        return "blue" if self.pattern[frame % len(self.pattern)] > 0 else "green"

    def light_at(self, frame: int) -> tuple[BGR, BGR]:
        """A blinker's (halo, core) BGR in ``frame``."""
        if self.blue_share is not None:
            return mix_light(self.blue_share)
        return mix_light(1.0 if self.colour_at(frame) == "blue" else 0.0)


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

    def outline(self, per_side: int = 8) -> FloatArray:
        """Points (4 * per_side, 2) around the board's edge, dense enough to bend with the lens."""
        s = np.linspace(0.0, 1.0, per_side, endpoint=False)[:, None]
        c = np.array([[self.x0, self.y0], [self.x1, self.y0], [self.x1, self.y1], [self.x0, self.y1]])
        return np.concatenate([c[i] + s * (c[(i + 1) % 4] - c[i]) for i in range(4)])


class OverheadRenderer:
    """Frames of the overhead camera. Deterministic: the same ``seed`` and frame number give the same
    image. ``jpeg_quality`` (1..100; None or 0: off) compresses every frame as an MJPG webcam does."""

    def __init__(self, camera: OverheadCamera, *, seed: int, noise_sigma: float = 2.0,
                 led_radius_px: float | None = None, arena: Arena = (0.0, 0.0, 3.0, 3.0),
                 body_radius_m: float = 0.03, floor_level: float = 45.0, jpeg_quality: int | None = None) -> None:
        if noise_sigma < 0:
            raise ConfigError(f"noise_sigma must be >= 0, got {noise_sigma}")
        if jpeg_quality is not None and not 0 <= jpeg_quality <= 100:
            raise ConfigError(f"jpeg_quality must be 1..100 (0 or none: off), got {jpeg_quality}")
        self.camera = camera
        self.seed = seed
        self.noise_sigma = noise_sigma
        self.jpeg_quality = jpeg_quality or None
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
        M = cam.plane_to_image(0.0) @ tex_to_world  # texture to undistorted pixels
        border = (level * 0.3,) * 3
        if cam.has_distortion:  # every image pixel looks up its undistorted pixel, then the texture
            grid = np.stack(np.meshgrid(np.arange(cam.width, dtype=np.float64),
                                        np.arange(cam.height, dtype=np.float64)), axis=-1).reshape(-1, 2)
            hom = np.c_[cam.undistort(grid), np.ones(len(grid))] @ np.linalg.inv(M).T
            tex_px = (hom[:, :2] / hom[:, 2:3]).astype(np.float32).reshape(cam.height, cam.width, 2)
            img = cv2.remap(tex, tex_px[..., 0], tex_px[..., 1], cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=border)
        else:
            img = cv2.warpPerspective(tex, M, (cam.width, cam.height), flags=cv2.INTER_LINEAR,
                                      borderMode=cv2.BORDER_CONSTANT, borderValue=border)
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
        spots: list[tuple[float, float, BGR, BGR, float, float]] = []
        if leds:
            for d, (u, v) in zip(leds, pts):
                light = d.light()
                if light is not None:
                    spots.append((u, v, light[0], light[1], d.intensity, 1.0))
        if distractors:
            dpx = cam.world_to_image(np.array([[d.x, d.y] for d in distractors]))
        for dist, (u, v) in zip(distractors, dpx if distractors else ()):
            if dist.kind == "blinker":
                halo, core = dist.light_at(frame)
                spots.append((u, v, halo, core, dist.brightness, dist.size))
            elif dist.kind == "lamp":
                spots.append((u, v, dist.bgr, (255.0, 255.0, 255.0), dist.brightness, 1.6 * dist.size))
            elif dist.kind == "glare":
                b = dist.brightness
                self._draw_glow(img, u, v, dist.bgr, 1.3 * dist.size * self.led_radius_px, gain=0.9 * b)
                spots.append((u, v, dist.bgr, (255.0, 255.0, 255.0), b, dist.size))
            else:
                self._draw_glow(img, u, v, dist.bgr, 2.6 * dist.size * self.led_radius_px)
        for u, v, halo, core, intensity, size in spots:
            self._draw_spot(img, u, v, halo, core, intensity, size * self.led_radius_px)
        for occ in occluders:
            if occ.active(frame):
                outline = occ.outline(8 if cam.has_distortion else 1)  # straight edges bend through a lens
                poly = np.round(cam.world_to_image(outline, z=cam.led_height + 0.05) * 16).astype(np.int32)
                cv2.fillPoly(img, [poly], (52.0, 58.0, 66.0), cv2.LINE_AA, 4)
        if self.noise_sigma > 0:
            rng = np.random.default_rng([self.seed, 11, frame])
            k = int(rng.integers(2))
            dy, dx = (int(a) for a in rng.integers(NOISE_MARGIN, size=2))
            noise = self._noise[k, dy:dy + cam.height, dx:dx + cam.width]
            img = np.asarray(cv2.add(img, noise, dtype=cv2.CV_8U), dtype=np.uint8)
        if self.jpeg_quality:
            img = jpeg_round_trip(img, self.jpeg_quality)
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

    def _draw_spot(self, img: U8Image, u: float, v: float, halo: BGR, core: BGR, intensity: float,
                   radius: float) -> None:
        found = self._patch(img, u, v, 3.0 * radius)
        if found is None:
            return
        rows, cols, dist = found
        core_w = np.clip(0.55 * radius + 0.5 - dist, 0.0, 1.0)  # anti-aliased disk
        halo_w = np.exp(-0.5 * (dist / (0.75 * radius)) ** 2)
        add = (intensity * (core_w[:, :, None] * np.array(core) * 0.8 + halo_w[:, :, None] * np.array(halo)))
        region = img[rows, cols].astype(np.float32)
        img[rows, cols] = np.clip(region + add, 0, 255).astype(np.uint8)

    def _draw_glow(self, img: U8Image, u: float, v: float, bgr: BGR, sigma: float, gain: float = 0.62) -> None:
        found = self._patch(img, u, v, 2.5 * sigma)
        if found is None:
            return
        rows, cols, dist = found
        w = np.exp(-0.5 * (dist / sigma) ** 2) * gain
        region = img[rows, cols].astype(np.float32)
        img[rows, cols] = np.clip(region + w[:, :, None] * np.array(bgr), 0, 255).astype(np.uint8)


def jpeg_round_trip(img: U8Image, quality: int) -> U8Image:
    """``img`` as it comes out of a JPEG encoder at ``quality`` and a decoder (an MJPG webcam)."""
    ok, data = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise ConfigError(f"OpenCV cannot JPEG-encode a {img.shape} image")
    out = cv2.imdecode(data, cv2.IMREAD_COLOR)
    return np.asarray(out, dtype=np.uint8)
