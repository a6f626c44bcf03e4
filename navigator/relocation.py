"""A mobile navigator's relocations: serve, announce, go dark and drive, settle, project again. Pure.

The navigator serves its beacon at a plan's stop for the stop's dwell (with ``wait_tasks``: until
every robot it serves there has reported its task done; with ``leave_empty``: until the robots it
served there have all gone, to other beacons, for that many seconds; the dwell then a
time-out); then it announces the end of
the epoch ``notice`` seconds ahead (``Beacon.until``: the robots hold their pose on odometry from
then), turns the projector off at that time and drives to the next stop; there it stands still for
``settle`` seconds (its pose source averages its external fixes meanwhile), projects again and
announces the next epoch from that instant (``Beacon.since``). Time is the caller's (seconds, any
monotonic origin), so a test drives the phases with a fake clock.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from swarm.core.geometry import Pose2


class Phase(enum.Enum):
    SERVING = "serving"  # projecting, converting poses
    ANNOUNCED = "announced"  # still projecting; the epoch ends at ``until``
    MOVING = "moving"  # dark, driving to the next stop
    SETTLING = "settling"  # dark, standing at the stop while the pose estimate settles
    DONE = "done"  # the plan's last stop: serving there for good


@dataclass(frozen=True)
class Stop:
    """Where to project the beacon (B in G) and for how long (s) before moving on."""

    beacon_in_global: Pose2
    dwell: float


@dataclass(frozen=True)
class RelocationParams:
    notice: float = 1.0  # s between the announcement and the beacon going dark
    settle: float = 1.0  # s standing still at a stop before projecting again
    move_timeout: float = 120.0  # s of driving after which it settles where it is (and says so)
    loop: bool = False  # after the last stop's dwell, on to the first again
    wait_tasks: bool = False  # leave a stop once the robots served there report their tasks done
    # s: leave a stop once it served robots there and then served none for this long (0: never)
    leave_empty: float = 0.0


@dataclass(frozen=True)
class Change:
    """What a step asks of the daemon: ``announce_until`` (the epoch ends then), ``go_dark``
    (projector off, drive to ``goal``), ``settle`` (stop the wheels), ``project`` (projector on,
    a new epoch from now)."""

    kind: str  # "announce", "dark", "settle", "project"
    goal: Stop | None = None
    timed_out: bool = False
    # an announcement before the dwell: "tasks" (the robots served there reported their tasks done),
    # "empty" (the robots served there have gone), "" (the dwell is over)
    early: str = ""

    @property
    def tasks_done(self) -> bool:
        return self.early == "tasks"

    @property
    def why(self) -> str:
        """Why the stop ends early, for the log."""
        return {"tasks": "every robot served here reported its task done",
                "empty": "the robots served here have gone"}.get(self.early, "its dwell is over")


class Relocation:
    """The phases over a plan of stops; ``step(now, arrived)`` gives at most one change per call."""

    def __init__(self, stops: list[Stop], params: RelocationParams, now: float, wrap_to: int = 0) -> None:
        """``wrap_to``: the stop a looping plan goes on to after its last (1: the first is only where
        the navigator stood when it took the plan)."""
        self.stops = stops
        self.wrap_to = wrap_to
        self.params = params
        self.index = 0  # the stop served (or driven to)
        self.phase = Phase.DONE if len(stops) < 2 else Phase.SERVING
        self.since = now  # when the current phase began
        self.until = 0.0  # while ANNOUNCED: when the beacon goes dark
        self.served_here = False  # while SERVING: it served a robot since the stop began
        self.empty_since: float | None = None  # while SERVING: since when it serves none (after serving some)

    @property
    def goal(self) -> Stop | None:
        """The stop being driven to (MOVING), else None."""
        return self.stops[self.index] if self.phase is Phase.MOVING else None

    @property
    def projecting(self) -> bool:
        return self.phase in (Phase.SERVING, Phase.ANNOUNCED, Phase.DONE)

    def _enter(self, phase: Phase, now: float) -> None:
        self.phase, self.since = phase, now
        self.served_here, self.empty_since = False, None

    def _emptied(self, now: float, served: int | None) -> bool:
        """With ``leave_empty``: the robots served at this stop have all been gone that long."""
        if self.params.leave_empty <= 0 or served is None:
            return False
        if served > 0:
            self.served_here, self.empty_since = True, None
        elif self.served_here and self.empty_since is None:
            self.empty_since = now
        return self.empty_since is not None and now - self.empty_since >= self.params.leave_empty

    def step(self, now: float, arrived: bool = False, tasks_done: bool = False,
             served: int | None = None) -> Change | None:
        """``arrived``: at the stop driven to; ``tasks_done``: every robot served here reported its
        task done (counts only with ``wait_tasks``); ``served``: how many robots it serves now
        (counts only with ``leave_empty``; None: not known)."""
        p = self.params
        if self.phase is Phase.SERVING:
            done = p.wait_tasks and tasks_done
            emptied = self._emptied(now, served) and not done
            if now - self.since >= self.stops[self.index].dwell or done or emptied:
                self._enter(Phase.ANNOUNCED, now)
                self.until = now + p.notice
                return Change("announce", early="tasks" if done else "empty" if emptied else "")
        if self.phase is Phase.ANNOUNCED and now >= self.until:
            self.index = self.index + 1 if self.index + 1 < len(self.stops) else self.wrap_to
            self._enter(Phase.MOVING, now)
            return Change("dark", goal=self.stops[self.index])
        if self.phase is Phase.MOVING:
            timed_out = now - self.since >= p.move_timeout
            if arrived or timed_out:
                self._enter(Phase.SETTLING, now)
                return Change("settle", timed_out=timed_out and not arrived)
        if self.phase is Phase.SETTLING and now - self.since >= p.settle:
            last = self.index == len(self.stops) - 1 and not p.loop
            self._enter(Phase.DONE if last else Phase.SERVING, now)
            return Change("project")
        return None
