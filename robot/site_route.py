"""Going to a site over the topological map: drive edge by edge on odometry, recognise each site on
arrival, home to its learned pose. Pure, on an injected monotonic clock (the daemon calls it).

A route is the map's shortest one (``robot.sites.topology.plan_route``) from the site the robot is
at to the goal. At each site, the robot first *measures*: once it has stood still for ``settle_s``
it needs a view (``wants_view``), and the daemon hands over the strict rule's recognition of it and
the homing estimate of the robot's pose in the site's learned pose frame
(``robot.sites.homing.site_offset``), with ``on_view``.

- The arrival is judged by ``robot.sites.topology.arrival``: reached, or resolved by the map
  (ambiguous with a look-alike); a wrong turn replans from the site recognised; unsure fails the
  route (the robot stops and says why), after ``view_retries`` more views.
- Homing: while the estimate is more than ``home_tol_m`` / ``home_tol_deg`` off at the goal
  (``pass_tol_*`` at a site on the way, where only the next edge's start matters), the robot drives
  to the learned pose (turn towards it, drive, turn to its heading, all on odometry) and measures
  again, ``max_home_drives`` times at most. Homed, its pose in G is the site's (when the map knows
  it) composed with the estimate: ``homed`` holds it until the next site.
- An edge (``go-towards``: the only behaviour a robot without range sensors drives) starts at the
  learned pose: turn by ``heading_deg``, drive ``distance_m``, then turn to the next site's
  learned heading when the map knows both poses (so its templates face the way they were learned).

Every phase has a deadline; a missed one fails the route.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from robot.sites.homing import Offset
from robot.sites.model import Edge, SitesMap
from robot.sites.recognition import Recognition
from robot.sites.topology import arrival, plan_route
from swarm.core.errors import SitesError
from swarm.core.geometry import Pose2, wrap_angle

Phase = Literal["measure", "move", "done", "failed"]
DRIVABLE = ("go-towards",)


@dataclass(frozen=True)
class RouteParams:
    period: float = 0.2  # s between control ticks: no tick turns or drives past its target
    speed: float = 0.12  # m/s along an edge
    approach_speed: float = 0.04  # m/s at most when homing
    turn_rate: float = 0.8  # rad/s at most
    turn_gain: float = 3.0  # rad/s per rad of heading error
    min_turn_rate: float = 0.1  # rad/s: small turns end, whatever friction a real drive has
    heading_tol_deg: float = 0.25  # a turn ends this close
    arrive_tol_m: float = 0.002  # a drive ends this close (along the way)
    home_tol_m: float = 0.004  # homed at the goal when the estimate is this close...
    home_tol_deg: float = 0.5  # ... and this
    pass_tol_m: float = 0.015  # ... at a site on the way (where the next edge starts)
    pass_tol_deg: float = 1.0
    max_home_drives: int = 4
    settle_s: float = 0.4  # a view is taken this long after the robot stopped
    view_timeout_s: float = 5.0  # no view for this long: the route fails
    view_retries: int = 2  # more views when the arrival is unsure
    drive_margin_s: float = 15.0  # a move's deadline: its length at its speed, twice, plus this


@dataclass(frozen=True)
class Homed:
    """Where the robot homed: the site, its pose in the site's learned pose frame, its pose in G
    (None when the map does not know where the site was learned), and when (monotonic s)."""

    site: str
    offset: Pose2
    in_global: Pose2 | None
    at: float


# a turn to a heading in the odometry frame, or a straight drive to a point there (+1 forwards, -1 backwards)
Segment = tuple[Literal["turn"], float] | tuple[Literal["drive"], tuple[float, float, int]]


class SiteRoute:
    """One goto-site (see the module docstring)."""

    def __init__(self, sites_map: SitesMap, start: str, goal: str, now: float,
                 params: RouteParams = RouteParams()) -> None:
        self.map = sites_map
        self.goal = goal
        self.params = params
        self.route = self._plan(start)
        self.site = start  # where the robot is, or is going
        self.phase: Phase = "measure"
        self.why = ""
        self.homed: Homed | None = None
        self.log: list[str] = []  # what happened, for the robot's log (the daemon drains it)
        self._stopped = now
        self._deadline = now + params.settle_s + params.view_timeout_s
        self._drives = 0
        self._retries = 0
        self._segments: list[Segment] = []
        self._speed = params.speed
        # an edge to lay out at the next control tick: the robot's pose in the learned pose frame, and the
        # edge's end in that frame with the heading to turn to there (odometry is read when it starts)
        self._pending_edge: tuple[Pose2, Pose2] | None = None

    def _plan(self, start: str) -> list[Edge]:
        route = list(plan_route(self.map, start, self.goal))
        for e in route:
            if e.behaviour not in DRIVABLE:
                raise SitesError(f"edge {e.src} -> {e.dst} is {e.behaviour}: this robot drives only "
                                 f"{', '.join(DRIVABLE)} (no range sensor)")
        return route

    # --- views --------------------------------------------------------------------------------

    def wants_view(self, now: float) -> float | None:
        """The monotonic time after which the view must have been taken, when one is needed now."""
        if self.phase != "measure":
            return None
        ready = self._stopped + self.params.settle_s
        return ready if now >= ready else None

    def on_view(self, recognition: Recognition, offset: Offset | None, odom: Pose2, now: float) -> None:
        """The strict rule's answer for a view taken at rest at the expected site, and the homing
        estimate of the robot's pose in that site's learned frame (None: its templates did not match)."""
        if self.phase != "measure":
            return
        verdict = arrival(recognition, self.site)
        if verdict.outcome == "wrong-turn" and verdict.site is not None:
            self.log.append(f"at {verdict.site}, not {self.site} ({verdict.why}): replanning")
            try:
                self.route = self._plan(verdict.site)
            except SitesError as exc:
                self._fail(f"lost at {verdict.site}: {exc}")
                return
            self.site = verdict.site
            self._measure_again(now)  # its homing estimate was for the other site
            return
        if not verdict.at_site:
            if self._retries < self.params.view_retries:
                self._retries += 1
                self._measure_again(now)
                return
            self._fail(f"not sure it is at {self.site}: {verdict.why}")
            return
        self._retries = 0
        if offset is None:
            self._fail(f"at {self.site} ({verdict.why}) but its templates give no homing estimate")
            return
        p = self.params
        off = offset.pose
        tol_m, tol_deg = (p.home_tol_m, p.home_tol_deg) if self.site == self.goal else (p.pass_tol_m, p.pass_tol_deg)
        close = math.hypot(off.x, off.y) <= tol_m and abs(math.degrees(off.theta)) <= tol_deg
        if not close and self._drives < p.max_home_drives:
            self._drives += 1
            learned_in_odom = odom.compose(off.inverse())
            self._start_move(self._to_pose(odom, learned_in_odom), now, p.approach_speed, math.hypot(off.x, off.y))
            return
        self._home(off, now)

    def _home(self, offset: Pose2, now: float) -> None:
        pose = self.map.sites[self.site].pose
        in_global = None if pose is None else Pose2(*pose).compose(offset)
        self.homed = Homed(self.site, offset, in_global, now)
        self.log.append(f"homed at {self.site} within {1e3 * math.hypot(offset.x, offset.y):.1f} mm, "
                        f"{abs(math.degrees(offset.theta)):.2f} deg after {self._drives} drive(s)")
        self._drives = 0
        if self.site == self.goal:
            self.phase = "done"
            self.why = f"at {self.goal}"
            return
        edge = self.route.pop(0)
        self.site = edge.dst
        heading = math.radians(edge.param["heading_deg"])
        d = edge.param["distance_m"]
        src, dst = self.map.sites[edge.src].pose, self.map.sites[edge.dst].pose
        final = wrap_angle(dst[2] - src[2]) if src is not None and dst is not None else heading
        self._pending_edge = (offset, Pose2(d * math.cos(heading), d * math.sin(heading), final))
        self._start_move([], now, self.params.speed, d)
        self.log.append(f"driving {edge.src} -> {edge.dst}: {edge.behaviour} {edge.param}")

    # --- moving -------------------------------------------------------------------------------

    def _to_pose(self, odom: Pose2, goal_in_odom: Pose2) -> list[Segment]:
        """Turn towards the goal's point (or away from it, to back onto a point behind), drive there,
        turn to its heading."""
        dx, dy = goal_in_odom.x - odom.x, goal_in_odom.y - odom.y
        out: list[Segment] = []
        if math.hypot(dx, dy) > self.params.arrive_tol_m:
            bearing = math.atan2(dy, dx)
            ahead = abs(wrap_angle(bearing - odom.theta)) <= math.pi / 2
            out += [("turn", bearing if ahead else wrap_angle(bearing + math.pi)),
                    ("drive", (goal_in_odom.x, goal_in_odom.y, 1 if ahead else -1))]
        out.append(("turn", goal_in_odom.theta))
        return out

    def _start_move(self, segments: list[Segment], now: float, speed: float, length: float) -> None:
        self.phase = "move"
        self._segments = segments
        self._speed = speed
        self._deadline = now + 2.0 * (length / max(speed, 1e-3) + 2 * math.pi / self.params.turn_rate) \
            + self.params.drive_margin_s

    def _measure_again(self, now: float) -> None:
        self.phase = "measure"
        self._stopped = now
        self._deadline = now + self.params.settle_s + self.params.view_timeout_s

    def _fail(self, why: str) -> None:
        self.phase = "failed"
        self.why = why
        self._segments = []
        self.log.append(f"goto-site {self.goal} failed: {why}")

    def drive(self, odom: Pose2, now: float) -> tuple[float, float]:
        """(v, w) for this control tick, from the robot's odometry pose (its own frame)."""
        if self.phase in ("done", "failed"):
            return 0.0, 0.0
        if now > self._deadline:
            self._fail(f"{'no view' if self.phase == 'measure' else 'a move'} in time")
            return 0.0, 0.0
        if self.phase == "measure":
            return 0.0, 0.0
        if self._pending_edge is not None:  # an edge starts here: lay it out in the odometry frame
            here_in_learned, end_in_learned = self._pending_edge
            self._segments = self._to_pose(odom, odom.compose(here_in_learned.inverse()).compose(end_in_learned))
            self._pending_edge = None
        p = self.params
        while self._segments:
            kind, value = self._segments[0]
            if kind == "turn":
                assert isinstance(value, float)
                err = wrap_angle(value - odom.theta)
                if abs(math.degrees(err)) <= p.heading_tol_deg:
                    self._segments.pop(0)
                    continue
                w = min(p.turn_rate, max(p.turn_gain * abs(err), p.min_turn_rate), abs(err) / p.period)
                return 0.0, math.copysign(w, err)
            assert isinstance(value, tuple)
            gx, gy, sign = value
            c, s = math.cos(odom.theta), math.sin(odom.theta)
            along = sign * (c * (gx - odom.x) + s * (gy - odom.y))  # still to go, in the direction of travel
            across = sign * (-s * (gx - odom.x) + c * (gy - odom.y))
            if along <= p.arrive_tol_m:
                self._segments.pop(0)
                continue
            v = min(self._speed, max(0.01, 1.5 * along), along / p.period)
            w = max(-p.turn_rate, min(p.turn_rate, p.turn_gain * math.atan2(across, along))) if along > 0.05 else 0.0
            return sign * v, w  # backing up, the back turns towards the point as the front would
        self._measure_again(now)  # the move is over: stand still and look
        return 0.0, 0.0

    @property
    def over(self) -> bool:
        return self.phase in ("done", "failed")

    @property
    def arrived(self) -> bool:
        """Over, at the goal (homed there)."""
        return self.phase == "done"
