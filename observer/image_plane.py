"""The observer camera's pixels and the LED plane in G: the lens (optional), then H_image_to_world.

    plane = ImagePlane(H_image_to_world=H, lens=load_camera_info("overhead.yaml"))
    xy = plane.to_world(uv)      # image pixels (N, 2) -> metres on the LED plane (N, 2)
    uv = plane.to_image(xy)      # and back

``H_image_to_world`` maps *undistorted* pixels (conventions.md): the pinhole pixels the same rays
would hit without the lens' distortion. With no lens (or a lens without distortion) pixels are
used as they are. Pure.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from observer.homography import apply_homography, check_homography
from swarm.core.camera import CameraInfo, distort_pixels, undistort_pixels

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class ImagePlane:
    """Image pixels <-> world points on the LED plane, through the lens and H_image_to_world."""

    H_image_to_world: FloatArray
    lens: CameraInfo | None = None

    def __post_init__(self) -> None:
        H = check_homography(self.H_image_to_world, "H_image_to_world")
        object.__setattr__(self, "H_image_to_world", H)
        object.__setattr__(self, "_H_inv", np.linalg.inv(H))

    @property
    def distorted(self) -> bool:
        return self.lens is not None and self.lens.has_distortion

    def undistort(self, uv: npt.ArrayLike) -> FloatArray:
        p = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        return undistort_pixels(self.lens, p) if self.lens is not None and self.distorted else p

    def distort(self, uv: npt.ArrayLike) -> FloatArray:
        p = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        return distort_pixels(self.lens, p) if self.lens is not None and self.distorted else p

    def to_world(self, uv: npt.ArrayLike) -> FloatArray:
        """World points (N, 2), metres on the LED plane, of image pixels (N, 2)."""
        return apply_homography(self.H_image_to_world, self.undistort(uv))

    def to_image(self, xy: npt.ArrayLike) -> FloatArray:
        """Image pixels (N, 2) of world points (N, 2) on the LED plane."""
        H_inv: FloatArray = object.__getattribute__(self, "_H_inv")
        return self.distort(apply_homography(H_inv, xy))

    def to_world_with_velocity(self, uv: npt.ArrayLike, duv: npt.ArrayLike, dt: float = 0.05
                               ) -> tuple[FloatArray, FloatArray]:
        """World points (N, 2) of pixels ``uv`` and world velocities (N, 2, m/s) of their image
        velocities ``duv`` (pixels per second): through the mapping's local derivative (a step of
        ``dt`` seconds), all in one pass through the lens."""
        p = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
        v = np.asarray(duv, dtype=np.float64).reshape(-1, 2)
        both = self.to_world(np.vstack([p, p + v * dt]))
        n = len(p)
        return both[:n], (both[n:] - both[:n]) / dt

    def with_homography(self, H_image_to_world: npt.ArrayLike) -> ImagePlane:
        """The same lens with a new H (a recalibration)."""
        return replace(self, H_image_to_world=np.asarray(H_image_to_world, dtype=np.float64))
