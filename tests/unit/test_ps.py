"""swarm.cli.ps.rows_from: one row per daemon from liveliness, statuses and supervisors, with its health."""

from __future__ import annotations

from swarm.cli.ps import rows_from
from swarm.core.host_messages import ChildStatus, HostStatus
from swarm.core.messages import Status


def status(role: str, id_: str, host: str = "room1", drops: int = 0) -> Status:
    return Status(t=1, id=id_, role=role, uptime=12.0, counters={"bad_input": drops}, mode="auto", host=host, pid=100)


def child(role: str, id_: str, state: str = "running", **kw: object) -> ChildStatus:
    return ChildStatus(name=f"{role} {id_}", role=role, id=id_, state=state, pid=200, uptime=5.0, **kw)  # type: ignore[arg-type]


def test_health_from_every_source() -> None:
    host = HostStatus(t=1, host="room1", pid=7, uptime=60.0, children=[
        child("robot", "r1"), child("robot", "r2", frozen=True), child("robot", "r3", state="failed", restarts=4,
                                                                       last_exit=3, log="/l/robot-r3.log"),
        child("robot", "r4", state="backoff", restarts=1, last_exit=-9), child("robot", "r5", state="exited",
                                                                              last_exit=0),
        child("robot", "r6"),
    ])
    alive = {("host", "room1"), ("robot", "r1"), ("robot", "r6"), ("navigator", "n1"), ("robot", "r9")}
    statuses = {("robot", "r1"): status("robot", "r1", drops=3),
                ("navigator", "n1"): status("navigator", "n1", "room2")}
    rows = {(r.role, r.id): r for r in rows_from(alive, statuses, [host])}
    assert rows[("host", "room1")].health == "ok" and rows[("host", "room1")].pid == 7
    r1 = rows[("robot", "r1")]
    assert (r1.health, r1.host, r1.pid, r1.drops, r1.restarts) == ("ok", "room1", 100, 3, 0)
    assert rows[("robot", "r2")].health == "frozen"
    r3 = rows[("robot", "r3")]
    assert r3.health == "crash-loop" and r3.restarts == 4 and any("exit code 3" in n for n in r3.notes)
    assert rows[("robot", "r4")].health == "restarting"
    assert rows[("robot", "r5")].health == "down"
    assert rows[("robot", "r6")].health == "unresponsive"  # a token, no status answer
    assert rows[("navigator", "n1")].health == "ok" and rows[("navigator", "n1")].host == "room2"
    assert rows[("robot", "r9")].health == "unresponsive" and rows[("robot", "r9")].host == "?"
    order = [(r.host, r.role) for r in rows_from(alive, statuses, [host])]
    assert order == sorted(order, key=lambda hr: (hr[0], ["host", "router", "sim", "navigator", "observer",
                                                          "robot"].index(hr[1])))


def test_nothing_answers() -> None:
    assert rows_from(set(), {}, []) == []
