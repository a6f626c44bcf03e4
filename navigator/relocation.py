"""A mobile navigator's relocations: serve, announce, go dark and drive, settle, project again. Pure.

The navigator serves its beacon at a plan's stop for the stop's dwell (with ``wait_tasks``: until
every robot it serves there has reported its task done, the dwell then a time-out); then it announces the end of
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


@dataclass(frozen=True)
class Change:
    """What a step asks of the daemon: ``announce_until`` (the epoch ends then), ``go_dark``
    (projector off, drive to ``goal``), ``settle`` (stop the wheels), ``project`` (projector on,
    a new epoch from now)."""

    kind: str  # "announce", "dark", "settle", "project"
    goal: Stop | None = None
    timed_out: bool = False
    tasks_done: bool = False  # an announcement because the robots' tasks are done, before the dwell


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

    @property
    def goal(self) -> Stop | None:
        """The stop being driven to (MOVING), else None."""
        return self.stops[self.index] if self.phase is Phase.MOVING else None

    @property
    def projecting(self) -> bool:
        return self.phase in (Phase.SERVING, Phase.ANNOUNCED, Phase.DONE)

    def _enter(self, phase: Phase, now: float) -> None:
        self.phase, self.since = phase, now

    def step(self, now: float, arrived: bool = False, tasks_done: bool = False) -> Change | None:
        """``arrived``: at the stop driven to; ``tasks_done``: every robot served here reported its
        task done (counts only with ``wait_tasks``)."""
        p = self.params
        if self.phase is Phase.SERVING and (now - self.since >= self.stops[self.index].dwell
                                            or (p.wait_tasks and tasks_done)):
            self._enter(Phase.ANNOUNCED, now)
            self.until = now + p.notice
            return Change("announce", tasks_done=p.wait_tasks and tasks_done)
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
