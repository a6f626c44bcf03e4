"""Integration test: a real navigator answers ``state?robots=...`` and ``state?within=...`` with that
part of the swarm, and a bad ask with an error reply that says why (counted as bad input); it
recalls the robots it serves outside its beacon's effective area."""

from __future__ import annotations

import time
from collections.abc import Callable

import zenoh

from swarm.core.geometry import Pose2
from swarm.core.keys import Keys
from swarm.core.messages import MSGPACK, PoseBeacon, Recall
from swarm.core.schema import encode
from swarm.core.testing import SampleRecorder, SwarmProcess, free_port, get_json, open_client, wait_until

KEYS = Keys()
BEACON_IN_GLOBAL = Pose2(1.5, 1.5, 0.5236)  # NavigatorConfig's default


def test_a_part_of_the_state_by_ids_or_region(spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    spawn("navigator", "--id", "n1", "--connect", endpoint)
    try:
        wait_until(lambda: get_json(session, f"{KEYS.navigator_status('n1')}?format=json"), 20.0, "navigator up")
        places = {"ra": Pose2(0.0, 0.0, 0.0), "rb": Pose2(1.0, 0.0, 0.0), "rc": Pose2(0.0, 1.0, 0.0)}  # in B
        for rid, p in places.items():
            pub = session.declare_publisher(KEYS.robot_pose_beacon(rid), encoding=zenoh.Encoding(MSGPACK),
                                            congestion_control=zenoh.CongestionControl.BLOCK)
            pub.put(encode(PoseBeacon(t=time.time_ns(), beacon="b1", x=p.x, y=p.y, theta=p.theta, q=0.9, seq=1)))

        def robots(selector: str) -> set[str]:
            answers = get_json(session, selector)
            return set(answers[0]["robots"]) if answers else set()

        wait_until(lambda: robots(f"{KEYS.state()}?format=json") == set(places), 10.0, "all three in state")
        assert robots(f"{KEYS.state()}?format=json;robots=ra,rc") == {"ra", "rc"}
        ra = BEACON_IN_GLOBAL.compose(places["ra"])
        box = f"{ra.x - 0.1},{ra.y - 0.1},{ra.x + 0.1},{ra.y + 0.1}"
        assert robots(f"{KEYS.state()}?format=json;within={box}") == {"ra"}
        errors = [r.err.payload.to_string() for r in session.get(f"{KEYS.state()}?within=1,2", timeout=2.0)
                  if r.err is not None]
        assert errors and "x0,y0,x1,y1" in errors[0]
        status = get_json(session, f"{KEYS.navigator_status('n1')}?format=json")
        assert status[0]["counters"]["bad_input"] == 1
    finally:
        session.close()


def test_robots_outside_the_beacons_area_are_recalled_and_those_inside_are_not(
        spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    session = open_client(endpoint)
    spawn("navigator", "--id", "n1", "--connect", endpoint, "announce_period=0.2")
    tokens = [session.liveliness().declare_token(KEYS.alive("robot", rid)) for rid in ("rin", "rout")]
    with SampleRecorder(session, KEYS.navigator_recall("n1"), Recall) as recalls:
        try:
            wait_until(lambda: get_json(session, f"{KEYS.navigator_status('n1')}?format=json"), 20.0,
                       "navigator up")
            places = {"rin": Pose2(0.2, 0.1, 0.0), "rout": Pose2(2.5, 0.0, 0.0)}  # in B: the area is ~1 m across

            def named() -> list[str] | None:
                for rid, p in places.items():
                    session.put(KEYS.robot_pose_beacon(rid), encode(PoseBeacon(
                        t=time.time_ns(), beacon="b1", x=p.x, y=p.y, theta=0.0, q=0.9, seq=time.monotonic_ns())))
                return next((r.value.robots for r in recalls.snapshot()), None)

            assert wait_until(named, 10.0, "a recall from n1") == ["rout"]
            assert all(r.value.beacon == "b1" and r.value.epoch == 0 for r in recalls.snapshot())
        finally:
            for token in tokens:
                token.undeclare()
            session.close()
