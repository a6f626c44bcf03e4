"""Where a navigator's projector really puts its beacon: the keystone of a tilted projector. Pure.

The projector's lens sits ``lens_height`` above the floor, below B's origin, and is designed to put
the disks at their nominal places on the ceiling. A mount tilted by ``tilt_x`` / ``tilt_y`` (rad,
about G's x and y axes) turns every ray, and the disks land elsewhere: by about (H - h) tan(tilt),
45 mm per degree under a 2.7 m ceiling. A navigator whose mount was measured (calibrated:
``projector.tilt_x`` / ``tilt_y``) announces the beacon where it lands: the rigid fit of the nominal
triangle onto the landed disks (``beacon_as_projected``); the triangle itself is stretched by under a
millimetre at a degree of tilt (0.9 mm at 1 deg for the default beacon), which the robots' locators
absorb in their fit of the nominal shape.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from swarm.core.beacon import BeaconGeometry
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2, fit_rigid_2d

FloatArray = npt.NDArray[np.float64]


def tilt_rotation(tilt_x: float, tilt_y: float) -> FloatArray:
    """The projector's rotation: about G's x axis by ``tilt_x``, then about its y axis by ``tilt_y``."""
    cx, sx = math.cos(tilt_x), math.sin(tilt_x)
    cy, sy = math.cos(tilt_y), math.sin(tilt_y)
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    return np.asarray(ry @ rx)


def landed(nominal_xy: npt.ArrayLike, lens_xy: npt.ArrayLike, ceiling: float, *, lens_height: float,
           tilt_x: float, tilt_y: float) -> FloatArray:
    """Where rays designed for the ceiling points ``nominal_xy`` (N, 2, in G) land from a lens at
    ``lens_xy`` (G), ``lens_height`` above the floor, under a ceiling ``ceiling`` m high."""
    depth = ceiling - lens_height
    if not depth > 0:
        raise ConfigError(f"the ceiling ({ceiling} m) must be above the projector's lens ({lens_height} m)")
    nominal = np.asarray(nominal_xy, dtype=np.float64).reshape(-1, 2)
    lens = np.asarray(lens_xy, dtype=np.float64).reshape(2)
    rays = np.column_stack([nominal - lens, np.full(len(nominal), depth)]) @ tilt_rotation(tilt_x, tilt_y).T
    return np.asarray(lens + depth * rays[:, :2] / rays[:, 2:3])


def beacon_as_projected(geometry: BeaconGeometry, beacon_in_global: Pose2, ceiling: float, *, lens_height: float,
                        tilt_x: float, tilt_y: float) -> Pose2:
    """B in G as the robots see it: the nominal triangle fitted onto the disks where they land."""
    if tilt_x == 0.0 and tilt_y == 0.0:
        return beacon_in_global
    in_beacon = geometry.points_in_beacon()
    where = landed(beacon_in_global.apply(in_beacon), (beacon_in_global.x, beacon_in_global.y), ceiling,
                   lens_height=lens_height, tilt_x=tilt_x, tilt_y=tilt_y)
    pose, _ = fit_rigid_2d(in_beacon, where)
    return pose
