"""Which ceiling point each pixel of an upward camera sees: the pixel geometry the renderer draws with.

The ceiling is a plane, so for a pinhole camera the map from a pixel's undistorted normalized
coordinates n = (x, y, 1) to the ceiling point it sees is a homography:

    p_R = [dz * r1 + c_x * r3 ; dz * r2 + c_y * r3 ; r3] n      (homogeneous, in R)

with r_i the rows of R_RC, dz = H - h_cam and (c_x, c_y) the camera's offset in R. Composed with
the robot's pose in G, it is one 3x3 matrix per frame (``normalized_to_world``). A camera with
lens distortion has its undistortion precomputed once per pixel (``grid``). Pixel blocks are
boxes (u0, v0, u1, v1), clipped to the image: columns u0..u1 - 1, rows v0..v1 - 1.
"""

from __future__ import annotations

import numpy as np

from swarm.core.camera import UpwardCamera
from swarm.core.geometry import FloatArray, Pose2

Box = tuple[int, int, int, int]  # u0, v0, u1, v1: a block of pixels, end exclusive


class PixelGeometry:
    """The ceiling points seen by the pixels of ``camera`` under a ceiling at ``ceiling_height`` (m)."""

    def __init__(self, camera: UpwardCamera, ceiling_height: float) -> None:
        self.camera = camera
        self.H = ceiling_height
        self.width, self.height = camera.info.width, camera.info.height
        r = camera.R_robot_camera
        dz = ceiling_height - camera.h_cam
        cx, cy = camera.camera_in_robot[0], camera.camera_in_robot[1]
        self.normalized_to_robot = np.vstack((dz * r[0] + cx * r[2], dz * r[1] + cy * r[2], r[2]))
        self.K_inv = np.linalg.inv(camera.K)
        self.footprint = dz / float(np.sqrt(camera.K[0, 0] * camera.K[1, 1]))  # ceiling m per pixel, on axis
        self.grid: tuple[FloatArray, FloatArray] | None = None  # undistorted (x, y), each (height, width)
        if camera.info.has_distortion:
            us, vs = np.meshgrid(np.arange(self.width, dtype=np.float64), np.arange(self.height, dtype=np.float64))
            n = camera.normalized(np.column_stack((us.ravel(), vs.ravel())))
            self.grid = (n[:, 0].reshape(self.height, self.width), n[:, 1].reshape(self.height, self.width))

    def normalized_to_world(self, robot_in_world: Pose2) -> FloatArray:
        """The homography (3, 3) from normalized coordinates to ceiling points in G, at one pose."""
        out: FloatArray = robot_in_world.as_matrix() @ self.normalized_to_robot
        return out

    def normalized(self, box: Box) -> tuple[FloatArray, FloatArray]:
        """Undistorted normalized coordinates (x, y) of the pixel block ``box``."""
        u0, v0, u1, v1 = box
        if self.grid is not None:
            return self.grid[0][v0:v1, u0:u1], self.grid[1][v0:v1, u0:u1]
        us, vs = np.meshgrid(np.arange(u0, u1, dtype=np.float64), np.arange(v0, v1, dtype=np.float64))
        k = self.K_inv
        return k[0, 0] * us + k[0, 1] * vs + k[0, 2], k[1, 1] * vs + k[1, 2]

    def ceiling_of_block(self, n2w: FloatArray, box: Box) -> tuple[FloatArray, FloatArray]:
        """Ceiling points (x, y in G, each (v1 - v0, u1 - u0)) seen by the pixels of ``box``, with
        ``n2w`` the frame's ``normalized_to_world``."""
        x, y = self.normalized(box)
        den = n2w[2, 0] * x + n2w[2, 1] * y + n2w[2, 2]
        wx = (n2w[0, 0] * x + n2w[0, 1] * y + n2w[0, 2]) / den
        wy = (n2w[1, 0] * x + n2w[1, 1] * y + n2w[1, 2]) / den
        return wx, wy

    def block_around(self, points_in_world: FloatArray, robot_in_world: Pose2, pad: int) -> Box | None:
        """The clipped pixel box around the images of ceiling points (n, 2) in G, ``pad`` pixels
        wider on every side, or None if off-frame."""
        px = self.camera.ceiling_to_pixels(robot_in_world.inverse().apply(points_in_world), self.H)
        px = px[np.all(np.isfinite(px), axis=1)]
        if len(px) == 0:
            return None
        u0, v0 = max(int(px[:, 0].min()) - pad, 0), max(int(px[:, 1].min()) - pad, 0)
        u1, v1 = min(int(px[:, 0].max()) + pad + 1, self.width), min(int(px[:, 1].max()) + pad + 1, self.height)
        if u0 >= u1 or v0 >= v1:
            return None
        return u0, v0, u1, v1

    def block_at(self, centre_px: tuple[float, float], half: int) -> Box | None:
        """The clipped pixel box of ``half`` pixels on every side of ``centre_px``, or None if off-frame."""
        cu, cv = centre_px
        if not (np.isfinite(cu) and np.isfinite(cv)):
            return None
        u0, u1 = max(int(cu) - half, 0), min(int(cu) + half + 1, self.width)
        v0, v1 = max(int(cv) - half, 0), min(int(cv) + half + 1, self.height)
        if u0 >= u1 or v0 >= v1:
            return None
        return u0, v0, u1, v1
