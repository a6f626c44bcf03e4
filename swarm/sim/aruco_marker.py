"""A printed ArUco marker on the ceiling (the baseline the beacon is compared with), and its drawing.

The marker is sampled through each pixel's ceiling point (``swarm.sim.pixel_geometry``), so lens
distortion and the camera's mount apply, and box-filtered over the pixel's footprint on the sheet.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
import numpy.typing as npt

from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2
from swarm.sim.pixel_geometry import PixelGeometry

F32Image = npt.NDArray[np.float32]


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


class MarkerSheet:
    """A marker's sheet ready to draw: its module greys and coverage, padded with a ring of "not
    paper" cells (grey 0, coverage 0) so that samples beyond the sheet fade out."""

    def __init__(self, marker: ArucoMarker) -> None:
        self.marker = marker
        sheet = marker.grid()
        self.values: F32Image = np.pad(sheet, 1)
        self.mask: F32Image = np.pad(np.ones_like(sheet), 1)

    def draw(self, img: F32Image, pixels: PixelGeometry, robot_in_world: Pose2, n2w: FloatArray) -> None:
        """Paint the sheet into the frame ``img`` (float32, in place), seen from ``robot_in_world``
        (``n2w``: that pose's ``normalized_to_world``)."""
        marker = self.marker
        module = marker.module_m
        half_sheet = (marker.modules / 2.0 + marker.quiet_modules) * module
        s = np.linspace(-half_sheet, half_sheet, 9)
        edge = np.concatenate([np.column_stack((s, np.full(9, e))) for e in (-half_sheet, half_sheet)]
                              + [np.column_stack((np.full(9, e), s)) for e in (-half_sheet, half_sheet)])
        box = pixels.block_around(marker.marker_in_world.apply(edge), robot_in_world, pad=3)
        if box is None:
            return
        wx, wy = pixels.ceiling_of_block(n2w, box)
        pose = marker.marker_in_world
        c, s_ = math.cos(pose.theta), math.sin(pose.theta)
        dx, dy = wx - pose.x, wy - pose.y
        x_m, y_m = c * dx + s_ * dy, -s_ * dx + c * dy
        # cell coordinates in the padded sheet: columns along the marker's y, rows against its x
        gx = y_m / module + half_sheet / module + 1.0
        gy = -x_m / module + half_sheet / module + 1.0
        w = min(pixels.footprint / module, 1.0)  # the pixel's footprint, in modules
        painted = box_sample(self.values, gx, gy, w)
        cover = box_sample(self.mask, gx, gy, w)
        u0, v0, u1, v1 = box
        block = img[v0:v1, u0:u1]
        block *= 1.0 - cover
        block += painted


def box_sample(cells: F32Image, gx: FloatArray, gy: FloatArray, w: float) -> F32Image:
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
