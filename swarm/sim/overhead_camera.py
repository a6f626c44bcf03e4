"""The observer's fixed overhead camera, simulated: its geometry and its lens (pure).

World points are metres in G; the robots' LEDs sit on a plane ``led_height`` above the floor.
``OverheadCamera.H_image_to_world`` is the homography of conventions.md for that plane, on
UNDISTORTED pixels: an image pixel is first undistorted (``undistort``: cv2.undistortPoints with
P = K, swarm.core.camera.undistort_pixels), then mapped by H. Without distortion (``D`` all zero, the
default) undistorted pixels are the image's. A camera from ``default_overhead_camera`` also knows
its intrinsics ``K`` and full projection ``P`` (world (x, y, z, 1) to undistorted pixels), so the
floor is drawn on the floor plane and the tilt shows as perspective; ``camera_info()`` is its
camera_info file (what ``swarm calibrate camera`` writes for it).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING

import numpy as np
import numpy.typing as npt

from swarm.core.camera import CameraInfo, distort_pixels, undistort_pixels
from swarm.core.errors import ConfigError
from swarm.sim.realism import NO_DISTORTION

if TYPE_CHECKING:
    from swarm.sim.config import SimConfig

FloatArray = npt.NDArray[np.float64]
Arena = tuple[float, float, float, float]


@dataclass(frozen=True, eq=False)
class OverheadCamera:
    """The observer camera: image size, H_image_to_world (undistorted pixels to the LED plane),
    optionally its projection, intrinsics and lens distortion.

    ``P`` (3, 4) maps homogeneous world points (x, y, z, 1) to undistorted pixels; when given, the
    floor (z = 0) is drawn through it, else through the LED plane's homography. ``D`` is plumb_bob
    (k1, k2, p1, p2, k3) with intrinsics ``K`` (needed when D is not zero).
    """

    width: int
    height: int
    H_image_to_world: FloatArray
    P: FloatArray | None = None
    led_height: float = 0.08
    K: FloatArray | None = None
    D: tuple[float, ...] = NO_DISTORTION

    def __post_init__(self) -> None:
        if self.width < 16 or self.height < 16:
            raise ConfigError(f"overhead camera: image must be at least 16x16, got {self.width}x{self.height}")
        H = np.asarray(self.H_image_to_world, dtype=np.float64)
        if H.shape != (3, 3) or not np.all(np.isfinite(H)) or abs(np.linalg.det(H)) < 1e-15:
            raise ConfigError("overhead camera: H_image_to_world must be an invertible 3x3 matrix")
        object.__setattr__(self, "H_image_to_world", H / H[2, 2])
        D = tuple(float(c) for c in self.D)
        if len(D) not in (4, 5) or not all(math.isfinite(c) for c in D):
            raise ConfigError(f"overhead camera: distortion must be 4 or 5 plumb_bob numbers, got {list(self.D)}")
        object.__setattr__(self, "D", (*D, 0.0) if len(D) == 4 else D)
        if self.has_distortion and self.K is None:
            raise ConfigError("overhead camera: a distorted camera needs its intrinsics K")

    @property
    def has_distortion(self) -> bool:
        return any(c != 0.0 for c in self.D)

    def camera_info(self, name: str = "overhead") -> CameraInfo:
        """The camera_info of this camera (K, D), as ``swarm calibrate camera`` would write it."""
        if self.K is None:
            raise ConfigError("overhead camera: no intrinsics K to write a camera file of")
        return CameraInfo(width=self.width, height=self.height, name=name,
                          camera_matrix=tuple(float(v) for v in np.asarray(self.K).ravel()), distortion=self.D)

    @cached_property
    def _lens(self) -> CameraInfo:
        return self.camera_info()

    def undistort(self, points: npt.ArrayLike) -> FloatArray:
        """Undistorted pixels (N, 2) of image pixels (N, 2)."""
        if not self.has_distortion:
            return np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return undistort_pixels(self._lens, points)

    def distort(self, points: npt.ArrayLike) -> FloatArray:
        """Image pixels (N, 2) of undistorted pixels (N, 2)."""
        if not self.has_distortion:
            return np.asarray(points, dtype=np.float64).reshape(-1, 2)
        return distort_pixels(self._lens, points)

    @property
    def H_world_to_image(self) -> FloatArray:
        """World (x, y) on the LED plane to UNDISTORTED pixels."""
        H = np.linalg.inv(self.H_image_to_world)
        return np.asarray(H / H[2, 2])

    def plane_to_image(self, z: float) -> FloatArray:
        """Homography from world (x, y) on the plane at height ``z`` to undistorted pixels."""
        if self.P is None:
            return self.H_world_to_image
        P = self.P
        H = np.column_stack([P[:, 0], P[:, 1], P[:, 2] * z + P[:, 3]])
        return np.asarray(H / H[2, 2])

    def world_to_image(self, points: npt.ArrayLike, z: float | None = None) -> FloatArray:
        """Image pixels (N, 2) of world points (N, 2) on the LED plane (or on the plane at height
        ``z``), through the lens' distortion: where they show in a frame."""
        H = self.H_world_to_image if z is None else self.plane_to_image(z)
        return self.distort(_apply(H, points))

    def image_to_world(self, points: npt.ArrayLike) -> FloatArray:
        """World points (N, 2) on the LED plane of image pixels (N, 2) (undistorted, then H)."""
        return _apply(self.H_image_to_world, self.undistort(points))

    def pixels_per_metre(self, point: tuple[float, float]) -> float:
        """Image scale at a world point of the LED plane (geometric mean of the two axes)."""
        x, y = point
        d = 0.01
        p = self.world_to_image(np.array([[x, y], [x + d, y], [x, y + d]]))
        ax, ay = p[1] - p[0], p[2] - p[0]
        return math.sqrt(abs(float(ax[0] * ay[1] - ax[1] * ay[0]))) / d


def _apply(H: FloatArray, points: npt.ArrayLike) -> FloatArray:
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    hom = p @ H[:, :2].T + H[:, 2]
    return np.asarray(hom[:, :2] / hom[:, 2:3])


def default_overhead_camera(arena: Arena = (0.0, 0.0, 3.0, 3.0), width: int = 640, height: int = 480,
                            tilt_deg: float = 25.0, led_height: float = 0.08,
                            distance: float = 3.5, margin: float = 0.35,
                            distortion: tuple[float, ...] = NO_DISTORTION) -> OverheadCamera:
    """A plausible fixed camera: above the arena's near (low y) side, its optical axis tilted
    ``tilt_deg`` from the vertical towards +y, aimed at the arena's centre, ``distance`` metres
    from it, with a focal length that fits the arena and ``margin`` metres around it in the image.
    World +x runs to the right of the image, +y upwards (away from the camera). ``distortion``:
    its lens' plumb_bob coefficients (a barrel lens, k1 < 0, only shrinks the view towards the
    corners, so the arena stays in the image)."""
    x0, y0, x1, y1 = arena
    if not (x1 > x0 and y1 > y0):
        raise ConfigError(f"arena must be (x0, y0, x1, y1) with x1 > x0 and y1 > y0, got {arena}")
    if not 0.0 <= tilt_deg < 80.0:
        raise ConfigError(f"tilt_deg must be in [0, 80), got {tilt_deg}")
    tau = math.radians(tilt_deg)
    s, c = math.sin(tau), math.cos(tau)
    axis = np.array([0.0, s, -c])  # optical axis, down and towards +y
    R = np.array([[1.0, 0.0, 0.0], [0.0, -c, -s], axis])  # rows: camera axes in world (x right, y down)
    target = np.array([(x0 + x1) / 2, (y0 + y1) / 2, led_height])
    centre = target - distance * axis
    Rt = np.column_stack([R, -R @ centre])
    corners = np.array([[x, y, z, 1.0] for x in (x0 - margin, x1 + margin) for y in (y0 - margin, y1 + margin)
                        for z in (0.0, led_height)])
    cam = corners @ Rt.T
    n = cam[:, :2] / cam[:, 2:3]
    lo, hi = n.min(axis=0), n.max(axis=0)
    f = min(width / (hi[0] - lo[0]), height / (hi[1] - lo[1]))
    mid = (lo + hi) / 2
    K = np.array([[f, 0.0, width / 2 - f * mid[0]], [0.0, f, height / 2 - f * mid[1]], [0.0, 0.0, 1.0]])
    P = K @ Rt
    H_wi = np.column_stack([P[:, 0], P[:, 1], P[:, 2] * led_height + P[:, 3]])
    H_iw = np.linalg.inv(H_wi)
    return OverheadCamera(width=width, height=height, H_image_to_world=H_iw / H_iw[2, 2], P=P, led_height=led_height,
                          K=K, D=tuple(distortion))


def sim_overhead_camera(config: SimConfig) -> OverheadCamera:
    """The overhead camera ``swarm sim`` renders with ``config`` (its lens: ``overhead.distortion``).
    Its H_image_to_world (on undistorted pixels) and ``camera_info()`` are what the observer needs."""
    o = config.overhead
    return default_overhead_camera(config.arena, o.width, o.height, tilt_deg=o.tilt_deg, distortion=o.distortion)
