"""The robot's pose in the beacon frame from one upward-camera frame (Duan et al. 2023, 3.2-3.3).

Pipeline: bright blobs -> back-project each centre onto the ceiling (distortion and mounting
corrected, at Z = H - h_cam) -> choose the triple that fits the known geometry -> apex N by
vertex spacing (the vertex between the two equal sides) -> J and Q by handedness
(cross(MN, QJ) > 0 in the right-handed robot frame) -> verify the angle between MN and QJ is in
(80, 100) degrees and the sides have the known lengths -> least-squares rigid fit of N, J, Q.

A frame that fails any step gives ``NoBeacon`` with the reason: a wrong pose is worse than none.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from robot.blobs import Blob, BlobParams, find_blobs, stride_for, to_grey
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2, fit_rigid_2d


@dataclass(frozen=True)
class LocatorParams:
    blobs: BlobParams = field(default_factory=BlobParams)
    side_tolerance: float = 0.10  # max relative error of any side vs the known geometry
    size_ratio: float = 1.6  # max ratio between the largest and smallest of the three disks (identical disks)
    min_base_difference: float = 0.075  # base must differ from the legs by this fraction
    angle_range_deg: tuple[float, float] = (80.0, 100.0)  # verification of MN against QJ
    radius_range: tuple[float, float] = (0.4, 2.5)  # blob radius / expected disk radius
    max_candidates: int = 12


@dataclass(frozen=True)
class BeaconFix:
    """A verified beacon: the robot's pose in B, the disks' pixel centres and a quality 0..1."""

    robot_in_beacon: Pose2
    points_px: dict[str, tuple[float, float]]  # "N", "J", "Q" -> (u, v)
    quality: float
    residual_m: float  # RMS of the rigid fit on the ceiling, metres
    angle_deg: float  # angle between MN and QJ


@dataclass(frozen=True)
class NoBeacon:
    reason: str


class BeaconLocator:
    """Finds and verifies the beacon in a frame; one instance per camera, geometry and ceiling."""

    def __init__(
        self,
        *,
        camera: UpwardCamera,
        geometry: BeaconGeometry,
        ceiling_height: float,
        params: LocatorParams = LocatorParams(),
    ) -> None:
        self.camera = camera
        self.geometry = geometry
        self.ceiling_height = ceiling_height
        self.params = params
        self.depth = ceiling_height - camera.h_cam
        if self.depth <= 0:
            raise ConfigError(f"ceiling {ceiling_height} m must be above the camera ({camera.h_cam} m)")
        focal = float(np.sqrt(camera.K[0, 0] * camera.K[1, 1]))
        self.footprint_m = self.depth / focal  # ceiling metres per pixel near the optical axis
        self.expected_radius_px = geometry.r / self.footprint_m
        self.stride = stride_for(self.expected_radius_px)

    def locate(self, image: npt.NDArray[np.uint8]) -> BeaconFix | NoBeacon:
        blobs, note = find_blobs(to_grey(image), self.params.blobs, self.stride)
        if not blobs:
            return NoBeacon(f"no beacon: {note}")
        lo, hi = self.params.radius_range
        sized = [
            b for b in blobs
            if lo * self.expected_radius_px <= b.radius <= hi * self.expected_radius_px
            and (b.radius < 3.0 or (b.fill > 0.5 and b.aspect < 2.0))
        ]
        whole = [b for b in sized if not b.touches_border][: self.params.max_candidates]
        cut = len(sized) - len([b for b in sized if not b.touches_border])
        if len(whole) < 3:
            if cut and len(whole) + cut >= 3:
                return NoBeacon(f"no beacon: disk cut by the image border ({cut} at the border)")
            return NoBeacon(f"no beacon: {len(whole)} candidate disk{'s' if len(whole) != 1 else ''}")
        return self.from_blobs(whole)

    def from_blobs(self, blobs: list[Blob]) -> BeaconFix | NoBeacon:
        """Choose, order and verify the beacon among candidate blobs.

        Pairs are sorted once by distance on the ceiling into possible bases and possible legs;
        a candidate triangle is a base pair plus a vertex joined to both ends by legs, so clutter
        costs O(n^2) distance checks rather than a shape test of every triple.
        """
        uv = np.array([[b.u, b.v] for b in blobs])
        ceiling = self.camera.pixels_to_ceiling(uv, self.ceiling_height)
        points = [(float(x), float(y)) for x, y in ceiling]
        n = len(blobs)
        ok = [math.isfinite(x) and math.isfinite(y) for x, y in points]
        radii = [b.radius for b in blobs]
        g, tol = self.geometry, self.params.side_tolerance
        is_leg: set[tuple[int, int]] = set()
        bases: list[tuple[int, int]] = []
        for i in range(n):
            for j in range(i + 1, n):
                if not (ok[i] and ok[j]):
                    continue
                d = math.hypot(points[i][0] - points[j][0], points[i][1] - points[j][1])
                if abs(d - g.leg) <= tol * g.leg:
                    is_leg.add((i, j))
                    is_leg.add((j, i))
                if abs(d - g.b) <= tol * g.b:
                    bases.append((i, j))
        best: tuple[float, tuple[int, int, int]] | None = None
        unequal = 0
        for i, j in bases:
            for k in range(n):
                if (k, i) not in is_leg or (k, j) not in is_leg:
                    continue
                rs = (radii[i], radii[j], radii[k])
                if max(rs) > self.params.size_ratio * min(rs):
                    unequal += 1  # the beacon's disks are identical
                    continue
                err = self._shape_error([points[k], points[i], points[j]])
                if best is None or err < best[0]:
                    best = (err, (k, i, j))
        if best is None:
            if unequal:
                return NoBeacon("no beacon: no three candidate disks of equal size")
            if n == 3 and all(ok):
                err = self._shape_error(points)
                return NoBeacon(f"no beacon: triangle inconsistent (sides off by {100 * err:.0f} %)")
            return NoBeacon(f"no beacon: no triangle of the beacon's shape among {n} candidate disks")
        triple = list(best[1])
        return self.from_points(uv[triple], ceiling[triple])

    def _shape_error(self, pts: FloatArray | list[tuple[float, float]]) -> float:
        """Largest relative side error of the best vertex labelling against the known triangle."""
        g = self.geometry
        sides = _sides(pts)
        errors = []
        for apex in range(3):
            legs = [sides[(apex + 1) % 3], sides[(apex + 2) % 3]]  # sides touching the apex
            base = sides[apex]  # side opposite the apex
            errors.append(max(abs(legs[0] - g.leg) / g.leg, abs(legs[1] - g.leg) / g.leg, abs(base - g.b) / g.b))
        return min(errors)

    def from_points(self, uv: FloatArray, ceiling: FloatArray) -> BeaconFix | NoBeacon:
        """Order three disk centres (pixels (3, 2) and ceiling (3, 2) in R) and compute the pose."""
        sides = _sides(ceiling)
        # Vertex-spacing sort: the apex is the vertex whose two sides are the most alike.
        apex = min(range(3), key=lambda i: abs(sides[(i + 1) % 3] - sides[(i + 2) % 3]))
        legs = (sides[(apex + 1) % 3] + sides[(apex + 2) % 3]) / 2.0
        base = sides[apex]
        if abs(base - legs) < self.params.min_base_difference * legs:
            return NoBeacon("no beacon: apex ambiguous (base as long as the legs)")
        p, q = (apex + 1) % 3, (apex + 2) % 3
        n_pt = ceiling[apex]
        mid = (ceiling[p] + ceiling[q]) / 2.0
        mn = n_pt - mid
        # J is the base vertex with cross(MN, QJ) > 0: B's y axis runs from Q to J.
        cross = mn[0] * (ceiling[p][1] - ceiling[q][1]) - mn[1] * (ceiling[p][0] - ceiling[q][0])
        j, qq = (p, q) if cross > 0 else (q, p)
        qj = ceiling[j] - ceiling[qq]
        cos_angle = float(mn[0] * qj[0] + mn[1] * qj[1]) / (math.hypot(mn[0], mn[1]) * math.hypot(qj[0], qj[1]))
        angle = math.degrees(math.acos(max(-1.0, min(1.0, cos_angle))))
        lo, hi = self.params.angle_range_deg
        if not lo < angle < hi:
            return NoBeacon(f"no beacon: MN and QJ at {angle:.1f} deg, outside ({lo:.0f}, {hi:.0f})")
        in_robot = np.array([ceiling[apex], ceiling[j], ceiling[qq]])
        robot_in_beacon, rms = fit_rigid_2d(in_robot, self.geometry.points_in_beacon())
        quality = math.exp(-0.5 * (rms / self.footprint_m) ** 2) * (1.0 - abs(angle - 90.0) / 10.0)
        return BeaconFix(
            robot_in_beacon=robot_in_beacon,
            points_px={
                "N": (float(uv[apex][0]), float(uv[apex][1])),
                "J": (float(uv[j][0]), float(uv[j][1])),
                "Q": (float(uv[qq][0]), float(uv[qq][1])),
            },
            quality=max(0.0, min(1.0, quality)),
            residual_m=rms,
            angle_deg=angle,
        )


def _sides(pts: FloatArray | list[tuple[float, float]]) -> list[float]:
    """Side i is the one opposite vertex i."""
    (x0, y0), (x1, y1), (x2, y2) = ((float(p[0]), float(p[1])) for p in pts)
    return [math.hypot(x1 - x2, y1 - y2), math.hypot(x2 - x0, y2 - y0), math.hypot(x0 - x1, y0 - y1)]
