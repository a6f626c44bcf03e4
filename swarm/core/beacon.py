"""The beacon's geometry (conventions.md): three identical disks N, J, Q of radius r.

In the beacon frame B: N = (a, 0), J = (0, +b/2), Q = (0, -b/2); M = (J + Q)/2 is the origin.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray

REFERENCE_CEILING = 2.70  # H, metres above the floor (the source paper's setting)


@dataclass(frozen=True)
class BeaconGeometry:
    """Altitude ``a`` = |MN|, base ``b`` = |JQ|, disk radius ``r`` (metres)."""

    a: float = 0.45
    b: float = 0.30
    r: float = 0.04

    def __post_init__(self) -> None:
        for name in ("a", "b", "r"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ConfigError(f"beacon {name} must be a positive number of metres, got {value!r}")
        if abs(self.b - self.leg) < 0.15 * self.leg:
            raise ConfigError(
                f"beacon base b={self.b} must differ from the legs ({self.leg:.3f}) by at least 15 %"
                " so that the apex N can be told from the base"
            )

    @property
    def leg(self) -> float:
        """|NJ| = |NQ|."""
        return math.hypot(self.a, self.b / 2.0)

    def points_in_beacon(self) -> FloatArray:
        """N, J, Q in B, shape (3, 2)."""
        return np.array([[self.a, 0.0], [0.0, self.b / 2.0], [0.0, -self.b / 2.0]])

    @staticmethod
    def parse(text: str) -> BeaconGeometry:
        """Parse ``A,B,R`` (metres), the form of ``--beacon``."""
        parts = text.split(",")
        try:
            a, b, r = (float(p) for p in parts)
        except ValueError:
            raise ConfigError(f"beacon geometry {text!r} must be A,B,R in metres, e.g. 0.45,0.30,0.04") from None
        return BeaconGeometry(a, b, r)
