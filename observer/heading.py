"""Robot headings from the camera's instant velocity vector, fused with the robots' odometry (paper IV-B).

One LED gives a position, not an orientation. When a robot visibly moves, its instant velocity
vector (IVV: the tracker's smoothed velocity, in world coordinates) points along its heading
(backwards when odometry says it reverses). Odometry gives the heading in the robot's own
odometry frame, which is offset from G by an unknown angle; the estimator keeps that offset
(``theta_world = theta_odom + offset``), learns it whenever motion is visible and otherwise
carries the heading with the odometry alone, so it holds through turns in place and realigns,
slowly, as soon as the robot moves again (odometry drift is corrected). Without odometry the
heading is the smoothed IVV direction, held while the robot stands still. Unknown (None) until
the robot has been seen moving.

Pure: times in seconds from the caller, angles in radians, wrapped to (-pi, pi].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm.core.errors import ConfigError
from swarm.core.geometry import wrap_angle


@dataclass(frozen=True)
class HeadingParams:
    min_speed_mps: float = 0.04  # slower than this, the IVV says nothing about the heading
    full_speed_mps: float = 0.10  # from this speed on, the IVV gets its full weight
    gain: float = 0.25  # weight of one frame's IVV in the estimate (at full speed)
    odom_max_age_s: float = 1.0  # older odometry is not extrapolated

    def __post_init__(self) -> None:
        if not 0 <= self.min_speed_mps < self.full_speed_mps:
            raise ConfigError("need 0 <= min_speed_mps < full_speed_mps")
        if not 0 < self.gain <= 1:
            raise ConfigError(f"gain must be in (0, 1], got {self.gain}")


@dataclass
class _Odometry:
    t: float
    theta: float
    w: float
    v: float | None


class HeadingEstimator:
    """The heading of one robot in G."""

    def __init__(self, params: HeadingParams = HeadingParams()) -> None:
        self.params = params
        self.theta: float | None = None
        self.offset: float | None = None  # theta_world - theta_odom
        self.odom: _Odometry | None = None

    def feed_odometry(self, t: float, theta: float, w: float, v: float | None = None) -> None:
        if not (math.isfinite(t) and math.isfinite(theta) and math.isfinite(w)):
            raise ValueError("odometry t, theta and w must be finite")
        if self.offset is None and self.theta is not None:
            self.offset = wrap_angle(self.theta - theta)  # a heading known from motion before any odometry
        self.odom = _Odometry(t, wrap_angle(theta), w, v)

    def _odom_theta(self, t: float) -> float | None:
        o = self.odom
        if o is None or abs(t - o.t) > self.params.odom_max_age_s:
            return None
        return wrap_angle(o.theta + o.w * (t - o.t))

    def update(self, t: float, vx: float, vy: float) -> float | None:
        """The heading at ``t`` given the world velocity (m/s) seen by the camera."""
        p = self.params
        odom_theta = self._odom_theta(t)
        speed = math.hypot(vx, vy)
        reversing = self.odom is not None and self.odom.v is not None and self.odom.v < 0
        odom_still = (self.odom is not None and self.odom.v is not None and odom_theta is not None
                      and abs(self.odom.v) < p.min_speed_mps)
        if speed >= p.min_speed_mps and not odom_still:
            ivv = math.atan2(vy, vx) + (math.pi if reversing else 0.0)
            weight = p.gain * min(1.0, (speed - p.min_speed_mps) / (p.full_speed_mps - p.min_speed_mps))
            if odom_theta is not None:
                measured = wrap_angle(ivv - odom_theta)
                if self.offset is None:
                    self.offset = measured
                else:
                    self.offset = wrap_angle(self.offset + weight * wrap_angle(measured - self.offset))
                self.theta = wrap_angle(odom_theta + self.offset)
            elif self.theta is None:
                self.theta = wrap_angle(ivv)
            else:
                self.theta = wrap_angle(self.theta + weight * wrap_angle(ivv - self.theta))
        elif odom_theta is not None and self.offset is not None:
            self.theta = wrap_angle(odom_theta + self.offset)
        return self.theta
