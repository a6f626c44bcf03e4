"""Bright shapes on the ceiling that are not the beacon (lamps, stray spots, neon tubes), and their drawing.

A shape is drawn from each pixel's ceiling point (``swarm.sim.pixel_geometry``): its exact signed
distance to the shape's edge, in pixel footprints, gives the pixel's coverage, so edges are
anti-aliased and lens distortion and the camera's mount apply.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2
from swarm.sim.pixel_geometry import PixelGeometry

F32Image = npt.NDArray[np.float32]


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


def draw_clutter(
    img: F32Image, item: Clutter, level: float, pixels: PixelGeometry, robot_in_world: Pose2, n2w: FloatArray
) -> None:
    """Draw ``item`` at grey ``level`` into the frame ``img`` (float32, in place), seen from
    ``robot_in_world`` (``n2w``: that pose's ``normalized_to_world``)."""
    box = pixels.block_around(item.outline(), robot_in_world, pad=3)
    if box is None:
        return
    wx, wy = pixels.ceiling_of_block(n2w, box)
    if item.shape == "disk":
        signed = np.hypot(wx - item.x, wy - item.y) - item.radius
    else:  # exact signed distance to the rectangle, in its own frame
        c, s = math.cos(item.theta), math.sin(item.theta)
        dx, dy = wx - item.x, wy - item.y
        ex = np.abs(c * dx + s * dy) - item.length / 2.0
        ey = np.abs(-s * dx + c * dy) - item.width / 2.0
        signed = np.hypot(np.maximum(ex, 0.0), np.maximum(ey, 0.0)) + np.minimum(np.maximum(ex, ey), 0.0)
    cover = np.clip(0.5 - signed / pixels.footprint, 0.0, 1.0).astype(np.float32)
    u0, v0, u1, v1 = box
    block = img[v0:v1, u0:u1]
    block += cover * (np.float32(level) - block)
