"""A robot's pose in the beacon frame B, converted to the global frame G (conventions.md):
T_GR = T_GB * T_BR, its covariance turned with B."""

from __future__ import annotations

import math

import numpy as np

from swarm.core.geometry import Pose2
from swarm.core.messages import PoseBeacon, PoseGlobal


def rotate_covariance(cov_in_beacon: list[float], phi: float) -> list[float]:
    """A pose covariance (3x3 row-major) of (x, y, theta) in B, expressed in G (B turned by phi in G)."""
    c, s = math.cos(phi), math.sin(phi)
    rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
    out = rot @ np.array(cov_in_beacon).reshape(3, 3) @ rot.T
    return [float(v) for v in out.ravel()]


def global_pose(msg: PoseBeacon, beacon_in_global: Pose2, navigator: str) -> PoseGlobal:
    """``msg`` in G, with B at ``beacon_in_global`` (its epoch's, where the beacon landed), served by
    ``navigator``; ValueError when the poses do not compose (within the schema's bounds but not finite)."""
    robot_in_global = beacon_in_global.compose(Pose2(msg.x, msg.y, msg.theta))
    return PoseGlobal(
        t=msg.t, x=robot_in_global.x, y=robot_in_global.y, theta=robot_in_global.theta,
        beacon=msg.beacon, navigator=navigator, seq=msg.seq,
        cov=None if msg.cov is None else rotate_covariance(msg.cov, beacon_in_global.theta),
        fix=msg.fix, age=msg.age, epoch=msg.epoch,
    )
