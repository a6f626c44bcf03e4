"""Integration test: a robot's poses on the contract's key and on its beacon's (robot.pose_out), and
navigators that take only their own beacon's (``pose_key: beacon``) while each one's ``state``
answer is still the whole swarm, merged from every navigator's part (a real router, two real
navigators, the test's own sessions as robots)."""

from __future__ import annotations

import threading
import time
from collections.abc import Callable

from robot.pose_out import BeaconPoses
from swarm.core.keys import Keys
from swarm.core.messages import PoseBeacon
from swarm.core.schema import decode, encode
from swarm.core.testing import SwarmProcess, free_port, get_json, open_client, wait_until

KEYS = Keys()


def pose(beacon: str, seq: int) -> PoseBeacon:
    return PoseBeacon(t=time.time_ns(), beacon=beacon, x=0.2, y=0.1, theta=0.0, q=0.9, seq=seq)


def test_a_robot_puts_each_pose_on_both_keys_and_says_farewell_to_the_beacon_it_leaves(
        spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    watcher, robot = open_client(endpoint), open_client(endpoint)
    got: list[tuple[str, str]] = []
    lock = threading.Lock()

    def on(sample: object) -> None:
        key = str(sample.key_expr)  # type: ignore[attr-defined]
        msg = decode(PoseBeacon, sample.payload.to_bytes(), key)  # type: ignore[attr-defined]
        with lock:
            got.append((key.removeprefix("swarm/robot/r1/pose/"), msg.beacon))

    sub = watcher.declare_subscriber("swarm/robot/r1/pose/**", on)
    out = BeaconPoses(robot, KEYS, "r1")
    try:
        wait_until(lambda: out.contract.matching_status.matching, 10.0, "the watcher subscribed")
        for seq, beacon in enumerate(["b1", "b1", "b2", "b2"], start=1):
            out.put(pose(beacon, seq))
        wait_until(lambda: len(got) >= 9, 10.0, "every put received")
        with lock:
            keys = sorted(got)
        assert keys == sorted([("beacon", "b1"), ("beacon", "b1"), ("beacon", "b2"), ("beacon", "b2"),
                               ("beacon/b1", "b1"), ("beacon/b1", "b1"), ("beacon/b1", "b2"),  # the farewell
                               ("beacon/b2", "b2"), ("beacon/b2", "b2")])
        assert out.farewells == 1
    finally:
        out.close()
        sub.undeclare()
        watcher.close()
        robot.close()


def test_navigators_with_their_own_beacons_key_share_the_swarm_and_each_answers_it_whole(
        spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    for n, x in (("1", 1.5), ("2", 4.5)):
        spawn("navigator", "--id", f"n{n}", "--beacon-id", f"b{n}", "--connect", endpoint, "pose_key=beacon",
              f"beacon_pose=[{x},1.5,0.0]")
    contract_only = session.declare_publisher(KEYS.robot_pose_beacon("r9"))
    robots = {rid: BeaconPoses(session, KEYS, rid) for rid in ("r1", "r2")}
    seq = [0]

    def whole(navigator: str) -> dict:
        seq[0] += 1
        robots["r1"].put(pose("b1", seq[0]))
        robots["r2"].put(pose("b2", seq[0]))
        contract_only.put(encode(pose("b1", seq[0])))  # a robot that publishes the contract's key alone
        states = [s for s in get_json(session, f"{KEYS.state()}?format=json", every=True)
                  if s["navigator"] == navigator]
        return states[0]["robots"] if states else {}

    try:
        for navigator in ("n1", "n2"):
            robots_seen = wait_until(lambda n=navigator: (r := whole(n)) and {"r1", "r2"} <= set(r) and r, 20.0,
                                     f"{navigator}'s state with both navigators' robots")
            assert robots_seen["r1"]["navigator"] == "n1" and robots_seen["r2"]["navigator"] == "n2"
            assert abs(robots_seen["r2"]["x"] - 4.7) < 1e-6  # converted by n2 with b2's pose
            assert "r9" not in robots_seen  # no navigator subscribed to the contract's key: not seen
        # r1 hands over to b2: its farewell on b1's key tells n1 at once, and the state lists it once, n2's
        seq[0] += 1
        robots["r1"].put(pose("b2", seq[0]))

        def moved() -> dict:
            seq[0] += 1
            robots["r1"].put(pose("b2", seq[0]))
            states = get_json(session, f"{KEYS.state()}?format=json")
            return states[0]["robots"] if states else {}

        after = wait_until(lambda: (r := moved()) and r.get("r1", {}).get("navigator") == "n2" and r, 10.0,
                           "r1 under n2")
        assert list(after).count("r1") == 1 and not after["r1"]["lost"]
        n1 = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")[0]
        assert n1["counters"]["handed_over"] == 1
    finally:
        for out in robots.values():
            out.close()
        contract_only.undeclare()
        session.close()
