"""System test: 300 light robots (a liveliness token and 10 Hz of beacon-frame poses each) through a
real router and a real `swarm navigator`: no pose lost, and every robot in `swarm/state` within 2 s."""

from __future__ import annotations

import threading
import time
from collections import Counter
from collections.abc import Callable

import msgpack
import pytest
import zenoh

from swarm.core.keys import Keys
from swarm.core.testing import SwarmProcess, free_port, open_client, wait_until

pytestmark = pytest.mark.system
KEYS = Keys()
ROBOTS = 300
SECONDS = 3.0


def test_300_robots_lose_nothing_and_are_all_in_the_state_within_2_s(spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint, name="router")
    spawn("navigator", "--id", "n1", "--connect", endpoint, "max_robots=400", name="navigator")
    ids = [f"s{i}" for i in range(ROBOTS)]
    out: Counter[str] = Counter()
    lock = threading.Lock()

    def on_global(s: zenoh.Sample) -> None:
        with lock:
            out[str(s.key_expr).split("/")[2]] += 1

    with open_client(endpoint) as session:
        session.declare_subscriber(KEYS.pattern("robot_pose_global"), on_global)
        pubs = [session.declare_publisher(KEYS.robot_pose_beacon(r), congestion_control=zenoh.CongestionControl.BLOCK)
                for r in ids]
        wait_until(lambda: pubs[0].matching_status.matching, 20.0, "the navigator subscribed")
        tokens = [session.liveliness().declare_token(KEYS.alive("robot", r)) for r in ids]
        sent: Counter[str] = Counter()
        start = time.monotonic()
        everyone_at: float | None = None
        n = 0
        while time.monotonic() - start < SECONDS:
            for r, pub in zip(ids, pubs):
                pub.put(msgpack.packb({"t": time.time_ns(), "beacon": "b1", "x": 0.5, "y": 0.25, "theta": 0.1,
                                       "q": 1.0, "seq": n + 1, "_v": 1}))
                sent[r] += 1
            n += 1
            if everyone_at is None:
                replies = [r.ok for r in session.get(KEYS.state(), timeout=2.0) if r.ok is not None]
                robots = msgpack.unpackb(replies[0].payload.to_bytes())["robots"] if replies else {}
                if set(ids) <= {rid for rid, e in robots.items() if e["x"] is not None}:
                    everyone_at = time.monotonic() - start
            # a round every 0.1 s: 10 Hz per robot (pacing the publishers, not synchronisation)
            time.sleep(max(0.0, start + 0.1 * n - time.monotonic()))
        assert everyone_at is not None and everyone_at <= 2.0, f"every robot in swarm/state after {everyone_at} s"
        wait_until(lambda: sum(out.values()) >= sum(sent.values()), 10.0, "every global pose")
        for t in tokens:
            t.undeclare()
    lost = {r: sent[r] - out[r] for r in ids if out[r] != sent[r]}
    assert not lost, f"poses lost (or doubled) per robot: {lost}"
