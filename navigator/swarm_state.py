"""The swarm's state as a navigator knows it. Pure: poses and liveliness events in, a snapshot out.

An entry is ``lost`` when its liveliness token went away (or never existed while poses stopped
coming for ``stale_after`` seconds); every entry carries the ``age`` of its pose at the moment
the snapshot is taken, so no pose is ever served as fresher than it is. A pose older than the
one held (by capture time, then by sequence number) never replaces it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from swarm.core.geometry import Pose2
from swarm.core.messages import RobotState, SwarmState


@dataclass(frozen=True)
class Entry:
    pose: Pose2 | None = None  # robot in G
    t_ns: int | None = None
    seq: int | None = None
    beacon: str | None = None
    alive: bool = False
    token_seen: bool = False
    fix_age: float = 0.0  # seconds since the robot's last fix, at t_ns


class SwarmStateTable:
    def __init__(self, *, stale_after: float = 3.0) -> None:
        self.stale_after = stale_after
        self.entries: dict[str, Entry] = {}

    def update_pose(self, robot_id: str, pose: Pose2, t_ns: int, seq: int, beacon: str, fix_age: float = 0.0) -> bool:
        """Record a global pose; False (ignored) if it is not newer than the one held."""
        old = self.entries.get(robot_id, Entry())
        if old.t_ns is not None and (t_ns, seq) <= (old.t_ns, old.seq or 0):
            return False
        self.entries[robot_id] = replace(old, pose=pose, t_ns=t_ns, seq=seq, beacon=beacon, fix_age=fix_age)
        return True

    def set_alive(self, robot_id: str, alive: bool) -> None:
        old = self.entries.get(robot_id, Entry())
        self.entries[robot_id] = replace(old, alive=alive, token_seen=old.token_seen or alive)

    def is_lost(self, entry: Entry, now_ns: int) -> bool:
        if entry.token_seen:
            return not entry.alive
        return entry.t_ns is None or (now_ns - entry.t_ns) * 1e-9 > self.stale_after

    def snapshot(self, now_ns: int, *, navigator: str, beacon: str, dropped: dict[str, int]) -> SwarmState:
        robots = {}
        for rid, e in sorted(self.entries.items()):
            robots[rid] = RobotState(
                x=e.pose.x if e.pose else None,
                y=e.pose.y if e.pose else None,
                theta=e.pose.theta if e.pose else None,
                t=e.t_ns,
                age=None if e.t_ns is None else max(0.0, (now_ns - e.t_ns) * 1e-9),
                lost=self.is_lost(e, now_ns),
                alive=e.alive,
                beacon=e.beacon,
                seq=e.seq,
                fix_age=None if e.t_ns is None else e.fix_age + max(0.0, (now_ns - e.t_ns) * 1e-9),
            )
        return SwarmState(t=now_ns, navigator=navigator, beacon=beacon, robots=robots, dropped=dropped)
