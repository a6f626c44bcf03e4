"""The simulator's lighting switched live over zenoh (a real `swarm sim` through a real router):
``sim/lighting?set=C5`` answers the new lighting and the robots' next frames show it."""

from __future__ import annotations

import json
import threading
from collections.abc import Callable

import numpy as np
import zenoh

from swarm.core.keys import Keys
from swarm.core.schema import decode
from swarm.core.sim_messages import CameraFrame
from swarm.core.testing import SwarmProcess, free_port, open_client, wait_until

KEYS = Keys()


def test_lighting_switches_live(spawn: Callable[..., SwarmProcess]) -> None:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    spawn("router", "--listen", endpoint)
    spawn("sim", "--robots", "1", "--connect", endpoint, "overhead.enabled=false", "scene.fixtures=true",
          "camera_hz=5", "start_radius=0")
    session = open_client(endpoint)
    means: list[tuple[int, float]] = []
    lock = threading.Lock()

    def on_frame(s: zenoh.Sample) -> None:
        m = decode(CameraFrame, s.payload.to_bytes(), str(s.key_expr))
        with lock:
            means.append((m.t, float(np.frombuffer(m.data, np.uint8).mean())))

    sub = session.declare_subscriber(KEYS.sim_camera("r1"), on_frame)
    try:
        wait_until(lambda: len(means) >= 2, 20.0, "frames under C1")
        with lock:
            lit = means[-1][1]

        def ask(selector: str) -> list[tuple[bool, str]]:
            out = []
            for r in session.get(selector, timeout=5.0):
                if r.ok is not None:
                    out.append((True, r.ok.payload.to_string()))
                elif r.err is not None:
                    out.append((False, r.err.payload.to_string()))
            return out

        (answer,) = ask(KEYS.sim_lighting() + "?format=json")
        assert answer[0] and json.loads(answer[1])["lighting"] == "C1"
        (answer,) = ask(KEYS.sim_lighting() + "?set=C5;format=json")
        assert answer[0] and json.loads(answer[1])["lighting"] == "C5"
        with lock:
            switched_at = means[-1][0]
        wait_until(lambda: any(t > switched_at and m < 0.8 * lit for t, m in means), 10.0,
                   "darker frames after lights off (C5)")
        (answer,) = ask(KEYS.sim_lighting() + "?set=C9")
        assert not answer[0] and "C1" in answer[1]
    finally:
        sub.undeclare()
        session.close()
