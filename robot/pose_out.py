"""Where a robot's beacon-frame poses go: the contract's key, and its beacon's own key.

Every pose is put on ``robot/{id}/pose/beacon`` (the contract: observers, recorders, neighbours read
it) and on ``robot/{id}/pose/beacon/{bid}``, the beacon it is in, which is all its navigator
subscribes to (``robot_pose_in``): a navigator is then sent only its own beacon's robots, and
several navigators share the load of a large swarm (docs/navigator.md, "Scale"). The first pose in
a new beacon also goes to the previous beacon's key, so the navigator the robot leaves hears of the
handover at once instead of waiting for the robot to go stale there.
"""

from __future__ import annotations

from collections import OrderedDict

import zenoh

from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon
from swarm.core.schema import encode

MAX_BEACON_PUBLISHERS = 8  # the beacons a robot keeps a publisher for (robot.localizer keeps as many)


class BeaconPoses:
    """The robot's pose publishers (declared on ``session``); ``close`` undeclares them."""

    def __init__(self, session: zenoh.Session, keys: Keys, robot_id: str) -> None:
        self.session, self.keys, self.robot_id = session, keys, robot_id
        self.contract = session.declare_publisher(keys.robot_pose_beacon(robot_id))
        self.by_beacon: OrderedDict[str, zenoh.Publisher] = OrderedDict()
        self.last_beacon: str | None = None
        self.farewells = 0  # first poses in a new beacon also sent to the one left

    def _publisher(self, beacon_id: str) -> zenoh.Publisher:
        pub = self.by_beacon.get(beacon_id)
        if pub is None:
            if len(self.by_beacon) >= MAX_BEACON_PUBLISHERS:
                self.by_beacon.popitem(last=False)[1].undeclare()
            pub = self.by_beacon[beacon_id] = self.session.declare_publisher(
                self.keys.robot_pose_in(self.robot_id, beacon_id))
        else:
            self.by_beacon.move_to_end(beacon_id)
        return pub

    def put(self, msg: PoseBeacon) -> None:
        payload = encode(msg)
        self.contract.put(payload)
        self._publisher(msg.beacon).put(payload)
        left = self.last_beacon
        if left is not None and left != msg.beacon:
            self._publisher(left).put(payload)  # "I am in another beacon now": its navigator hands me over
            self.farewells += 1
        self.last_beacon = msg.beacon

    def close(self) -> None:
        for pub in self.by_beacon.values():
            pub.undeclare()
        self.by_beacon.clear()
        self.contract.undeclare()
