"""The beacon's three disks in a robot's upward frame, drawn analytically.

Each disk is drawn in a block of pixels around its image, anti-aliased by the exact distance from
each pixel's ceiling point (``swarm.sim.pixel_geometry``) to the disk's centre, in pixel
footprints: lens distortion and the camera's mount apply.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from swarm.core.beacon import BeaconGeometry
from swarm.core.geometry import FloatArray, Pose2
from swarm.sim.pixel_geometry import PixelGeometry

F32Image = npt.NDArray[np.float32]


class BeaconDisks:
    """The disks of a beacon of ``geometry`` at ``beacon_in_world``, as ``pixels`` see them."""

    def __init__(self, geometry: BeaconGeometry, beacon_in_world: Pose2, pixels: PixelGeometry) -> None:
        self.r = geometry.r
        self.disks_in_world = beacon_in_world.apply(geometry.points_in_beacon())  # (3, 2) centres in G
        self.pixels = pixels
        self.half = int(np.ceil(1.5 * self.r / pixels.footprint)) + 3  # a disk's block: half its side, pixels

    def draw(self, img: F32Image, level: float, robot_in_world: Pose2, n2w: FloatArray) -> None:
        """Draw the disks at grey ``level`` into the frame ``img`` (float32, in place), seen from
        ``robot_in_world`` (``n2w``: that pose's ``normalized_to_world``)."""
        pixels = self.pixels
        centres_px = pixels.camera.ceiling_to_pixels(robot_in_world.inverse().apply(self.disks_in_world), pixels.H)
        for (cu, cv), centre in zip(centres_px, self.disks_in_world):
            box = pixels.block_at((cu, cv), self.half)
            if box is None:
                continue
            wx, wy = pixels.ceiling_of_block(n2w, box)
            dist = np.hypot(wx - centre[0], wy - centre[1])
            cover = np.clip(0.5 + (self.r - dist) / pixels.footprint, 0.0, 1.0).astype(np.float32)
            u0, v0, u1, v1 = box
            block = img[v0:v1, u0:u1]
            block += cover * (level - block)
