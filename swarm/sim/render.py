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
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from swarm.beacon import BeaconGeometry
from swarm.camera import UpwardCamera
from swarm.geometry import FloatArray, Pose2

U8Image = npt.NDArray[np.uint8]


@dataclass(frozen=True)
class RenderParams:
    ceiling_level: float = 70.0  # mean grey of the lit ceiling
    disk_level: float = 235.0  # grey of a projected disk
    noise_sigma: float = 2.0  # sensor noise, grey levels
    blur_sigma: float = 0.6  # optics, pixels
    texture_m_per_px: float = 0.004
    tile_m: float = 0.6  # ceiling tile size
    margin_m: float = 2.5  # ceiling texture beyond the arena on every side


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


class CeilingRenderer:
    """Renders frames of one camera model under one ceiling, beacon and lighting."""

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
    ) -> None:
        self.camera = camera
        self.H = ceiling_height
        self.geometry = geometry
        self.params = params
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

    def render(self, robot_in_world: Pose2) -> U8Image:
        """The grey frame (height, width) the robot's camera sees at ``robot_in_world``."""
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
        img = base.astype(np.float32)
        self._draw_disks(img, robot_in_world, n2w)
        p = self.params
        if p.blur_sigma > 0:
            img = np.asarray(cv2.GaussianBlur(img, (0, 0), p.blur_sigma), dtype=np.float32)
        oy = int(self.rng.integers(0, self.height))
        ox = int(self.rng.integers(0, self.width))
        img += self.noise[oy : oy + self.height, ox : ox + self.width]
        out: U8Image = np.clip(img + 0.5, 0, 255).astype(np.uint8)
        return out

    def _draw_disks(self, img: npt.NDArray[np.float32], robot_in_world: Pose2, n2w: FloatArray) -> None:
        r = self.geometry.r
        world_to_robot = robot_in_world.inverse()
        centres_px = self.camera.ceiling_to_pixels(world_to_robot.apply(self.disks_in_world), self.H)
        half = int(np.ceil(1.5 * r / self.footprint)) + 3
        level = self.params.disk_level
        for (cu, cv), centre in zip(centres_px, self.disks_in_world):
            if not (np.isfinite(cu) and np.isfinite(cv)):
                continue
            u0, u1 = max(int(cu) - half, 0), min(int(cu) + half + 1, self.width)
            v0, v1 = max(int(cv) - half, 0), min(int(cv) + half + 1, self.height)
            if u0 >= u1 or v0 >= v1:
                continue
            x, y = self._normalized(u0, v0, u1, v1)
            den = n2w[2, 0] * x + n2w[2, 1] * y + n2w[2, 2]
            wx = (n2w[0, 0] * x + n2w[0, 1] * y + n2w[0, 2]) / den
            wy = (n2w[1, 0] * x + n2w[1, 1] * y + n2w[1, 2]) / den
            dist = np.hypot(wx - centre[0], wy - centre[1])
            cover = np.clip(0.5 + (r - dist) / self.footprint, 0.0, 1.0).astype(np.float32)
            block = img[v0:v1, u0:u1]
            block += cover * (level - block)
