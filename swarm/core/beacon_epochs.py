"""A beacon's epochs: each place a navigator projects it at, and when. Pure.

A mobile navigator's beacon frame B moves with it. Each place it projects the beacon at, and each
geometry it projects there, is an epoch (``Beacon.epoch``, counting up): the beacon is there from
``since`` and, once a relocation or a change of size is announced, until ``until``; between two
epochs it is dark (while the navigator drives, or while the projector switches images). An epoch
announced with a ``since`` ends any older one still open at that time. A fix is of
the epoch projected at its frame's capture time, a pose in B carries that epoch, and a navigator
converts it with that epoch's pose of B in G, never another's (docs/keys-and-messages.md,
"relocation"). The robot and the navigator keep the same history of the announcements.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, replace

from swarm.core.beacon import BeaconGeometry
from swarm.core.geometry import Pose2
from swarm.core.messages import Beacon

KEEP = 8  # epochs remembered: a pose of an older one is of no use to anyone any more


@dataclass(frozen=True)
class Epoch:
    """Epoch ``number`` of a beacon: B at ``beacon_in_global``, projected during [since, until)
    (ns since the Unix epoch; None: from the start, or until further notice), of ``geometry`` under
    a ceiling ``ceiling`` m above the floor (None: the robot's configured ones)."""

    number: int
    beacon_in_global: Pose2
    since: int | None = None
    until: int | None = None
    geometry: BeaconGeometry | None = None
    ceiling: float | None = None

    @staticmethod
    def of(msg: Beacon) -> Epoch:
        """The epoch a beacon announcement describes (ConfigError for a geometry that is no beacon's,
        ValueError for a pose that is not finite)."""
        return Epoch(msg.epoch, Pose2(*msg.pose), msg.since, msg.until, BeaconGeometry(msg.a, msg.b, msg.r),
                     msg.ceiling)

    def projected_at(self, t_ns: int) -> bool:
        return (self.since is None or t_ns >= self.since) and (self.until is None or t_ns < self.until)


class EpochHistory:
    """The last ``keep`` epochs announced for one beacon, by number."""

    def __init__(self, keep: int = KEEP) -> None:
        self.keep = keep
        self._epochs: OrderedDict[int, Epoch] = OrderedDict()

    def record(self, epoch: Epoch) -> bool:
        """Take an announcement; True when it told something new (a new epoch, or its end). An
        epoch older than every one kept is refused (False): its poses can no longer be converted."""
        known = self._epochs.get(epoch.number)
        if known == epoch:
            return False
        if known is None and len(self._epochs) >= self.keep and epoch.number < min(self._epochs):
            return False
        self._epochs[epoch.number] = epoch
        self._epochs = OrderedDict(sorted(self._epochs.items()))
        ends: int | None = None  # the earliest since of the newer epochs: an older one ends by then
        for n in reversed(list(self._epochs)):
            e = self._epochs[n]
            if ends is not None and (e.until is None or e.until > ends):
                self._epochs[n] = replace(e, until=max(ends, e.since if e.since is not None else ends))
            if e.since is not None:
                ends = e.since if ends is None else min(ends, e.since)
        while len(self._epochs) > self.keep:
            self._epochs.popitem(last=False)
        return True

    def get(self, number: int) -> Epoch | None:
        return self._epochs.get(number)

    @property
    def latest(self) -> Epoch | None:
        return next(reversed(self._epochs.values()), None)

    def __len__(self) -> int:
        return len(self._epochs)

    def at(self, t_ns: int) -> Epoch | None:
        """The epoch whose beacon was projected at ``t_ns``; None while it was dark (or unknown)."""
        for epoch in reversed(self._epochs.values()):
            if epoch.projected_at(t_ns):
                return epoch
        return None

    def transfer(self, old: int, new: int) -> Pose2 | None:
        """T_{B_new B_old}: a pose in epoch ``old``'s frame B, left-composed with it, is the same place
        in epoch ``new``'s frame; None when either epoch is not known."""
        a, b = self._epochs.get(old), self._epochs.get(new)
        if a is None or b is None:
            return None
        return b.beacon_in_global.inverse().compose(a.beacon_in_global)
