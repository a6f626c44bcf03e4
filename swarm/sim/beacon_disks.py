"""The beacon's three disks in a robot's upward frame, drawn analytically.

Each disk is drawn in a block of pixels around its image, anti-aliased by the exact distance from
each pixel's ceiling point (``swarm.sim.pixel_geometry``) to the disk's centre, in pixel
footprints: lens distortion and the camera's mount apply. With a real projector's optics
(``swarm.sim.projector_optics``) each disk is where that projector puts it, the affine image of a
circle there (keystone), its edge blurred by the defocus and its light dimmed by the vignetting.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.special import erfc  # type: ignore[import-untyped]

from swarm.core.beacon import BeaconGeometry
from swarm.core.geometry import FloatArray, Pose2
from swarm.sim.pixel_geometry import PixelGeometry
from swarm.sim.projector_optics import ProjectorOptics

F32Image = npt.NDArray[np.float32]


class BeaconDisks:
    """The disks of a beacon of ``geometry`` at ``beacon_in_world``, as ``pixels`` see them."""

    def __init__(self, geometry: BeaconGeometry, beacon_in_world: Pose2, pixels: PixelGeometry,
                 optics: ProjectorOptics | None = None) -> None:
        self.r = geometry.r
        self.disks_in_world = beacon_in_world.apply(geometry.points_in_beacon())  # (3, 2) centres in G
        self.pixels = pixels
        self.optics = None if optics is None or optics.ideal else optics
        self.shape_inv = np.repeat(np.eye(2)[None], 3, axis=0)  # ceiling offset -> the nominal disk's metres
        self.bright = np.ones(3)
        blur = 0.0
        if self.optics is not None:
            centres, jac, self.bright = self.optics.place(self.disks_in_world, (beacon_in_world.x, beacon_in_world.y),
                                                          pixels.H)
            self.disks_in_world, self.shape_inv = centres, np.asarray(np.linalg.inv(jac), dtype=np.float64)
            blur = self.optics.defocus_m
        self.blur = blur
        # a disk's block, half its side in pixels: the disk stretched by the keystone, and its blurred edge
        stretch = np.linalg.norm(np.linalg.inv(self.shape_inv), ord=2, axis=(1, 2))
        grow = 1.0 if self.optics is None else float(stretch.max())
        self.half = int(np.ceil((1.5 * self.r * grow + 3 * blur) / pixels.footprint)) + 3

    def draw(self, img: F32Image, level: float, robot_in_world: Pose2, n2w: FloatArray, floor: float = 0.0) -> None:
        """Draw the disks at grey ``level`` into the frame ``img`` (float32, in place), seen from
        ``robot_in_world`` (``n2w``: that pose's ``normalized_to_world``); with a projector's
        vignetting a disk's level is dimmed towards ``floor`` (the ceiling's own level)."""
        pixels = self.pixels
        centres_px = pixels.camera.ceiling_to_pixels(robot_in_world.inverse().apply(self.disks_in_world), pixels.H)
        for k, ((cu, cv), centre) in enumerate(zip(centres_px, self.disks_in_world)):
            box = pixels.block_at((cu, cv), self.half)
            if box is None:
                continue
            wx, wy = pixels.ceiling_of_block(n2w, box)
            if self.optics is None:
                dist = np.hypot(wx - centre[0], wy - centre[1])
                cover = np.clip(0.5 + (self.r - dist) / pixels.footprint, 0.0, 1.0).astype(np.float32)
                level_k = level
            else:  # the affine image of a circle, its edge blurred by the defocus, dimmed by the vignetting
                a = self.shape_inv[k]
                dx, dy = wx - centre[0], wy - centre[1]
                dist = np.hypot(a[0, 0] * dx + a[0, 1] * dy, a[1, 0] * dx + a[1, 1] * dy)
                edge = math.sqrt(self.blur ** 2 + pixels.footprint ** 2 / 12.0)
                cover = (0.5 * erfc((dist - self.r) / (math.sqrt(2.0) * edge))).astype(np.float32)
                level_k = floor + float(self.bright[k]) * (level - floor)
            u0, v0, u1, v1 = box
            block = img[v0:v1, u0:u1]
            block += cover * (level_k - block)
