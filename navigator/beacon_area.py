"""The beacon's effective area as geometry to draw: a polygon in G, as WKT. Pure.

``swarm.core.coverage`` decides, on a grid in B, where a robot sees the whole beacon through a full
turn; the outline of that region, carried into G by the epoch's pose of B, is what the observer's
page draws (``navigator/{id}/viz/beacon_area``, frame world) so a user sees where the swarm is served.
"""

from __future__ import annotations

import cv2
import numpy as np

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.coverage import compute_coverage
from swarm.core.geometry import FloatArray, Pose2

STEP = 0.05  # m: the grid of the outline (about 70 ms for the paper's beacon)


def area_outline_in_beacon(camera: UpwardCamera, geometry: BeaconGeometry, ceiling: float,
                           step: float = STEP) -> FloatArray:
    """The outline (N, 2) in B of the largest covered region; empty (0, 2) when nothing is covered."""
    cov = compute_coverage(camera, geometry, ceiling, step=step)
    mask = cov.covered.astype(np.uint8)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return np.zeros((0, 2))
    outline = np.asarray(max(contours, key=cv2.contourArea)[:, 0, :], dtype=np.intp)  # (col, row) cells
    return np.column_stack((cov.xs[outline[:, 0]], cov.ys[outline[:, 1]]))


def polygon_wkt(points_in_global: FloatArray) -> str:
    """A closed WKT polygon of (N >= 3, 2) points; "POLYGON EMPTY" with fewer."""
    if len(points_in_global) < 3:
        return "POLYGON EMPTY"
    ring = [*points_in_global, points_in_global[0]]
    return "POLYGON ((" + ", ".join(f"{x:.3f} {y:.3f}" for x, y in ring) + "))"


def area_in_global(outline_in_beacon: FloatArray, beacon_in_global: Pose2) -> FloatArray:
    return beacon_in_global.apply(outline_in_beacon) if len(outline_in_beacon) else outline_in_beacon
