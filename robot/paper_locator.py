"""The beacon pipeline of Duan et al. 2023 (sections 3.2.2 and 3.3) as written: the baseline.

grey -> Canny edges and Hough circles (``cv2.HoughCircles`` runs Canny itself) -> circles under
3 px radius dropped -> NCC template check of each candidate against a disk template, the three
best kept -> vertex-spacing sort (the base is the side unlike the other two) -> J and Q by
handedness -> the angle between MN and QJ within (80, 100) degrees in the image -> pose from M
and N back-projected with K^-1 at Z = H - h_cam (equations 7 to 9: no distortion model, no mount).
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import numpy.typing as npt

from robot.beacon_locator import BeaconFix, NoBeacon
from robot.blobs import to_grey
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.geometry import Pose2, fit_rigid_2d

NCC_MIN = 0.6  # template score below which a circle is not a beacon disk
MIN_RADIUS_PX = 3  # the paper's noise limit


class PaperLocator:
    def __init__(self, *, camera: UpwardCamera, geometry: BeaconGeometry, ceiling_height: float) -> None:
        self.camera = camera
        self.geometry = geometry
        self.ceiling_height = ceiling_height
        self.depth = ceiling_height - camera.h_cam
        self.K_inv = np.linalg.inv(camera.K)
        focal = float(np.sqrt(camera.K[0, 0] * camera.K[1, 1]))
        self.radius_px = geometry.r * focal / self.depth
        half = math.ceil(1.6 * self.radius_px)
        ys, xs = np.mgrid[-half : half + 1, -half : half + 1]
        cover = np.clip(self.radius_px + 0.5 - np.hypot(xs, ys), 0.0, 1.0)
        self.template = (60.0 + 180.0 * cover).astype(np.float32)  # a bright disk on a darker ceiling
        self.half = half

    def locate(self, image: npt.NDArray[np.uint8]) -> BeaconFix | NoBeacon:
        grey = to_grey(image)
        r = self.radius_px
        circles = cv2.HoughCircles(
            grey, cv2.HOUGH_GRADIENT, dp=1, minDist=max(2.0 * r, 4.0), param1=100, param2=max(8.0, 0.8 * r),
            minRadius=MIN_RADIUS_PX, maxRadius=max(int(2.5 * r), MIN_RADIUS_PX + 2),
        )
        if circles is None:
            return NoBeacon("no beacon: no circle found")
        scored = []
        height, width = grey.shape
        h = self.half
        for cu, cv, cr in circles[0]:
            if cr < MIN_RADIUS_PX:
                continue
            u0, v0 = round(cu) - h - 2, round(cv) - h - 2
            u1, v1 = u0 + 2 * h + 5, v0 + 2 * h + 5
            if u0 < 0 or v0 < 0 or u1 > width or v1 > height:
                continue  # too close to the border for the template
            score = float(cv2.matchTemplate(grey[v0:v1, u0:u1].astype(np.float32), self.template,
                                            cv2.TM_CCOEFF_NORMED).max())
            if score >= NCC_MIN:
                scored.append((score, float(cu), float(cv)))
        if len(scored) < 3:
            return NoBeacon(f"no beacon: {len(scored)} candidate disk{'s' if len(scored) != 1 else ''}")
        scored.sort(reverse=True)
        pts = np.array([[u, v] for _, u, v in scored[:3]])
        sides = [float(np.linalg.norm(pts[(i + 1) % 3] - pts[(i + 2) % 3])) for i in range(3)]  # opposite vertex i
        # vertex-spacing sort: the base is the side that differs most from the other two
        base = max(range(3), key=lambda i: abs(sides[i] - (sum(sides) - sides[i]) / 2.0))
        apex, p, q = base, (base + 1) % 3, (base + 2) % 3
        mn = pts[apex] - (pts[p] + pts[q]) / 2.0
        cross = mn[0] * (pts[p][1] - pts[q][1]) - mn[1] * (pts[p][0] - pts[q][0])
        j, qq = (p, q) if cross > 0 else (q, p)
        qj = pts[j] - pts[qq]
        cos_angle = float(mn @ qj) / float(np.linalg.norm(mn) * np.linalg.norm(qj))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, cos_angle))))
        if not 80.0 < angle < 100.0:
            return NoBeacon(f"no beacon: MN and QJ at {angle:.1f} deg, outside (80, 100)")
        # equations 7-9: back-projection by h K^-1, heading from MN, position from M
        cam = self.depth * (np.column_stack((pts, np.ones(3))) @ self.K_inv.T)[:, :2]
        m = (cam[j] + cam[qq]) / 2.0
        heading_of_b_in_r = math.atan2(cam[apex][1] - m[1], cam[apex][0] - m[0])
        theta = -heading_of_b_in_r
        c, s = math.cos(theta), math.sin(theta)
        robot_in_beacon = Pose2(-(c * m[0] - s * m[1]), -(s * m[0] + c * m[1]), theta)
        _, rms = fit_rigid_2d(cam[[apex, j, qq]], self.geometry.points_in_beacon())
        return BeaconFix(
            robot_in_beacon=robot_in_beacon,
            points_px={k: (float(pts[i][0]), float(pts[i][1])) for k, i in (("N", apex), ("J", j), ("Q", qq))},
            quality=float(np.mean([sc for sc, _, _ in scored[:3]])), residual_m=rms, angle_deg=angle,
        )
