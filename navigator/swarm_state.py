"""The swarm's state as a navigator knows it. Pure: poses and liveliness events in, a snapshot out.

An entry is ``lost`` when its liveliness token went away (or never existed while poses stopped
coming for ``stale_after`` seconds); every entry carries the ``age`` of its pose at the moment
the snapshot is taken, so no pose is ever served as fresher than it is. A pose older than the
one held (by capture time, then by sequence number) does not replace it while the held one is
recent: that is a sample that arrived late. Once the held pose was received more than
``reset_after`` seconds ago, an older stamp is taken too: the robot restarted, or its clock was
stepped back, and its entry would freeze otherwise. (The navigator refuses stamps more than a
few seconds ahead of its own clock before they get here: one pose stamped 2^63-1 would freeze
the entry for good.)

With several navigators each robot is under the one whose beacon its poses are in: a robot seen
under another beacon is handed over (``hand_over``: dropped from this table, and its liveliness
ignored here until its poses come under this navigator's beacon again). The table holds this
navigator's robots only; the whole swarm is merged from every navigator's table when ``state``
is asked (navigator.state_merge).

Bounded: at most ``max_robots`` entries (a new id beyond is refused and counted), and an entry
lost for ``expire_after`` seconds is forgotten.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from swarm.core.geometry import Pose2
from swarm.core.messages import RobotState, SwarmState


@dataclass(frozen=True, slots=True)
class Entry:
    pose: Pose2 | None = None  # robot in G
    t_ns: int | None = None
    seq: int | None = None
    beacon: str | None = None
    alive: bool = False
    token_seen: bool = False
    fix_age: float = 0.0  # seconds since the robot's last fix, at t_ns
    received_ns: int | None = None  # our clock when the pose was taken (None: unknown)
    changed_ns: int | None = None  # our clock at the latest pose or liveliness change


class SwarmStateTable:
    def __init__(self, *, stale_after: float = 3.0, reset_after: float = 1.0, expire_after: float = 300.0,
                 max_robots: int = 1024) -> None:
        self.stale_after = stale_after
        self.reset_after = reset_after
        self.expire_after = expire_after
        self.max_robots = max_robots
        self.entries: dict[str, Entry] = {}
        self.elsewhere: set[str] = set()  # robots under another navigator's beacon
        self.refused = 0  # updates for a new robot while the table was full
        self.handed_over = 0

    def _entry(self, robot_id: str) -> Entry | None:
        """The robot's entry, a new one if there is room, None if the table is full."""
        old = self.entries.get(robot_id)
        if old is None and len(self.entries) >= self.max_robots:
            self.refused += 1
            return None
        return old or Entry()

    def update_pose(self, robot_id: str, pose: Pose2, t_ns: int, seq: int, beacon: str, fix_age: float = 0.0,
                    received_ns: int | None = None) -> bool:
        """Record a global pose received at ``received_ns`` (our clock); False (ignored) if it is not
        newer than a recent held one, or the table is full."""
        old = self._entry(robot_id)
        if old is None:
            return False
        if robot_id in self.elsewhere:  # back under this navigator's beacon
            self.elsewhere.discard(robot_id)
            old = Entry(alive=True, token_seen=True)  # it publishes: its token is there
        if old.t_ns is not None and (t_ns, seq) <= (old.t_ns, old.seq or 0):
            reset = (received_ns is not None and old.received_ns is not None
                     and (received_ns - old.received_ns) * 1e-9 > self.reset_after)
            if not reset:
                return False
        # a new Entry field by field: dataclasses.replace costs several times more (this runs per pose)
        self.entries[robot_id] = Entry(pose=pose, t_ns=t_ns, seq=seq, beacon=beacon, alive=old.alive,
                                       token_seen=old.token_seen, fix_age=fix_age, received_ns=received_ns,
                                       changed_ns=received_ns)
        return True

    def hand_over(self, robot_id: str) -> bool:
        """The robot's poses are in another navigator's beacon now: forget it here; True if it was held."""
        if robot_id in self.elsewhere:
            return False
        if len(self.elsewhere) < 4 * self.max_robots:  # bounded: beyond, its entry just stays lost here
            self.elsewhere.add(robot_id)
        held = self.entries.pop(robot_id, None) is not None
        self.handed_over += held
        return held

    def set_alive(self, robot_id: str, alive: bool, now_ns: int | None = None) -> None:
        if robot_id in self.elsewhere:
            return  # another navigator's robot
        old = self._entry(robot_id)
        if old is None:
            return
        self.entries[robot_id] = replace(old, alive=alive, token_seen=old.token_seen or alive,
                                         changed_ns=now_ns if now_ns is not None else old.changed_ns)

    def expire(self, now_ns: int) -> list[str]:
        """Forget the robots lost for longer than ``expire_after``; their ids."""
        gone = [rid for rid, e in self.entries.items()
                if self.is_lost(e, now_ns) and e.changed_ns is not None
                and (now_ns - e.changed_ns) * 1e-9 > self.expire_after]
        for rid in gone:
            del self.entries[rid]
        return gone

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
                navigator=navigator,
            )
        return SwarmState(t=now_ns, navigator=navigator, beacon=beacon, robots=robots, dropped=dropped)
