"""Where a navigator's global poses go out: ``robot/{id}/pose/global``, one publisher per robot,
on a zenoh session of their own (docs/zenoh-facts.md: a put costs about 8x more on a session that
also holds a wildcard subscriber over the same keys, measured at 10,000 poses/s: 85 against
10 us: a consumer of the swarm's poses, such as the recorder, may well hold one)."""

from __future__ import annotations

import zenoh

from swarm.core.keys import Keys
from swarm.core.runtime import msgpack_publisher


class GlobalPoses:
    def __init__(self, session: zenoh.Session, keys: Keys, *, owned: bool) -> None:
        self.session, self.keys, self.owned = session, keys, owned
        self._pubs: dict[str, zenoh.Publisher] = {}  # at most one per robot the table holds

    def put(self, robot_id: str, wire: bytes) -> None:
        pub = self._pubs.get(robot_id)
        if pub is None:
            pub = self._pubs[robot_id] = msgpack_publisher(self.session, self.keys.robot_pose_global(robot_id))
        pub.put(wire)

    def close(self) -> None:
        for pub in self._pubs.values():
            pub.undeclare()
        self._pubs.clear()
        if self.owned:
            self.session.close()
