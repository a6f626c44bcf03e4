"""System test of faults against one running `swarm up` (3 robots, serial motors, the observer):
`swarm ps` over zenoh; a frozen robot (SIGSTOP) detected by its lease and reported, then back;
SIGKILL of the navigator (its state back within 1 s of its restart, every entry with a truthful
age), of the observer (tracks again) and of the router under load (every client back within 1 s
of the router's restart). Each case bounded; they share the swarm and run in file order."""

from __future__ import annotations

import json
import math
import os
import signal
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
import zenoh

from swarm.core.keys import Keys
from swarm.core.messages import PoseGlobal, SwarmState, Track
from swarm.core.testing import (
    SampleRecorder,
    SwarmProcess,
    free_port,
    get_one,
    listening,
    open_client,
    swarm_cli,
    wait_until,
)

pytestmark = pytest.mark.system
KEYS = Keys()
ROBOTS = ("r1", "r2", "r3")


@pytest.fixture(scope="module")
def lab(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    tmp = tmp_path_factory.mktemp("faults")
    port = free_port()
    endpoint = f"tcp/127.0.0.1:{port}"
    up = SwarmProcess(["up", "--listen", endpoint, "--robots", str(len(ROBOTS)), "--http", "off", "--explorer", "none",
                       "--log-dir", str(tmp / "logs"), "--quiet"], tmp / "up.log")
    session = open_client(endpoint)
    lab = {"up": up, "endpoint": endpoint, "port": port, "session": session, "logs": tmp / "logs"}
    try:
        wait_until(lambda: all_fresh(state(session)), 60.0, "every robot in swarm/state with a fresh pose")
        yield lab
    finally:
        session.close()
        code = up.stop(timeout=15.0)
        print(up.output()[-3000:])
        assert code == 0, "swarm up did not stop cleanly after the faults"


def state(session: zenoh.Session) -> SwarmState | None:
    return get_one(session, SwarmState, KEYS.state())


def all_fresh(st: SwarmState | None, max_age: float = 0.5) -> bool:
    return st is not None and all(
        rid in st.robots and st.robots[rid].age is not None and st.robots[rid].age < max_age  # type: ignore[operator]
        and st.robots[rid].alive for rid in ROBOTS)


def ps(lab: dict[str, Any]) -> dict[tuple[str, str], dict[str, Any]]:
    out = swarm_cli("ps", "--connect", lab["endpoint"], "--json", "--timeout", "0.7")
    assert out.returncode == 0, out.stderr
    rows = [json.loads(line) for line in out.stdout.splitlines()]
    return {(r["role"], r["id"]): r for r in rows}


def check_ages(st: SwarmState) -> None:
    """No stale pose served as fresh: each entry's age is the time since its capture, when served."""
    for rid, r in st.robots.items():
        if r.t is not None:
            assert r.age is not None, rid
            assert abs((st.t - r.t) * 1e-9 - r.age) < 0.05, (rid, r)


def test_ps_shows_every_daemon_with_its_host_pid_and_health(lab: dict[str, Any]) -> None:
    rows = wait_until(lambda: (lambda r: r if all(v["health"] == "ok" for v in r.values()) and len(r) >= 8 else None)(
        ps(lab)), 15.0, "every daemon ok in swarm ps")
    expected = {("router", "main"), ("sim", "sim"), ("navigator", "n1"), ("observer", "o1"),
                *(("robot", rid) for rid in ROBOTS)}
    assert expected <= set(rows), rows
    hosts = [k for k in rows if k[0] == "host"]
    assert len(hosts) == 1
    for key in expected:
        row = rows[key]
        assert row["host"] == hosts[0][1] and row["restarts"] == 0 and row["uptime"] > 0
        os.kill(row["pid"], 0)  # a real process of this machine


def test_frozen_robot_is_detected_by_its_lease_and_reported(lab: dict[str, Any]) -> None:
    pid = ps(lab)[("robot", "r1")]["pid"]
    os.kill(pid, signal.SIGSTOP)
    stopped_at = time.monotonic()
    try:
        wait_until(lambda: ps(lab)[("robot", "r1")]["health"] == "frozen", 10.0, "r1 reported frozen by swarm ps")
        detected = time.monotonic() - stopped_at
        print(f"frozen robot detected after {detected:.1f} s (lease 3 s)")
        log = Path(lab["logs"]) / "supervisor.log"
        wait_until(lambda: log.exists() and f"(pid {pid}) is frozen" in log.read_text(), 2.0,
                   "the supervisor's report in supervisor.log")
        st = state(lab["session"])
        assert st is not None and st.robots["r1"].alive is False  # the navigator saw its token go too
        check_ages(st)
        assert ps(lab)[("robot", "r2")]["health"] == "ok"
    finally:
        os.kill(pid, signal.SIGCONT)
    wait_until(lambda: ps(lab)[("robot", "r1")]["health"] == "ok", 15.0, "r1 ok again after SIGCONT")
    wait_until(lambda: all_fresh(state(lab["session"])), 15.0, "r1's poses fresh again")
    assert ps(lab)[("robot", "r1")]["pid"] == pid  # not restarted: a debugger may have stopped it


def test_sigkilled_navigator_serves_its_state_within_1s_of_restart(lab: dict[str, Any]) -> None:
    session = lab["session"]
    old = ps(lab)[("navigator", "n1")]
    served: list[SwarmState] = []
    os.kill(old["pid"], signal.SIGKILL)
    # the supervisor restarts it after its backoff; from its first answer, the state must be whole within 1 s
    first = wait_until(lambda: (lambda s: s if s is not None else None)(state(session)) if not served else served[0],
                       10.0, "the restarted navigator answering")
    answered_at = time.monotonic()
    served.append(first)
    while not all_fresh(served[-1]) and time.monotonic() - answered_at < 3.0:
        st = state(session)
        if st is not None:
            served.append(st)
    took = time.monotonic() - answered_at
    print(f"navigator state whole {took * 1000:.0f} ms after its first answer")
    assert all_fresh(served[-1]), served[-1]
    assert took < 1.0
    for st in served:
        check_ages(st)
    row = ps(lab)[("navigator", "n1")]
    assert row["pid"] != old["pid"] and row["restarts"] == 1


def test_sigkilled_observer_is_restarted_and_tracks_again(lab: dict[str, Any]) -> None:
    session = lab["session"]
    old = ps(lab)[("observer", "o1")]
    os.kill(old["pid"], signal.SIGKILL)
    wait_until(lambda: ps(lab)[("observer", "o1")]["pid"] not in (None, old["pid"]), 10.0, "a new observer")
    with SampleRecorder(session, KEYS.pattern("observer_track"), Track, keys=KEYS) as tracks:
        wait_until(lambda: set(ROBOTS) <= tracks.ids(), 20.0, "every robot tracked by the restarted observer")
    assert ps(lab)[("observer", "o1")]["restarts"] == 1


def test_sigkilled_router_under_load_every_client_back_within_1s(lab: dict[str, Any]) -> None:
    session = lab["session"]
    old = ps(lab)[("router", "main")]
    poses = SampleRecorder(session, KEYS.pattern("robot_pose_global"), PoseGlobal, keys=KEYS)

    def last_received() -> dict[str, float]:
        return {r.id: r.received for r in poses.snapshot()}

    try:
        wait_until(lambda: set(ROBOTS) <= set(last_received()), 10.0, "global poses flowing")
        log = Path(lab["logs"]) / "supervisor.log"
        frozen_before = log.read_text().count("is frozen") if log.exists() else 0
        os.kill(old["pid"], signal.SIGKILL)
        killed_at = time.monotonic()
        wait_until(lambda: not listening(lab["port"]), 2.0, "the router gone", interval=0.01)
        wait_until(lambda: listening(lab["port"]), 10.0, "the router restarted by the supervisor", interval=0.01)
        back_at = time.monotonic()
        # every robot's pose through the navigator to this client again: robots, navigator and
        # this session all reconnected
        wait_until(lambda: all(last_received().get(rid, 0) > back_at for rid in ROBOTS), 5.0,
                   "poses again from every robot")
        took = max(min(r.received for r in poses.snapshot() if r.id == rid and r.received > back_at)
                   for rid in ROBOTS) - back_at
        print(f"router restarted {back_at - killed_at:.2f} s after SIGKILL; every robot's pose back "
              f"{took * 1000:.0f} ms after it listened again")
        assert took < 1.0
    finally:
        poses.close()
    row = wait_until(lambda: ps(lab).get(("router", "main")), 5.0, "the router in swarm ps")
    assert row["pid"] != old["pid"] and row["restarts"] == 1
    st = wait_until(lambda: (lambda s: s if all_fresh(s) else None)(state(session)), 10.0, "the state whole")
    # every token vanished with the router: that is not every daemon freezing
    assert log.read_text().count("is frozen") == frozen_before, log.read_text()
    check_ages(st)
    assert not math.isnan(st.robots["r1"].x or 0.0)
