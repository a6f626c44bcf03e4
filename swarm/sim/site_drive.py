"""A goto-site driven in a light simulation (no daemons): the robot's route (``robot.site_route``) over a
sites map, closed over the sim's renders of the ceiling at the robot's true pose, at its control rate.

The true pose moves by the commanded motion, a little longer than odometry says (``slip``: wheels a
little larger than the robot believes, a floor that gives), so odometry alone drifts and the sites
correct it. For the unit tests and ``bench/sites_route.py``; ``swarm up`` drives the same route
through the real daemons.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from robot.site_route import RouteParams, SiteRoute
from robot.sites.homing import site_offset
from robot.sites.model import SitesMap
from robot.sites.recognition import Recognizer
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.geometry import Pose2
from swarm.sim.ceilings import SiteViews
from swarm.sim.config import SimConfig

ORIGIN = Pose2(0.0, 0.0, 0.0)
DEFAULT_PARAMS = RouteParams()


@dataclass
class RouteRun:
    """How a route went: the route at its end, the true pose then, each homing's site with the true
    error there (m, deg), the robot's log lines, and the seconds it took (of the robot's clock)."""

    route: SiteRoute
    true: Pose2
    homings: list[tuple[str, float, float]] = field(default_factory=list)
    log: list[str] = field(default_factory=list)
    seconds: float = 0.0


def drive_route(sites_map: SitesMap, views: SiteViews, recognizer: Recognizer, spots: dict[str, Pose2],
                start: str, goal: str, *, start_offset: Pose2 = ORIGIN, slip: float = 0.02,
                lighting: str = "C1", params: RouteParams = DEFAULT_PARAMS, limit_s: float = 600.0) -> RouteRun:
    """Drive from ``start`` (the robot at ``start_offset`` in its learned pose frame) to ``goal``;
    ``spots``: each site's true pose in G (the sim's), for the errors."""
    camera = UpwardCamera(CameraInfo.reference().scaled(sites_map.width, sites_map.height))
    ceiling = SimConfig().ceiling
    true = spots[start].compose(start_offset)
    odom, now, dt = Pose2(0.0, 0.0, 0.0), 0.0, params.period
    route = SiteRoute(sites_map, start, goal, now, params)
    run = RouteRun(route, true)
    homed = None
    while not route.over and now < limit_s:
        if route.wants_view(now) is not None:
            view = views.render(true, lighting, (sites_map.width, sites_map.height))
            seen = recognizer.recognize(view)
            score = next((d for d in seen.details if d.name == route.site), None)
            offset = None if score is None else site_offset(recognizer, view, route.site, camera,
                                                            ceiling_height=ceiling, score=score)
            route.on_view(seen, offset, odom, now)
            if route.homed is not None and route.homed is not homed:
                homed = route.homed
                err = spots[homed.site].inverse().compose(true)
                run.homings.append((homed.site, math.hypot(err.x, err.y), abs(math.degrees(err.theta))))
        v, w = route.drive(odom, now)
        odom = odom.compose(Pose2(v * dt, 0.0, w * dt))
        true = true.compose(Pose2(v * dt * (1 + slip), 0.0, w * dt * (1 + slip / 2)))
        now += dt
        run.log += route.log
        route.log.clear()
    run.true, run.seconds = true, now
    return run
