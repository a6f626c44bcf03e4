"""Integration test: a real navigator process, fed malformed payloads on its subscriptions over a
real zenoh router, keeps serving correct state and counts every payload it dropped."""

from __future__ import annotations

import math
import time
from collections.abc import Callable

import msgpack
import numpy as np
import zenoh

from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.messages import MSGPACK, PoseBeacon
from swarm.core.schema import encode, to_map
from swarm.core.testing import SwarmProcess, free_port, get_json, open_client, wait_until

KEYS = Keys()
BEACON_IN_GLOBAL = Pose2(1.5, 1.5, 0.5236)  # NavigatorConfig's default


def pose_msg(t: int, x: float, y: float, theta: float, seq: int) -> PoseBeacon:
    return PoseBeacon(t=t, beacon="b1", x=x, y=y, theta=theta, q=0.9, seq=seq)


def bad_payloads(rng: np.random.Generator) -> list[bytes]:
    good = to_map(pose_msg(time.time_ns(), 0.1, 0.2, 0.3, 1))
    out = [rng.integers(0, 256, size=int(rng.integers(1, 64)), dtype=np.uint8).tobytes() for _ in range(20)]
    for field, value in [("x", "a"), ("x", math.nan), ("theta", math.inf), ("y", -math.inf), ("seq", 1.5),
                         ("x", 1.7e308), ("y", -1e5),
                         ("t", True), ("q", 7.0), ("beacon", 42), ("_v", 99)]:
        out.append(msgpack.packb({**good, field: value}))
    missing = dict(good)
    del missing["x"]
    out.append(msgpack.packb(missing))
    out.append(msgpack.packb([1, 2, 3]))
    out.append(msgpack.packb({**good, "pad": b"\0" * 70_000}))  # oversized
    return out


def test_navigator_survives_and_counts_malformed_poses(spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    navigator = spawn("navigator", "--id", "n1", "--connect", endpoint)
    try:
        wait_until(lambda: get_json(session, f"{KEYS.navigator_status('n1')}?format=json"), 20.0, "navigator up")
        t0 = time.time_ns()
        # BLOCK: a put's default congestion control drops samples when the link is busy, and this
        # test counts every one of them
        pub = session.declare_publisher(KEYS.robot_pose_beacon("ra"), encoding=zenoh.Encoding(MSGPACK),
                                        congestion_control=zenoh.CongestionControl.BLOCK)
        pub.put(encode(pose_msg(t0, 0.2, -0.1, 0.4, 1)))
        bad = bad_payloads(np.random.default_rng(7))
        for payload in bad:
            pub.put(payload)
        session.put("swarm/robot/not.an.id/pose/beacon", encode(pose_msg(t0, 0.0, 0.0, 0.0, 1)),
                    encoding=zenoh.Encoding(MSGPACK), congestion_control=zenoh.CongestionControl.BLOCK)
        expected_drops = len(bad) + 1
        pub.put(encode(pose_msg(t0 + 1000, 0.3, 0.05, -2.0, 2)))
        pub.put(encode(pose_msg(t0 + 500, 9.0, 9.0, 0.0, 9)))

        def state() -> dict:
            replies = get_json(session, f"{KEYS.state()}?format=json")
            return replies[0] if replies else {}

        def converged() -> bool:
            s = state()
            return s.get("robots", {}).get("ra", {}).get("seq") == 2 and sum(s["dropped"].values()) >= expected_drops

        wait_until(converged, 10.0, "the valid pose converted and every bad payload counted")
        s = state()
        assert sum(s["dropped"].values()) == expected_drops, s["dropped"]
        entry = s["robots"]["ra"]
        want = BEACON_IN_GLOBAL.compose(Pose2(0.3, 0.05, -2.0))  # the older pose (t0 + 500) did not replace it
        assert math.isclose(entry["x"], want.x, abs_tol=1e-9) and math.isclose(entry["y"], want.y, abs_tol=1e-9)
        assert math.isclose(entry["theta"], want.theta, abs_tol=1e-9)
        assert entry["t"] == t0 + 1000
        assert navigator.proc.poll() is None
        status = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")[0]
        assert status["counters"]["bad_input"] == expected_drops
        pub.undeclare()
    finally:
        session.close()


def test_one_robot_flooding_cannot_push_out_the_others(spawn: Callable[..., SwarmProcess]) -> None:
    """Robot rf floods its own key; every pose of r1..r3 is still converted (the navigator queues per
    robot), and a pose stamped 2^63-1 is refused and counted instead of freezing r4's entry."""
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    spawn("navigator", "--id", "n1", "--connect", endpoint)
    got: dict[str, list[int]] = {r: [] for r in ("r1", "r2", "r3")}
    subs = [session.declare_subscriber(KEYS.robot_pose_global(r), lambda s, r=r: got[r].append(
        int(msgpack.unpackb(s.payload.to_bytes())["seq"]))) for r in got]
    try:
        wait_until(lambda: get_json(session, f"{KEYS.navigator_status('n1')}?format=json"), 20.0, "navigator up")
        block = {"encoding": zenoh.Encoding(MSGPACK), "congestion_control": zenoh.CongestionControl.BLOCK}
        pubs = {r: session.declare_publisher(KEYS.robot_pose_beacon(r), **block) for r in (*got, "r4")}
        flood = session.declare_publisher(KEYS.robot_pose_beacon("rf"), encoding=zenoh.Encoding(MSGPACK))
        t0 = time.time_ns()
        n = 0
        for seq in range(1, 21):
            for _ in range(500):
                n += 1
                flood.put(encode(pose_msg(t0 + n, 0.1, 0.1, 0.0, n)))
            for r, pub in pubs.items():
                if r != "r4":
                    pub.put(encode(pose_msg(t0 + n, 0.2, 0.1, 0.0, seq)))
        pubs["r4"].put(encode(pose_msg(2**63 - 1, 0.2, 0.2, 0.0, 1)))
        pubs["r4"].put(encode(pose_msg(time.time_ns(), 0.3, 0.2, 0.0, 2)))
        wait_until(lambda: all(len(v) == 20 for v in got.values()), 20.0, "every pose of r1..r3 converted")
        assert all(v == list(range(1, 21)) for v in got.values()), got

        def r4() -> dict:
            replies = get_json(session, f"{KEYS.state()}?format=json")
            return replies[0]["robots"].get("r4", {}) if replies else {}

        wait_until(lambda: r4().get("seq") == 2, 10.0, "r4's pose after the one from the future")
        status = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")[0]
        assert status["counters"]["bad_input"] == 1
    finally:
        for sub in subs:
            sub.undeclare()
        session.close()
