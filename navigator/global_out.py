"""Where a navigator's global poses go out: ``robot/{id}/pose/global``, one publisher per robot,
on a zenoh session of their own (docs/zenoh-facts.md: a put costs about 8x more on a session that
also holds a wildcard subscriber over the same keys, measured at 10,000 poses/s: 85 against
10 us). The other navigators' global poses are taken on that session too, so its own are not
(they are local to it)."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import zenoh

from swarm.core.keys import Keys
from swarm.core.runtime import msgpack_publisher


class GlobalPoses:
    def __init__(self, session: zenoh.Session, keys: Keys, *, owned: bool) -> None:
        self.session, self.keys, self.owned = session, keys, owned
        self._pubs: dict[str, zenoh.Publisher] = {}  # at most one per robot the table holds
        self._subs: list[zenoh.Subscriber] = []

    def put(self, robot_id: str, wire: bytes) -> None:
        pub = self._pubs.get(robot_id)
        if pub is None:
            pub = self._pubs[robot_id] = msgpack_publisher(self.session, self.keys.robot_pose_global(robot_id))
        pub.put(wire)

    def subscribe_foreign(self, handler: Callable[[zenoh.Sample], Any]) -> None:
        """The global poses of the other navigators (not this one's: local to this session)."""
        self._subs.append(self.session.declare_subscriber(self.keys.pattern("robot_pose_global"), handler,
                                                          allowed_origin=zenoh.Locality.REMOTE))

    def close(self) -> None:
        for sub in self._subs:
            sub.undeclare()
        for pub in self._pubs.values():
            pub.undeclare()
        self._subs.clear()
        self._pubs.clear()
        if self.owned:
            self.session.close()
