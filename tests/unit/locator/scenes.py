"""The beacon locator's test scenes: the reference camera under the default beacon at H, robot
poses, where the disks land in the image, and a stand-in blob."""

from __future__ import annotations

import math

import numpy as np

from robot.blobs import Blob
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.geometry import FloatArray, Pose2, angle_diff

H = 2.70
WIDTH, HEIGHT = 640, 480
LABELS = ("N", "J", "Q")
BEACON_IN_WORLD = Pose2(1.5, 1.5, 0.5236)


def random_pose(rng: np.random.Generator, max_radius: float) -> Pose2:
    radius = max_radius * math.sqrt(rng.uniform())
    bearing = rng.uniform(-math.pi, math.pi)
    return Pose2(radius * math.cos(bearing), radius * math.sin(bearing), rng.uniform(-math.pi, math.pi))


def assert_pose_close(got: Pose2, truth: Pose2, tol_m: float, tol_rad: float) -> None:
    err_m = math.hypot(got.x - truth.x, got.y - truth.y)
    err_rad = abs(angle_diff(got.theta, truth.theta))
    assert err_m < tol_m and err_rad < tol_rad, (
        f"pose {got} vs truth {truth}: {1000 * err_m:.3f} mm, {math.degrees(err_rad):.4f} deg"
    )


def ceiling_in_robot(points_in_beacon: FloatArray, robot_in_beacon: Pose2) -> FloatArray:
    return robot_in_beacon.inverse().apply(points_in_beacon)


def disk_pixels(camera: UpwardCamera, geometry: BeaconGeometry, robot_in_beacon: Pose2) -> FloatArray:
    """Pixel centres of N, J, Q, shape (3, 2)."""
    return camera.ceiling_to_pixels(ceiling_in_robot(geometry.points_in_beacon(), robot_in_beacon), H)


def radius_px(camera: UpwardCamera, geometry: BeaconGeometry) -> float:
    return geometry.r * camera.K[0, 0] / (H - camera.h_cam)


def whole_in_view(px: FloatArray, margin: float) -> bool:
    return bool(np.all((px[:, 0] >= margin) & (px[:, 0] <= WIDTH - 1 - margin)
                       & (px[:, 1] >= margin) & (px[:, 1] <= HEIGHT - 1 - margin)))


def fake_blob(u: float, v: float) -> Blob:
    return Blob(u=u, v=v, area=177, radius=7.5, peak=235.0, touches_border=False, fill=0.78, aspect=1.0)
