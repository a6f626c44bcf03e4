"""Renders a robot's upward camera frame from its true pose. Pure: poses in, an image out.

A frame is the ceiling texture (``swarm.sim.ceiling_texture``) warped through the frame's
homography from pixels to ceiling points (``swarm.sim.pixel_geometry``), with the beacon's three
disks drawn analytically on top (``swarm.sim.beacon_disks``), then optical blur and sensor noise.

Optional scene content, all off by default (a default renderer's frames are unchanged):

- ``clutter``: other bright shapes on the ceiling, in G (``swarm.sim.clutter``: ``Clutter.disk``,
  lamps and stray spots; ``Clutter.tube``, neon tubes), drawn like the beacon disks from each
  pixel's ceiling point;
- ``marker``: a printed ArUco marker on the ceiling (``swarm.sim.aruco_marker``), sampled through
  the same per-pixel ceiling points (so distortion and mount apply), box-filtered over the pixel
  footprint;
- ``show_beacon=False``: no beacon disks (a marker-only scene);
- ``render(..., velocity=(v, w), exposure=s)``: motion blur, the mean of sub-frames along the arc
  driven during the exposure (centred on the given pose), noise added once;
- ``render(..., blur_sigma=...)``: another defocus for one frame;
- ``render(..., gain=g)``: the exposure of an auto-exposing camera (``swarm.sim.auto_exposure``):
  the scene times g before the sensor's noise and its clipping at 255;
- ``projector``: a real projector's optics (``swarm.sim.projector_optics``: tilt, defocus,
  vignetting, room light) for the beacon's disks; None, the default, draws them ideal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.geometry import Pose2
from swarm.core.kinematics import integrate_arc
from swarm.sim.aruco_marker import ArucoMarker, MarkerSheet
from swarm.sim.beacon_disks import BeaconDisks
from swarm.sim.ceiling_texture import make_ceiling_texture, warp_texture, world_to_texture
from swarm.sim.clutter import Clutter, draw_clutter
from swarm.sim.pixel_geometry import PixelGeometry
from swarm.sim.projector_optics import ProjectorOptics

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
        projector: ProjectorOptics | None = None,
    ) -> None:
        self.camera = camera
        self.H = ceiling_height
        self.geometry = geometry
        self.params = params
        self.clutter = tuple(clutter)
        self.marker = marker
        self.show_beacon = show_beacon
        self.beacon_brightness = 1.0
        self.others: dict[str, tuple[BeaconDisks, float, bool]] = {}  # more beacons: disks, brightness, shown
        self.width, self.height = camera.info.width, camera.info.height
        rng = np.random.default_rng(seed)
        m = params.margin_m
        self.extent = (extent[0] - m, extent[1] - m, extent[2] + m, extent[3] + m)
        self.texture = make_ceiling_texture(self.extent, params.texture_m_per_px, level=params.ceiling_level,
                                            tile_m=params.tile_m, rng=rng)
        self.world_to_texture = world_to_texture(self.extent, params.texture_m_per_px)
        self.pixels = PixelGeometry(camera, ceiling_height)
        self.projector = projector  # the projector's optics (None: ideal disks, exactly where designed)
        self.beacon = BeaconDisks(geometry, beacon_in_world, self.pixels, projector)
        self.noise = rng.normal(0.0, params.noise_sigma, size=(2 * self.height, 2 * self.width)).astype(np.float32)
        self.rng = rng
        self._sheet = None if marker is None else MarkerSheet(marker)

    def set_beacon(self, geometry: BeaconGeometry, beacon_in_world: Pose2, *, shown: bool = True,
                   brightness: float = 1.0, name: str = "") -> None:
        """Project beacon ``name`` ("": the renderer's own; another name: one more, a second
        navigator's) elsewhere, of another size or brightness (1: the disks at ``params.disk_level``),
        or not at all; the next frames show it."""
        if name:
            self.others[name] = (BeaconDisks(geometry, beacon_in_world, self.pixels, self.projector), brightness,
                                 shown)
            return
        self.geometry = geometry
        self.beacon = BeaconDisks(geometry, beacon_in_world, self.pixels, self.projector)
        self.show_beacon = shown
        self.beacon_brightness = brightness

    def set_texture(self, texture: U8Image) -> None:
        """Replace the ceiling texture by another of the same shape over the same extent (e.g. a lit
        ceiling of ``swarm.sim.ceilings``); the next frames show it."""
        if texture.shape != self.texture.shape or texture.dtype != np.uint8:
            raise ValueError(f"texture must be uint8 {self.texture.shape}, got {texture.dtype} {texture.shape}")
        self.texture = texture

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
        n2w = self.pixels.normalized_to_world(robot_in_world)
        img: F32Image = warp_texture(self.texture, self.world_to_texture @ n2w, self.pixels).astype(np.float32)
        for item in self.clutter:
            level = self.params.disk_level if item.level is None else item.level
            draw_clutter(img, item, level, self.pixels, robot_in_world, n2w)
        if self._sheet is not None:
            self._sheet.draw(img, self.pixels, robot_in_world, n2w)
        ceiling = self.params.ceiling_level
        disk_level = self.params.disk_level
        if self.projector is not None and self.projector.ambient > 0:  # room light on ceiling and disks alike
            img += np.float32(self.projector.ambient)
            ceiling += self.projector.ambient
            disk_level += self.projector.ambient
        if self.show_beacon:
            level = ceiling + self.beacon_brightness * (disk_level - ceiling)
            self.beacon.draw(img, level, robot_in_world, n2w, floor=ceiling)
        for disks, brightness, shown in self.others.values():
            if shown:
                disks.draw(img, ceiling + brightness * (disk_level - ceiling), robot_in_world, n2w, floor=ceiling)
        return img
