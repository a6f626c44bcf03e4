"""An extended Kalman filter of the robot's pose in the beacon frame: odometry predicts, fixes correct.

State (x, y, theta) of R in B with its 3x3 covariance. ``predict`` composes an odometry
increment given in the robot frame (exact SE(2) composition, first-order covariance), with noise
growing with the distance driven and the angle turned. ``update`` takes a fix already carried
forward to the filter's time (the caller composes the odometry since the frame's exposure), gated
by its Mahalanobis distance: a fix that disagrees too much is refused, unless such refusals keep
coming, which means the filter is the one that is wrong, so it restarts from the fix. Pure.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm.core.geometry import FloatArray, Pose2, angle_diff


@dataclass(frozen=True)
class FilterParams:
    trans_noise: float = 0.03  # sigma of distance driven, per metre driven
    rot_noise: float = 0.03  # sigma of angle turned, per radian turned
    rot_per_metre: float = 0.02  # sigma of heading, per metre driven (rad/m)
    floor: float = 1e-4  # sigma floor of every increment (m, rad)
    gate_chi2: float = 16.27  # 3 degrees of freedom, 99.9 %
    max_refused: int = 5  # consecutive refused fixes before restarting from a fix


class PoseFilter:
    def __init__(self, params: FilterParams = FilterParams()) -> None:
        self.params = params
        self.x: FloatArray | None = None
        self.P: FloatArray = np.zeros((3, 3))
        self.refused_in_a_row = 0
        self.refused = 0

    @property
    def pose(self) -> Pose2 | None:
        return None if self.x is None else Pose2(float(self.x[0]), float(self.x[1]), float(self.x[2]))

    def reset(self, pose: Pose2, cov: FloatArray) -> None:
        self.x = np.array(pose.as_tuple())
        self.P = np.array(cov, dtype=np.float64)
        self.refused_in_a_row = 0

    def transfer(self, new_from_old: Pose2) -> None:
        """Re-express the state in another frame: the pose left-composed with ``new_from_old``
        (T_{new old}), the covariance turned with it. The beacon moved: the robot did not."""
        if self.x is None:
            return
        self.x = np.array(new_from_old.compose(Pose2(*self.x)).as_tuple())
        c, s = math.cos(new_from_old.theta), math.sin(new_from_old.theta)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        self.P = rot @ self.P @ rot.T

    def predict(self, delta: Pose2) -> None:
        """Move by ``delta``, the odometry increment in the robot frame since the last call."""
        if self.x is None:
            return
        p = self.params
        theta = float(self.x[2])
        c, s = math.cos(theta), math.sin(theta)
        moved = Pose2(*self.x).compose(delta)
        F = np.array([[1.0, 0.0, -s * delta.x - c * delta.y], [0.0, 1.0, c * delta.x - s * delta.y], [0, 0, 1.0]])
        G = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        dist = math.hypot(delta.x, delta.y)
        sd = p.trans_noise * dist + p.floor
        sa = p.rot_noise * abs(delta.theta) + p.rot_per_metre * dist + p.floor
        Q = np.diag([sd * sd, sd * sd, sa * sa])
        self.x = np.array(moved.as_tuple())
        self.P = F @ self.P @ F.T + G @ Q @ G.T

    def update(self, fix: Pose2, R: FloatArray) -> bool:
        """Correct with a fix (pose of R in B at the filter's time) of covariance R; False if refused."""
        if self.x is None:
            self.reset(fix, R)
            return True
        innovation = np.array([fix.x - self.x[0], fix.y - self.x[1], angle_diff(fix.theta, float(self.x[2]))])
        S = self.P + R
        d2 = float(innovation @ np.linalg.solve(S, innovation))
        if d2 > self.params.gate_chi2:
            self.refused += 1
            self.refused_in_a_row += 1
            if self.refused_in_a_row >= self.params.max_refused:
                self.reset(fix, R)  # consistent fixes outvote the filter: it was the one that drifted
                return True
            return False
        K = self.P @ np.linalg.inv(S)
        x = self.x + K @ innovation
        self.x = np.array([x[0], x[1], math.remainder(x[2], 2 * math.pi)])
        identity = np.eye(3)
        self.P = (identity - K) @ self.P @ (identity - K).T + K @ R @ K.T  # Joseph form: stays symmetric PSD
        self.refused_in_a_row = 0
        return True


def fix_covariance(quality: float, footprint_m: float, baseline_m: float, sigma_px: float = 0.3) -> FloatArray:
    """Covariance of a fix: ``sigma_px`` pixels of centre noise on the ceiling, worse as quality drops.

    Position sigma is that noise in metres; heading sigma is it over the beacon's size (the
    lever arm of the three disks).
    """
    sp = sigma_px * footprint_m / max(quality, 0.05)
    st = sp / baseline_m
    return np.diag([sp * sp, sp * sp, st * st])
