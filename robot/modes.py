"""The robot's mode, and what it drives in each: pure, on an injected monotonic clock.

Modes: ``auto`` (the configured behaviour: wander, tour or idle), ``manual`` (velocity commands),
``waypoint`` (go to a point in B), ``trajectory`` (the source paper's straight, square or
semicircle), ``stopped`` (after ``stop``, an expired velocity command, an arrival or a lost
localization; ``resume`` returns to ``auto``).

Safety: a velocity command holds for ``drive.cmd_timeout`` only, then the robot stops; waypoints and
trajectories stop when the last fix is older than ``localization.max_fix_age``; in ``auto`` the
robot holds still while it has no fix for ``localization.lost_after``. Every mode change is told
to ``say(level, text)`` (the daemon logs and publishes it).

Tasks: a waypoint, a trajectory and a goto-site are tasks, and so is each round of a tour. Each
begins ``working`` and ends ``done`` (reached, finished) or ``failed`` (stopped for another reason,
replaced by a new one); ``task_reports`` queues them for the daemon to publish (``robot/{id}/task``).

Recalls: a navigator names the robots it serves outside its beacon's effective area
(``navigator/{id}/recall``, about once a second); a robot running its own wander behaviour
then drives towards B's origin (on its belief, odometry while the fix is away) until it is named no
more for ``RECALL_HOLD_S`` or reaches the origin's neighbourhood. An idle robot, a tour, a command
or a task under way is never moved so: a tour goes where its stops are on purpose.
"""

from __future__ import annotations

import math
import time
import zlib
from collections.abc import Callable
from typing import Literal

from robot.behaviour import Drive, Tour, Wander, go_to
from robot.config import RobotConfig
from robot.site_route import SiteRoute
from robot.trajectories import TrajectoryRunner, plan
from swarm.core.daemon import Monotonic
from swarm.core.errors import CommandRefused, ConfigError
from swarm.core.geometry import Pose2
from swarm.core.kinematics import DriveLimits

Say = Callable[[str, str], None]  # (level, text)
STILL = Drive(0.0, 0.0, "stopped")
TASKS = {"waypoint": "waypoint", "trajectory": "trajectory", "site": "goto-site"}  # mode -> its task
TaskReport = tuple[str, str, str]  # (task, "working" | "done" | "failed", reason)
RECALL_HOLD_S = 3.0  # a recall holds this long after the last one named the robot
RECALL_NEAR_M = 0.3  # within this of B's origin a recall is over


def _quiet(level: str, text: str) -> None:
    del level, text


class ModeController:
    """Commands in, mode changes out; ``control`` gives the (clamped) drive of this control tick."""

    def __init__(self, *, config: RobotConfig, limits: DriveLimits, monotonic: Monotonic = time.monotonic,
                 say: Say = _quiet) -> None:
        self.config = config
        self.limits = limits
        self.monotonic = monotonic
        self.say = say
        seed = config.seed * 1_000_003 + zlib.crc32(config.id.encode())
        self.wander = Wander(config.wander, seed)
        self.tour = Tour(config.tour, config.goto)
        self.mode = "auto"
        self.manual: tuple[float, float] = (0.0, 0.0)
        self.manual_until = 0.0
        self.goal_in_beacon: tuple[float, float] | None = None
        self.trajectory: TrajectoryRunner | None = None
        self.trajectory_start: Pose2 | None = None
        self.route: SiteRoute | None = None  # goto-site: driven on odometry, the beacon not needed
        self.behaviour_state = ""
        self.last_drive = Drive(0.0, 0.0, "")
        self.started = monotonic()
        self.cut_since: float | None = None  # when the robot lost its router (None: it has one)
        self.task_reports: list[TaskReport] = []  # tasks begun and ended since the daemon last took them
        self.tour_rounds = 0  # tour rounds completed (each a task done)
        self.tour_arrivals: list[float] = []  # when (monotonic s) the tour stood at a stop, for the daemon
        self.recalled_until = -1.0  # a navigator's recall holds until then (monotonic s)

    # --- commands ---------------------------------------------------------------------------------

    def set_mode(self, mode: str, why: str, *, done: bool = False) -> None:
        """Change mode; leaving a task's mode ends that task, ``done`` when it ended as asked."""
        if mode != self.mode:
            self.say("info", f"mode {self.mode} -> {mode} ({why})")
            if self.mode in TASKS:
                self.task_reports.append((TASKS[self.mode], "done" if done else "failed", "" if done else why))
            if mode in TASKS:
                self.task_reports.append((TASKS[mode], "working", ""))
            self.mode = mode

    def _new_task(self, mode: str, why: str) -> None:
        """Begin a task in ``mode``; one under way in the same mode is replaced (it failed)."""
        if mode == self.mode:
            self.task_reports.append((TASKS[mode], "failed", f"replaced: {why}"))
            self.task_reports.append((TASKS[mode], "working", ""))
            self.say("info", f"mode {mode}: {why}")
        self.set_mode(mode, why)

    def stop(self, why: str = "stop command") -> None:
        self.set_mode("stopped", why)

    def resume(self) -> None:
        self.set_mode("auto", "resume command")

    def velocity(self, v: float, w: float) -> None:
        """Drive at (v, w), clamped to the limits, for ``drive.cmd_timeout`` from now."""
        self.manual = self.limits.clamp(v, w)
        self.manual_until = self.monotonic() + self.config.drive.cmd_timeout
        self.set_mode("manual", "velocity command")

    def go_to(self, goal_in_beacon: tuple[float, float]) -> None:
        self.goal_in_beacon = goal_in_beacon
        self._new_task("waypoint", f"waypoint ({goal_in_beacon[0]:.3f}, {goal_in_beacon[1]:.3f}) in the beacon frame")

    def go_to_site(self, route: SiteRoute) -> None:
        self.route = route
        self._new_task("site", f"going to site {route.goal} over {len(route.route)} edge(s)")

    def recall(self) -> bool:
        """A navigator sends the robot back towards B's origin: taken (True) when it wanders on its own
        (an idle robot stands where it was put; a tour goes where its stops are)."""
        if self.mode != "auto" or self.config.behaviour != "wander":
            return False
        if self.monotonic() >= self.recalled_until:
            self.say("info", "recalled by the navigator: outside its beacon's area, driving back")
        self.recalled_until = self.monotonic() + RECALL_HOLD_S
        return True

    def change_frame(self, new_from_old: Pose2 | None) -> None:
        """The filter's frame B changed (a relocation, a handover): carry the waypoint into the new B
        (``new_from_old``: T_{B'B}); None: no way to, so a waypoint or trajectory under way stops."""
        if new_from_old is not None and self.goal_in_beacon is not None:
            x, y = new_from_old.apply(self.goal_in_beacon)
            self.goal_in_beacon = (float(x), float(y))
        if self.mode == "trajectory" or (new_from_old is None and self.mode == "waypoint"):
            self.stop("the beacon frame changed under the robot's goal")

    def follow(self, shape: str, size: float, direction: Literal["left", "right"], frame: str, here: Pose2 | None,
               beacon_in_global: Pose2 | None) -> None:
        """Plan the paper's ``shape`` from ``here`` (R in B), in B or G; CommandRefused saying why not."""
        frame = "global" if frame in ("global", "world") else "beacon"
        if here is None:
            raise CommandRefused("trajectory refused: not localized")
        if frame == "global":
            if beacon_in_global is None:
                raise CommandRefused("trajectory refused: no navigator announced the beacon's pose in G")
            start = beacon_in_global.compose(here)
        else:
            start = here
        try:
            path = plan(shape, size, start, frame=frame, direction=direction)
        except ConfigError as exc:
            raise CommandRefused(f"trajectory refused: {exc}") from None
        self.trajectory = TrajectoryRunner(path, limits=self.limits)
        self.trajectory_start = start
        self._new_task("trajectory", f"{shape} of {size} m in the {frame} frame")

    def manual_expired(self) -> bool:
        """Velocity commands stopped coming: the daemon controls at once rather than at the next tick."""
        return self.mode == "manual" and self.monotonic() > self.manual_until

    # --- one control tick -------------------------------------------------------------------------

    def control(self, here: Pose2 | None, fix_age: float | None, beacon_in_global: Pose2 | None = None,
                connected: bool = True, odom: Pose2 | None = None) -> Drive:
        """The drive now, given the pose of R in B (None: unknown), the last fix's age (s, None: never),
        whether the robot reaches its router (cut off for ``drive.cut_off_after`` it holds still: a
        waypoint, trajectory or goto-site stops; its own behaviour waits and drives on when the router
        is back) and its odometry pose (its own frame: what a goto-site drives on)."""
        now = self.monotonic()
        loc = self.config.localization
        limit = self.config.drive.cut_off_after
        if connected:
            if self.cut_since is not None:
                self.say("info", "the router is back")
            self.cut_since = None
        elif self.cut_since is None:
            self.cut_since = now
        cut_off = limit > 0 and self.cut_since is not None and now - self.cut_since > limit
        if cut_off and self.mode in ("waypoint", "trajectory", "site"):
            self.set_mode("stopped", f"cut off from its router for over {limit:g} s")
        if self.mode == "manual" and now > self.manual_until:
            self.set_mode("stopped", "velocity commands stopped")
        if self.mode in ("waypoint", "trajectory") and (fix_age is None or fix_age > loc.max_fix_age):
            self.set_mode("stopped", f"localization lost (no fix for {loc.max_fix_age:.1f} s)")
        never_fixed_for = now - self.started if fix_age is None else 0.0
        if self.mode == "auto" and cut_off:
            drive = Drive(0.0, 0.0, "cut off")  # holds still until the router is back (it resumes by itself)
        elif self.mode == "auto" and ((fix_age is not None and fix_age > loc.lost_after)
                                      or never_fixed_for > loc.lost_after):
            drive = Drive(0.0, 0.0, "lost")  # holds still until a fix comes back (it resumes by itself)
        elif self.mode == "auto":
            drive = self._behaviour(here, now)
        elif self.mode == "manual":
            drive = Drive(*self.manual, "manual")
        elif self.mode == "trajectory" and self.trajectory is not None:
            pose = here
            if here is not None and self.trajectory.path.frame == "global" and beacon_in_global is not None:
                pose = beacon_in_global.compose(here)
            drive = self.trajectory.step(pose, now)
            if self.trajectory.done:
                self.set_mode("stopped", "trajectory done", done=True)
                drive = STILL
        elif self.mode == "site" and self.route is not None and odom is not None:
            drive = Drive(*self.route.drive(odom, now), "site")
            for line in self.route.log:
                self.say("info", line)
            self.route.log.clear()
            if self.route.over:
                self.set_mode("stopped", f"goto-site {self.route.goal}: {self.route.why}", done=self.route.arrived)
                drive = STILL
        elif self.mode == "waypoint" and self.goal_in_beacon is not None and here is not None:
            drive = go_to(here, self.goal_in_beacon, self.config.goto)
            if drive.state == "arrived":
                self.set_mode("stopped", "waypoint reached", done=True)
        else:
            drive = STILL
        if drive.state != self.behaviour_state and self.mode == "auto":
            self.say("info", f"behaviour {self.behaviour_state or 'start'} -> {drive.state}")
        self.behaviour_state = drive.state
        v, w = self.limits.clamp(drive.v, drive.w)
        self.last_drive = Drive(v, w, drive.state)
        return self.last_drive

    def _behaviour(self, here: Pose2 | None, now: float) -> Drive:
        if now < self.recalled_until and here is not None:
            if math.hypot(here.x, here.y) > RECALL_NEAR_M:
                drive = go_to(here, (0.0, 0.0), self.config.goto)
                return Drive(drive.v, drive.w, "recalled")
            self.recalled_until = -1.0  # back near B's origin: its behaviour again
        if self.config.behaviour == "wander":
            return self.wander.step(here, now)
        if self.config.behaviour == "tour":
            drive = self.tour.step(here, now)
            if drive.state.startswith("at stop") and drive.state != self.behaviour_state:
                self.tour_arrivals.append(now)
            if self.tour.rounds > self.tour_rounds:  # every stop visited once more: a round's task done
                self.tour_rounds = self.tour.rounds
                self.task_reports.append(("tour", "done", ""))
            return drive
        return Drive(0.0, 0.0, "idle")

    def shown(self) -> str:
        """The mode as the robot shows it: its behaviour's state in ``auto``."""
        return self.mode if self.mode != "auto" else self.behaviour_state or "auto"
