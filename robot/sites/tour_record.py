"""The topological map learnt by exploration: a touring robot records how it got from one site to
the next (the site-recognition paper's map, whose edges are the behaviours between sites). Pure.

At each stop of its tour the robot stands, recognises the site there (the strict rule: an
ambiguous view is no site) and gives it with its odometry pose. Two sites recognised at
consecutive stops make a leg: a ``go-towards`` edge, its heading relative to the robot's heading
as it stood at the first (a site's learned heading, when the tour stops where the site was
learned) and its distance on odometry. A stop at no known site breaks the chain, so an edge never
joins two sites with an unknown place between them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from swarm.core.geometry import Pose2, angle_diff


@dataclass(frozen=True)
class Leg:
    """A drive from site ``src`` to site ``dst``: the turn from the robot's heading at ``src`` to
    the way it went (degrees, counterclockwise) and the distance (m), both on odometry."""

    src: str
    dst: str
    heading_deg: float
    distance_m: float

    @property
    def params(self) -> dict[str, float]:
        """The ``go-towards`` edge's parameters (robot.sites.model.BEHAVIOURS)."""
        return {"heading_deg": round(self.heading_deg, 1), "distance_m": round(self.distance_m, 3)}


class TourRecorder:
    """The legs between the sites of consecutive tour stops."""

    def __init__(self, min_distance_m: float = 0.05) -> None:
        self.min_distance_m = min_distance_m  # a stop this close to the last is the same place
        self.last: tuple[str, Pose2] | None = None  # the site of the last stop, and the odometry there

    def at_stop(self, site: str | None, odometry: Pose2) -> Leg | None:
        """The robot stands at a stop at ``site`` (None: no known site) with this odometry pose: the
        leg from the last stop's site, when both are sites and they differ."""
        last, self.last = self.last, (None if site is None else (site, odometry))
        if site is None or last is None or last[0] == site:
            return None
        src, start = last
        dx, dy = odometry.x - start.x, odometry.y - start.y
        distance = math.hypot(dx, dy)
        if distance < self.min_distance_m:
            return None
        turn = angle_diff(math.atan2(dy, dx), start.theta)
        return Leg(src, site, math.degrees(turn), distance)
