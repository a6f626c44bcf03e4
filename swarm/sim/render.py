"""Renders a robot's upward camera frame from its true pose. Pure: poses in, an image out.

The ceiling is a plane, so for a pinhole camera the map from a pixel's undistorted normalized
coordinates n = (x, y, 1) to the ceiling point it sees is a homography:

    p_R = [dz * r1 + c_x * r3 ; dz * r2 + c_y * r3 ; r3] n      (homogeneous, in R)

with r_i the rows of R_RC, dz = H - h_cam and (c_x, c_y) the camera's offset in R. Composing
with the robot's pose in G and the texture's scale gives one 3x3 matrix per frame: the ceiling
texture is warped through it (``warpPerspective`` without distortion, ``remap`` of a precomputed
undistortion grid with it). The three beacon disks are drawn analytically on top, anti-aliased
by their exact distance to each pixel's ceiling point, then the frame gets optical blur and
sensor noise.

Optional scene content, all off by default (a default renderer's frames are unchanged):

- ``clutter``: other bright shapes on the ceiling, in G (``Clutter.disk``: lamps, stray spots;
  ``Clutter.tube``: neon tubes), drawn like the beacon disks from each pixel's ceiling point;
- ``marker``: a printed ArUco marker on the ceiling (``ArucoMarker``), sampled through the same
  per-pixel ceiling points (so distortion and mount apply), box-filtered over the pixel footprint;
- ``show_beacon=False``: no beacon disks (a marker-only scene);
- ``render(..., velocity=(v, w), exposure=s)``: motion blur, the mean of sub-frames along the arc
  driven during the exposure (centred on the given pose), noise added once;
- ``render(..., blur_sigma=...)``: another defocus for one frame;
- ``render(..., gain=g)``: the exposure of an auto-exposing camera (``AutoExposure``): the scene
  times g before the sensor's noise and its clipping at 255.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2
from swarm.core.kinematics import integrate_arc

U8Image = npt.NDArray[np.uint8]
F32Image = npt.NDArray[np.float32]
DEFAULT_SUBFRAMES = 12  # sub-poses of a motion-blurred frame


@dataclass(frozen=True)
class RenderParams:
    ceiling_level: float = 70.0  # mean grey of the lit ceiling
    disk_level: float = 235.0  # grey of a projected disk
    noise_sigma: float = 2.0  # sensor noise, grey levels
    blur_sigma: float = 0.6  # optics, pixels
    texture_m_per_px: float = 0.004
    tile_m: float = 0.6  # ceiling tile size
    margin_m: float = 2.5  # ceiling texture beyond the arena on every side


@dataclass
class AutoExposure:
    """A camera's auto-exposure: it meters each frame's mean grey and moves its gain (exposure
    time) towards ``target`` by the share ``rate`` per frame (in log), within [``min_gain``,
    ``max_gain``] (the frame period bounds the exposure; 1 is the exposure the ceiling's design
    level was set for). One per camera: it has state."""

    target: float = 80.0  # mean grey it aims at (about the sim's ceiling under every lamp)
    min_gain: float = 0.35
    max_gain: float = 3.0
    rate: float = 0.6
    gain: float = 1.0

    def __post_init__(self) -> None:
        if not (0 < self.target < 255 and 0 < self.min_gain <= self.max_gain and 0 < self.rate <= 1):
            raise ConfigError(f"auto-exposure: target in (0, 255), 0 < min_gain <= max_gain, rate in (0, 1], got "
                              f"{self.target}, {self.min_gain}, {self.max_gain}, {self.rate}")

    def update(self, frame: U8Image) -> float:
        """The gain for the next frame, after metering ``frame`` (taken at the present gain)."""
        mean = max(float(np.mean(frame)), 1.0)
        self.gain = float(np.clip(self.gain * (self.target / mean) ** self.rate, self.min_gain, self.max_gain))
        return self.gain


@dataclass(frozen=True)
class Clutter:
    """A bright shape on the ceiling that is not the beacon; position in G (metres, radians).

    ``shape`` "disk": a lamp or stray spot of ``radius``; "tube": a rectangle ``length`` x
    ``width`` whose long axis is at ``theta`` from G's x axis (a neon tube). ``level`` is its
    grey (None: the beacon's ``disk_level``). Build with ``Clutter.disk`` / ``Clutter.tube``.
    """

    shape: Literal["disk", "tube"]
    x: float
    y: float
    radius: float = 0.0
    length: float = 0.0
    width: float = 0.0
    theta: float = 0.0
    level: float | None = None

    def __post_init__(self) -> None:
        if self.shape not in ("disk", "tube"):
            raise ConfigError(f"clutter shape {self.shape!r} is not one of 'disk', 'tube'")
        sizes = ("radius",) if self.shape == "disk" else ("length", "width")
        for name in sizes:
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"clutter {self.shape} {name} must be a positive number of metres, got {value!r}")
        if self.level is not None and not 0.0 <= self.level <= 255.0:
            raise ConfigError(f"clutter level must be a grey in [0, 255], got {self.level!r}")

    @staticmethod
    def disk(x: float, y: float, radius: float, level: float | None = None) -> Clutter:
        return Clutter("disk", x, y, radius=radius, level=level)

    @staticmethod
    def tube(
        x: float, y: float, length: float, width: float, theta: float = 0.0, level: float | None = None
    ) -> Clutter:
        return Clutter("tube", x, y, length=length, width=width, theta=theta, level=level)

    def outline(self) -> FloatArray:
        """Points (16, 2) in G around the shape, to bound its image."""
        a = np.linspace(0.0, 2.0 * np.pi, 16, endpoint=False)
        if self.shape == "disk":
            return np.column_stack((self.x + self.radius * np.cos(a), self.y + self.radius * np.sin(a)))
        # a tube's bounding rectangle sampled along its edges
        s = np.linspace(-0.5, 0.5, 4)
        local = np.vstack([np.column_stack((s * self.length, np.full(4, e * self.width / 2))) for e in (-1, 1)]
                          + [np.column_stack((np.full(4, e * self.length / 2), s * self.width)) for e in (-1, 1)])
        return Pose2(self.x, self.y, self.theta).apply(local)


@dataclass(frozen=True)
class ArucoMarker:
    """A printed ArUco marker on the ceiling, facing down, with a white quiet border.

    Its frame (like the beacon frame B): origin at the marker's centre, x along the marker's "up"
    (from its bottom edge to its top edge as printed), y towards its right edge as printed, z up.
    So ``marker_in_world = beacon_in_world`` gives the same robot poses the same truth. ``side``
    is the black square's outer side (metres); the quiet border is ``quiet_modules`` modules wide.
    """

    marker_in_world: Pose2
    side: float = 0.45
    marker_id: int = 0
    dictionary: int = cv2.aruco.DICT_4X4_50
    quiet_modules: int = 1
    white: float = 200.0  # grey of the lit paper
    black: float = 25.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.side) and self.side > 0):
            raise ConfigError(f"marker side must be a positive number of metres, got {self.side!r}")
        if self.quiet_modules < 0:
            raise ConfigError(f"marker quiet_modules must be >= 0, got {self.quiet_modules}")

    @property
    def modules(self) -> int:
        """Modules along one side of the black square (data bits plus the black border)."""
        return int(cv2.aruco.getPredefinedDictionary(self.dictionary).markerSize) + 2

    @property
    def module_m(self) -> float:
        return self.side / self.modules

    def corners_in_marker(self) -> FloatArray:
        """The black square's corners (4, 2) in the marker frame, in ArUco's order as printed:
        top-left, top-right, bottom-right, bottom-left."""
        h = self.side / 2.0
        return np.array([[h, -h], [h, h], [-h, h], [-h, -h]])

    def grid(self) -> F32Image:
        """Module greys (n, n) of the printed sheet, quiet border included; row 0 is the top."""
        d = cv2.aruco.getPredefinedDictionary(self.dictionary)
        bits = cv2.aruco.generateImageMarker(d, self.marker_id, self.modules, borderBits=1)
        q = self.quiet_modules
        sheet = np.pad(bits, q, constant_values=255).astype(np.float32) / 255.0
        out: F32Image = (self.black + (self.white - self.black) * sheet).astype(np.float32)
        return out


def make_ceiling_texture(
    extent: tuple[float, float, float, float], m_per_px: float, params: RenderParams, rng: np.random.Generator
) -> U8Image:
    """A tiled ceiling over ``extent`` = (x_min, y_min, x_max, y_max) in G, metres."""
    x_min, y_min, x_max, y_max = extent
    w = int(np.ceil((x_max - x_min) / m_per_px))
    h = int(np.ceil((y_max - y_min) / m_per_px))
    shade = rng.normal(0.0, 1.0, size=(max(h // 100, 2), max(w // 100, 2))).astype(np.float32)
    tex = params.ceiling_level + 6.0 * cv2.resize(shade, (w, h), interpolation=cv2.INTER_CUBIC)
    tex += rng.normal(0.0, 2.0, size=(h, w)).astype(np.float32)  # fine grain of the tiles
    xs = x_min + (np.arange(w) + 0.5) * m_per_px
    ys = y_min + (np.arange(h) + 0.5) * m_per_px
    line = 0.012  # tile joints, metres wide
    on_x = (np.mod(xs, params.tile_m) < line)[None, :]
    on_y = (np.mod(ys, params.tile_m) < line)[:, None]
    tex = np.where(on_x | on_y, tex - 18.0, tex)
    out: U8Image = np.clip(tex, 0, 255).astype(np.uint8)
    return out


def exposure_poses(robot_in_world: Pose2, velocity: tuple[float, float], exposure: float, n: int) -> list[Pose2]:
    """``n`` poses along the arc driven at ``velocity`` = (v m/s, w rad/s, in R) during ``exposure``
    seconds, at the centres of ``n`` equal slices of the exposure, centred on ``robot_in_world``."""
    v, w = velocity
    if not (math.isfinite(v) and math.isfinite(w)):
        raise ValueError(f"velocity must be finite (v m/s, w rad/s), got {velocity!r}")
    if not (math.isfinite(exposure) and exposure >= 0):
        raise ValueError(f"exposure must be a non-negative number of seconds, got {exposure!r}")
    if n < 1:
        raise ValueError(f"subframes must be >= 1, got {n}")
    if exposure == 0 or (v == 0 and w == 0) or n == 1:
        return [robot_in_world]
    poses = []
    for k in range(n):
        t = exposure * ((k + 0.5) / n - 0.5)
        ds, dtheta = v * t, w * t  # wheel base 1: the arc only depends on ds and dtheta
        poses.append(integrate_arc(robot_in_world, ds - dtheta / 2.0, ds + dtheta / 2.0, 1.0))
    return poses


class CeilingRenderer:
    """Renders frames of one camera model under one ceiling, beacon (and clutter, marker) and lighting."""

    def __init__(
        self,
        *,
        camera: UpwardCamera,
        ceiling_height: float,
        geometry: BeaconGeometry,
        beacon_in_world: Pose2,
        extent: tuple[float, float, float, float],
        params: RenderParams = RenderParams(),
        seed: int = 0,
        clutter: tuple[Clutter, ...] = (),
        marker: ArucoMarker | None = None,
        show_beacon: bool = True,
    ) -> None:
        self.camera = camera
        self.H = ceiling_height
        self.geometry = geometry
        self.params = params
        self.clutter = tuple(clutter)
        self.marker = marker
        self.show_beacon = show_beacon
        self.width, self.height = camera.info.width, camera.info.height
        rng = np.random.default_rng(seed)
        m = params.margin_m
        self.extent = (extent[0] - m, extent[1] - m, extent[2] + m, extent[3] + m)
        self.texture = make_ceiling_texture(self.extent, params.texture_m_per_px, params, rng)
        mpp = params.texture_m_per_px
        self.world_to_texture = np.array(
            [[1 / mpp, 0.0, -self.extent[0] / mpp - 0.5], [0.0, 1 / mpp, -self.extent[1] / mpp - 0.5], [0, 0, 1]]
        )
        self.disks_in_world = beacon_in_world.apply(geometry.points_in_beacon())
        r = camera.R_robot_camera
        dz = ceiling_height - camera.h_cam
        cx, cy = camera.camera_in_robot[0], camera.camera_in_robot[1]
        self.normalized_to_robot = np.vstack((dz * r[0] + cx * r[2], dz * r[1] + cy * r[2], r[2]))
        self.K_inv = np.linalg.inv(camera.K)
        self.footprint = dz / float(np.sqrt(camera.K[0, 0] * camera.K[1, 1]))
        self.grid: tuple[FloatArray, FloatArray] | None = None
        if camera.info.has_distortion:
            us, vs = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
            n = camera.normalized(np.column_stack((us.ravel(), vs.ravel())))
            self.grid = (n[:, 0].reshape(self.height, self.width), n[:, 1].reshape(self.height, self.width))
        self.noise = rng.normal(0.0, params.noise_sigma, size=(2 * self.height, 2 * self.width)).astype(np.float32)
        self.rng = rng
        self._sheet: tuple[ArucoMarker, F32Image, F32Image] | None = None
        if marker is not None:
            sheet = marker.grid()
            # a ring of "not paper" cells around the sheet: value 0, coverage 0
            self._sheet = (marker, np.pad(sheet, 1), np.pad(np.ones_like(sheet), 1))

    def set_texture(self, texture: U8Image) -> None:
        """Replace the ceiling texture by another of the same shape over the same extent (e.g. a lit
        ceiling of ``swarm.sim.ceilings``); the next frames show it."""
        if texture.shape != self.texture.shape or texture.dtype != np.uint8:
            raise ValueError(f"texture must be uint8 {self.texture.shape}, got {texture.dtype} {texture.shape}")
        self.texture = texture

    def _normalized_to_world(self, robot_in_world: Pose2) -> FloatArray:
        out: FloatArray = robot_in_world.as_matrix() @ self.normalized_to_robot
        return out

    def _normalized(self, u0: int, v0: int, u1: int, v1: int) -> tuple[FloatArray, FloatArray]:
        """Undistorted normalized coordinates of the pixel block [v0:v1, u0:u1]."""
        if self.grid is not None:
            return self.grid[0][v0:v1, u0:u1], self.grid[1][v0:v1, u0:u1]
        us, vs = np.meshgrid(np.arange(u0, u1, dtype=np.float64), np.arange(v0, v1, dtype=np.float64))
        k = self.K_inv
        return k[0, 0] * us + k[0, 1] * vs + k[0, 2], k[1, 1] * vs + k[1, 2]

    def _ceiling_of_block(self, n2w: FloatArray, u0: int, v0: int, u1: int, v1: int) -> tuple[FloatArray, FloatArray]:
        """Ceiling points (x, y in G, each (v1 - v0, u1 - u0)) seen by the pixels of a block."""
        x, y = self._normalized(u0, v0, u1, v1)
        den = n2w[2, 0] * x + n2w[2, 1] * y + n2w[2, 2]
        wx = (n2w[0, 0] * x + n2w[0, 1] * y + n2w[0, 2]) / den
        wy = (n2w[1, 0] * x + n2w[1, 1] * y + n2w[1, 2]) / den
        return wx, wy

    def _block_around(
        self, points_in_world: FloatArray, robot_in_world: Pose2, pad: int
    ) -> tuple[int, int, int, int] | None:
        """The clipped pixel box (u0, v0, u1, v1) around the images of ceiling points, or None if off-frame."""
        px = self.camera.ceiling_to_pixels(robot_in_world.inverse().apply(points_in_world), self.H)
        px = px[np.all(np.isfinite(px), axis=1)]
        if len(px) == 0:
            return None
        u0, v0 = max(int(px[:, 0].min()) - pad, 0), max(int(px[:, 1].min()) - pad, 0)
        u1, v1 = min(int(px[:, 0].max()) + pad + 1, self.width), min(int(px[:, 1].max()) + pad + 1, self.height)
        if u0 >= u1 or v0 >= v1:
            return None
        return u0, v0, u1, v1

    def render(
        self,
        robot_in_world: Pose2,
        *,
        velocity: tuple[float, float] = (0.0, 0.0),
        exposure: float = 0.0,
        blur_sigma: float | None = None,
        subframes: int = DEFAULT_SUBFRAMES,
        gain: float = 1.0,
    ) -> U8Image:
        """The grey frame (height, width) the robot's camera sees at ``robot_in_world``.

        ``velocity`` = (v m/s, w rad/s) in R and ``exposure`` (s): motion blur over that arc,
        ``subframes`` sub-poses centred on ``robot_in_world``. ``blur_sigma`` (pixels) overrides
        the params' defocus for this frame. ``gain`` scales the light collected (auto-exposure).
        """
        poses = exposure_poses(robot_in_world, velocity, exposure, subframes)
        img = self._scene(poses[0])
        if len(poses) > 1:
            for pose in poses[1:]:
                img += self._scene(pose)
            img *= np.float32(1.0 / len(poses))
        p = self.params
        sigma = p.blur_sigma if blur_sigma is None else blur_sigma
        if sigma > 0:
            img = np.asarray(cv2.GaussianBlur(img, (0, 0), sigma), dtype=np.float32)
        if gain != 1.0:
            img *= np.float32(gain)
        oy = int(self.rng.integers(0, self.height))
        ox = int(self.rng.integers(0, self.width))
        img += self.noise[oy : oy + self.height, ox : ox + self.width]
        out: U8Image = np.clip(img + 0.5, 0, 255).astype(np.uint8)
        return out

    def _scene(self, robot_in_world: Pose2) -> F32Image:
        """The sharp, noiseless frame (float32) at one pose: ceiling, clutter, marker, beacon."""
        n2w = self._normalized_to_world(robot_in_world)
        n2t = self.world_to_texture @ n2w
        size = (self.width, self.height)
        if self.grid is None:
            pix2tex = n2t @ self.K_inv
            base = cv2.warpPerspective(
                self.texture, pix2tex, size, flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                borderMode=cv2.BORDER_REPLICATE,
            )
        else:
            x, y = self.grid
            den = n2t[2, 0] * x + n2t[2, 1] * y + n2t[2, 2]
            map_x = ((n2t[0, 0] * x + n2t[0, 1] * y + n2t[0, 2]) / den).astype(np.float32)
            map_y = ((n2t[1, 0] * x + n2t[1, 1] * y + n2t[1, 2]) / den).astype(np.float32)
            base = cv2.remap(self.texture, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        img: F32Image = base.astype(np.float32)
        for item in self.clutter:
            self._draw_clutter(img, item, robot_in_world, n2w)
        if self._sheet is not None:
            self._draw_marker(img, self._sheet, robot_in_world, n2w)
        if self.show_beacon:
            self._draw_disks(img, robot_in_world, n2w)
        return img

    def _draw_disks(self, img: F32Image, robot_in_world: Pose2, n2w: FloatArray) -> None:
        r = self.geometry.r
        world_to_robot = robot_in_world.inverse()
        centres_px = self.camera.ceiling_to_pixels(world_to_robot.apply(self.disks_in_world), self.H)
        half = int(np.ceil(1.5 * r / self.footprint)) + 3
        for (cu, cv), centre in zip(centres_px, self.disks_in_world):
            self._draw_disk(img, n2w, (cu, cv), centre, r, half, self.params.disk_level)

    def _draw_disk(
        self, img: F32Image, n2w: FloatArray, centre_px: tuple[float, float], centre: FloatArray, r: float,
        half: int, level: float,
    ) -> None:
        """A disk of radius ``r`` at ``centre`` in G, in the block of ``half`` pixels around ``centre_px``."""
        cu, cv = centre_px
        if not (np.isfinite(cu) and np.isfinite(cv)):
            return
        u0, u1 = max(int(cu) - half, 0), min(int(cu) + half + 1, self.width)
        v0, v1 = max(int(cv) - half, 0), min(int(cv) + half + 1, self.height)
        if u0 >= u1 or v0 >= v1:
            return
        wx, wy = self._ceiling_of_block(n2w, u0, v0, u1, v1)
        dist = np.hypot(wx - centre[0], wy - centre[1])
        cover = np.clip(0.5 + (r - dist) / self.footprint, 0.0, 1.0).astype(np.float32)
        block = img[v0:v1, u0:u1]
        block += cover * (level - block)

    def _draw_clutter(self, img: F32Image, item: Clutter, robot_in_world: Pose2, n2w: FloatArray) -> None:
        level = self.params.disk_level if item.level is None else item.level
        box = self._block_around(item.outline(), robot_in_world, pad=3)
        if box is None:
            return
        u0, v0, u1, v1 = box
        wx, wy = self._ceiling_of_block(n2w, u0, v0, u1, v1)
        if item.shape == "disk":
            signed = np.hypot(wx - item.x, wy - item.y) - item.radius
        else:  # exact signed distance to the rectangle, in its own frame
            c, s = math.cos(item.theta), math.sin(item.theta)
            dx, dy = wx - item.x, wy - item.y
            ex = np.abs(c * dx + s * dy) - item.length / 2.0
            ey = np.abs(-s * dx + c * dy) - item.width / 2.0
            signed = np.hypot(np.maximum(ex, 0.0), np.maximum(ey, 0.0)) + np.minimum(np.maximum(ex, ey), 0.0)
        cover = np.clip(0.5 - signed / self.footprint, 0.0, 1.0).astype(np.float32)
        block = img[v0:v1, u0:u1]
        block += cover * (np.float32(level) - block)

    def _draw_marker(
        self, img: F32Image, sheet: tuple[ArucoMarker, F32Image, F32Image], robot_in_world: Pose2, n2w: FloatArray
    ) -> None:
        marker, values, mask = sheet
        module = marker.module_m
        half_sheet = (marker.modules / 2.0 + marker.quiet_modules) * module
        s = np.linspace(-half_sheet, half_sheet, 9)
        edge = np.concatenate([np.column_stack((s, np.full(9, e))) for e in (-half_sheet, half_sheet)]
                              + [np.column_stack((np.full(9, e), s)) for e in (-half_sheet, half_sheet)])
        box = self._block_around(marker.marker_in_world.apply(edge), robot_in_world, pad=3)
        if box is None:
            return
        u0, v0, u1, v1 = box
        wx, wy = self._ceiling_of_block(n2w, u0, v0, u1, v1)
        pose = marker.marker_in_world
        c, s_ = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = wx - pose.x, wy - pose.y
        x_m, y_m = c * dx + s_ * dy, -s_ * dx + c * dy
        # cell coordinates in the padded sheet: columns along the marker's y, rows against its x
        gx = y_m / module + half_sheet / module + 1.0
        gy = -x_m / module + half_sheet / module + 1.0
        w = min(self.footprint / module, 1.0)  # the pixel's footprint, in modules
        painted = _box_sample(values, gx, gy, w)
        cover = _box_sample(mask, gx, gy, w)
        block = img[v0:v1, u0:u1]
        block *= 1.0 - cover
        block += painted


def _box_sample(cells: F32Image, gx: FloatArray, gy: FloatArray, w: float) -> F32Image:
    """Mean of a piecewise-constant grid over the w x w square (cell units, w <= 1) centred on each
    (gx, gy); cell (i, j) spans columns [j, j + 1) and rows [i, i + 1). Outside: the edge cells."""
    rows, cols = cells.shape
    x0, y0 = gx - w / 2.0, gy - w / 2.0
    j0, i0 = np.floor(x0), np.floor(y0)
    fx = np.clip((j0 + 1.0 - x0) / w, 0.0, 1.0)  # share of column j0
    fy = np.clip((i0 + 1.0 - y0) / w, 0.0, 1.0)
    ja, jb = np.clip(j0, 0, cols - 1).astype(np.intp), np.clip(j0 + 1, 0, cols - 1).astype(np.intp)
    ia, ib = np.clip(i0, 0, rows - 1).astype(np.intp), np.clip(i0 + 1, 0, rows - 1).astype(np.intp)
    top = fx * cells[ia, ja] + (1.0 - fx) * cells[ia, jb]
    bottom = fx * cells[ib, ja] + (1.0 - fx) * cells[ib, jb]
    out: F32Image = (fy * top + (1.0 - fy) * bottom).astype(np.float32)
    return out
