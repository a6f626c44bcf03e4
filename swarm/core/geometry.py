"""SE(2) geometry: poses of one frame in another, composition, inversion, point transforms.

A ``Pose2(x, y, theta)`` named ``a_in_b`` is frame A's pose in frame B (conventions.md): A's
origin at (x, y) in B and theta the angle from B's x axis to A's x axis, counter-clockwise. It
maps points given in A to B: ``p_b = a_in_b.apply(p_a)``. Composition follows the frame chain:
``robot_in_global = beacon_in_global.compose(robot_in_beacon)`` (T_GR = T_GB * T_BR).
Angles are wrapped to (-pi, pi].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]


def wrap_angle(angle: float) -> float:
    """Wrap an angle (rad) to (-pi, pi]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)  # in [-pi, pi]
    return math.pi if wrapped == -math.pi else wrapped


def angle_diff(a: float, b: float) -> float:
    """Signed smallest difference a - b (rad), in (-pi, pi]."""
    return wrap_angle(a - b)


@dataclass(frozen=True)
class Pose2:
    """A rigid 2-D transform: pose of a child frame in a parent frame (metres, radians)."""

    x: float = 0.0
    y: float = 0.0
    theta: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x", "y", "theta"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise ValueError(f"Pose2.{name} must be finite, got {value!r}")
        object.__setattr__(self, "theta", wrap_angle(float(self.theta)))

    def compose(self, other: Pose2) -> Pose2:
        """self * other: if self is B in A and other is C in B, the result is C in A."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(
            self.x + c * other.x - s * other.y,
            self.y + s * other.x + c * other.y,
            self.theta + other.theta,
        )

    def inverse(self) -> Pose2:
        """If self is B in A, the result is A in B."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return Pose2(-c * self.x - s * self.y, s * self.x - c * self.y, -self.theta)

    def apply(self, points: npt.ArrayLike) -> FloatArray:
        """Map points of shape (N, 2) or (2,) from the child frame to the parent frame."""
        pts = np.asarray(points, dtype=np.float64)
        if pts.shape[-1] != 2:
            raise ValueError(f"points must have shape (N, 2) or (2,), got {pts.shape}")
        c, s = math.cos(self.theta), math.sin(self.theta)
        rot = np.array([[c, -s], [s, c]])
        out: FloatArray = pts @ rot.T + np.array([self.x, self.y])
        return out

    def as_tuple(self) -> tuple[float, float, float]:
        return (self.x, self.y, self.theta)

    def as_matrix(self) -> FloatArray:
        """The 3x3 homogeneous matrix of this transform."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.array([[c, -s, self.x], [s, c, self.y], [0.0, 0.0, 1.0]])


def fit_rigid_2d(points_in_a: npt.ArrayLike, points_in_b: npt.ArrayLike) -> tuple[Pose2, float]:
    """Least-squares rigid transform A in B mapping ``points_in_a`` onto ``points_in_b``.

    Both arrays are (N, 2), N >= 2, row i the same physical point. Returns the pose of A in B
    and the RMS residual (same unit as the points). Closed-form 2-D Kabsch (no scale), in plain
    floats: the locator calls it with three points per frame, where numpy's overhead dominates.
    """
    pa = np.asarray(points_in_a, dtype=np.float64)
    pb = np.asarray(points_in_b, dtype=np.float64)
    if pa.shape != pb.shape or pa.ndim != 2 or pa.shape[1] != 2 or pa.shape[0] < 2:
        raise ValueError(f"need two (N, 2) arrays with N >= 2, got {pa.shape} and {pb.shape}")
    a, b = pa.tolist(), pb.tolist()
    n = len(a)
    cax, cay = sum(p[0] for p in a) / n, sum(p[1] for p in a) / n
    cbx, cby = sum(p[0] for p in b) / n, sum(p[1] for p in b) / n
    dot = cross = 0.0
    for (ax, ay), (bx, by) in zip(a, b):
        ax, ay, bx, by = ax - cax, ay - cay, bx - cbx, by - cby
        dot += ax * bx + ay * by  # the angle maximising sum(db . R da) is atan2(sum cross, sum dot)
        cross += ax * by - ay * bx
    theta = math.atan2(cross, dot)
    c, s = math.cos(theta), math.sin(theta)
    tx, ty = cbx - (c * cax - s * cay), cby - (s * cax + c * cay)
    sq = 0.0
    for (ax, ay), (bx, by) in zip(a, b):
        sq += (c * ax - s * ay + tx - bx) ** 2 + (s * ax + c * ay + ty - by) ** 2
    return Pose2(tx, ty, theta), math.sqrt(sq / n)


def interpolate_pose(p0: Pose2, t0: float, p1: Pose2, t1: float, t: float) -> Pose2:
    """Linear interpolation between two timed poses (angle along the shorter arc)."""
    if t1 == t0:
        return p0
    f = (t - t0) / (t1 - t0)
    return Pose2(
        p0.x + f * (p1.x - p0.x),
        p0.y + f * (p1.y - p0.y),
        p0.theta + f * angle_diff(p1.theta, p0.theta),
    )
