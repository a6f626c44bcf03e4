"""navigator.beacon_area: the effective area's outline, carried into G, as WKT the overlay draws."""

from __future__ import annotations

import math

import numpy as np
import shapely

from navigator.beacon_area import area_in_global, area_outline_in_beacon, polygon_wkt
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.coverage import compute_coverage
from swarm.core.geometry import Pose2


def test_the_outline_encloses_the_covered_area_and_moves_with_b() -> None:
    camera = UpwardCamera(CameraInfo.reference())
    outline = area_outline_in_beacon(camera, BeaconGeometry(), 2.7)
    polygon = shapely.from_wkt(polygon_wkt(outline))
    covered = compute_coverage(camera, BeaconGeometry(), 2.7, step=0.05).area_m2
    assert polygon.is_valid and abs(polygon.area - covered) < 0.1 * covered
    b = Pose2(2.0, 1.0, 0.7)
    moved = shapely.from_wkt(polygon_wkt(area_in_global(outline, b)))
    assert math.isclose(moved.area, polygon.area, rel_tol=1e-3)  # WKT keeps millimetres
    cx, cy = moved.centroid.x, moved.centroid.y
    expected = b.apply(np.array([[polygon.centroid.x, polygon.centroid.y]]))[0]
    assert math.hypot(cx - expected[0], cy - expected[1]) < 1e-3


def test_fewer_than_three_points_are_an_empty_polygon() -> None:
    assert polygon_wkt(np.zeros((0, 2))) == "POLYGON EMPTY"
    assert polygon_wkt(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])) == "POLYGON ((0.000 0.000, 1.000 0.000, " \
                                                                          "0.000 1.000, 0.000 0.000))"
