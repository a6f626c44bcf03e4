"""The alternative a user would pick instead of the beacon: one printed ArUco marker on the ceiling.

``ArucoLocator.locate(image)`` returns the robot's pose in the marker frame as a ``BeaconFix``
(or ``NoBeacon`` with the reason), like ``robot.locators``' methods, so bench/locate.py can put
it in the same table. The marker frame is defined like the beacon frame B: origin at the marker's
centre, x along the marker's "up" (from its bottom edge to its top edge as printed), y towards its
right edge as printed, z up (the marker hangs face down; see ``swarm.sim.aruco_marker.ArucoMarker``).

Detection: ``cv2.aruco.ArucoDetector`` (DICT_4X4_50, default parameters plus
``CORNER_REFINE_SUBPIX``) gives the black square's four corners. Pose, two solvers:

- ``"fit"`` (the default): back-project the corners onto the ceiling with the camera model
  (``UpwardCamera.pixels_to_ceiling``: distortion and mount corrected, at the known H), then a
  least-squares rigid fit to the corners' known positions (``swarm.core.geometry.fit_rigid_2d``);
- ``"pnp"``: ``cv2.solvePnP(SOLVEPNP_IPPE_SQUARE)`` with K and the distortion, the marker's 6-DoF
  pose taken into R through the mount, then projected to the floor plane. It does not use the
  known ceiling height, so its depth error becomes a position error proportional to the
  robot's offset from the marker.

On bench/locate.py's frames "fit" is the more accurate (see bench/README.md), so it is the default.
``refine_window`` overrides OpenCV's sub-pixel window (half-size 5 px), too small for a blur of a
few pixels at full resolution; the bench's "aruco" keeps OpenCV's default, as a user would.
"""

from __future__ import annotations

import math
from typing import Literal

import cv2
import numpy as np
import numpy.typing as npt

from robot.beacon_locator import BeaconFix, NoBeacon
from robot.blobs import to_grey
from swarm.core.camera import UpwardCamera
from swarm.core.geometry import FloatArray, Pose2, fit_rigid_2d

Solver = Literal["fit", "pnp"]
SOLVERS: tuple[Solver, ...] = ("fit", "pnp")
CORNER_NAMES = ("TL", "TR", "BR", "BL")  # ArUco's corner order, as printed


def corners_in_marker(side: float) -> FloatArray:
    """The black square's corners (4, 2) in the marker frame, in ArUco's order (TL, TR, BR, BL)."""
    h = side / 2.0
    return np.array([[h, -h], [h, h], [-h, h], [-h, -h]])


class ArucoLocator:
    """Finds one ArUco marker of known id and side and returns the robot's pose in its frame."""

    def __init__(
        self,
        *,
        camera: UpwardCamera,
        ceiling_height: float,
        side: float = 0.45,
        marker_id: int = 0,
        dictionary: int = cv2.aruco.DICT_4X4_50,
        solver: Solver = "fit",
        refine_window: int | None = None,
    ) -> None:
        if solver not in SOLVERS:
            raise ValueError(f"solver {solver!r} is not one of {SOLVERS}")
        if ceiling_height <= camera.h_cam:
            raise ValueError(f"ceiling {ceiling_height} m must be above the camera ({camera.h_cam} m)")
        self.camera = camera
        self.ceiling_height = ceiling_height
        self.marker_id = marker_id
        self.solver = solver
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        if refine_window is not None:  # half-size of cornerSubPix's window, pixels (OpenCV's default: 5)
            params.cornerRefinementWinSize = refine_window
        self.detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(dictionary), params)
        self.corners_m = corners_in_marker(side)
        h = side / 2.0
        # SOLVEPNP_IPPE_SQUARE's object frame O: x right, y up (as printed), z out of the face
        self.object_points = np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])
        self.footprint_m = (ceiling_height - camera.h_cam) / float(np.sqrt(camera.K[0, 0] * camera.K[1, 1]))

    def locate(self, image: npt.NDArray[np.uint8]) -> BeaconFix | NoBeacon:
        corners, ids, _ = self.detector.detectMarkers(to_grey(image))
        if ids is None or len(ids) == 0:
            return NoBeacon("no marker found")
        hits = [k for k, i in enumerate(ids.ravel()) if int(i) == self.marker_id]
        if not hits:
            return NoBeacon(f"no marker {self.marker_id} (found ids {sorted(int(i) for i in ids.ravel())})")
        uv = np.asarray(corners[hits[0]], dtype=np.float64).reshape(4, 2)
        ceiling = self.camera.pixels_to_ceiling(uv, self.ceiling_height)
        if not np.all(np.isfinite(ceiling)):
            return NoBeacon("marker corners do not project onto the ceiling")
        robot_in_marker, rms = fit_rigid_2d(ceiling, self.corners_m)
        if self.solver == "pnp":
            pnp = self._pnp(uv)
            if pnp is None:
                return NoBeacon("solvePnP failed")
            robot_in_marker = pnp
        a, b = ceiling[1] - ceiling[0], ceiling[2] - ceiling[1]
        cos_angle = float(a @ b) / float(np.linalg.norm(a) * np.linalg.norm(b))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, cos_angle))))
        return BeaconFix(
            robot_in_beacon=robot_in_marker,
            points_px={name: (float(u), float(v)) for name, (u, v) in zip(CORNER_NAMES, uv)},
            quality=math.exp(-0.5 * (rms / self.footprint_m) ** 2),
            residual_m=rms,
            angle_deg=angle,
        )

    def _pnp(self, uv: FloatArray) -> Pose2 | None:
        ok, rvec, tvec = cv2.solvePnP(
            self.object_points, uv.reshape(4, 1, 2), self.camera.K, self.camera.D, flags=cv2.SOLVEPNP_IPPE_SQUARE
        )
        if not ok:
            return None
        r_co, _ = cv2.Rodrigues(rvec)
        r_ro = self.camera.R_robot_camera @ r_co
        origin = self.camera.R_robot_camera @ tvec.ravel() + self.camera.camera_in_robot
        # the marker frame's x is O's y, its y is O's x; heading from both, averaged
        x_dir, y_dir = r_ro[:, 1], r_ro[:, 0]
        theta = math.atan2(x_dir[1] - y_dir[0], x_dir[0] + y_dir[1])
        return Pose2(float(origin[0]), float(origin[1]), theta).inverse()
