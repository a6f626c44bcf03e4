"""swarm.core.daemon on a real zenoh session (a peer on loopback, alone): what every daemon gets from the
shell. Status with host, pid and uptime on the injected clock; the token last; all undone in reverse."""

from __future__ import annotations

import logging
import os
import threading
import time
from collections.abc import Iterator
from typing import Any

import pytest
import zenoh

from swarm.cli import inspect_ls
from swarm.core.daemon import Daemon
from swarm.core.keys import Keys
from swarm.core.messages import Status
from swarm.core.runtime import BadInput, host_name
from swarm.core.testing import FakeClock, get_one, loopback_config, open_config, wait_until

KEYS = Keys()
LOG = logging.getLogger("test.shell")


class Probe(Daemon):
    role = "sim"

    def __init__(self, session: zenoh.Session, clock: FakeClock, fail: bool = False) -> None:
        super().__init__(session=session, keys=KEYS, id="t1", bad_input=BadInput(LOG), log=LOG, clock=clock.ns,
                         monotonic=clock)
        self.fail = fail
        self.events: list[str] = []
        self.steps = 0

    def declare(self) -> None:
        self.on_close(lambda: self.events.append("first registered, last closed"))
        self.declare_publisher(KEYS.sim_truth("r1"))
        self.on_close(lambda: self.events.append("last registered, first closed"))
        if self.fail:
            raise RuntimeError("declare failed half way")

    def step(self) -> None:
        self.steps += 1

    def status_fields(self) -> dict[str, Any]:
        return {"mode": "probing", "counters": {"steps": self.steps}}


@pytest.fixture
def session() -> Iterator[zenoh.Session]:
    s = open_config(loopback_config(mode="peer"))
    yield s
    s.close()


def alive(session: zenoh.Session) -> list[tuple[str, str]]:
    return inspect_ls.alive(session, KEYS, 1.0)


def test_status_token_and_reverse_undeclaring(session: zenoh.Session) -> None:
    clock = FakeClock()
    with Probe(session, clock) as daemon:
        clock.advance(12.5)
        daemon.step()
        st = get_one(session, Status, KEYS.sim_status("t1"))
        assert st is not None
        assert (st.id, st.role, st.mode, st.counters) == ("t1", "sim", "probing", {"steps": 1, "queries_refused": 0})
        assert (st.host, st.pid, st.uptime, st.t) == (host_name(), os.getpid(), 12.5, clock.ns())
        assert alive(session) == [("sim", "t1")]
    assert daemon.events == ["last registered, first closed", "first registered, last closed"]
    assert get_one(session, Status, KEYS.sim_status("t1")) is None and alive(session) == []
    daemon.close()  # idempotent
    assert len(daemon.events) == 2


def test_a_failed_start_undoes_what_it_declared(session: zenoh.Session) -> None:
    daemon = Probe(session, FakeClock(), fail=True)
    with pytest.raises(RuntimeError, match="half way"), daemon:
        pass
    assert daemon.events == ["last registered, first closed", "first registered, last closed"]
    assert alive(session) == []


class Stalling(Probe):
    """A daemon whose step can be made to hang (as in a log call on a full disk)."""

    stall_s = 0.5

    def __init__(self, session: zenoh.Session, clock: FakeClock) -> None:
        super().__init__(session, clock)
        self.hang = threading.Event()
        self.release = threading.Event()

    def step(self) -> None:
        super().step()
        if self.hang.is_set():
            self.release.wait(10.0)
            self.hang.clear()
        else:
            time.sleep(0.01)  # the work of a step: a loop that runs, not a spin


def test_a_stalled_main_loop_withdraws_its_token_until_it_runs_again(session: zenoh.Session) -> None:
    daemon = Stalling(session, FakeClock())
    stop = threading.Event()
    daemon.start()
    loop = threading.Thread(target=daemon.run, args=(stop,), daemon=True)
    loop.start()
    try:
        wait_until(lambda: ("sim", "t1") in alive(session), 5.0, "the token while the loop runs")
        daemon.hang.set()
        wait_until(lambda: ("sim", "t1") not in alive(session), 3.0, "the token withdrawn within 3 s of the stall")
        assert daemon.stalls == 1 and loop.is_alive()
        daemon.release.set()
        wait_until(lambda: ("sim", "t1") in alive(session), 3.0, "the token back once a step completes")
    finally:
        stop.set()
        daemon.release.set()
        loop.join(5.0)
        daemon.close()
    assert ("sim", "t1") not in alive(session)


def test_a_flood_of_queries_gets_busy_answers_and_the_rest_wait_for_the_rate(session: zenoh.Session) -> None:
    """The status queryable answers its burst (50) at once, then "busy" until the clock gives it
    tokens again (200/s); the refusals are counted in the status itself."""
    clock = FakeClock()
    with Probe(session, clock) as probe:
        key = KEYS.status("sim", "t1")
        wait_until(lambda: get_one(session, Status, key) is not None, 5.0, "the status queryable")
        clock.advance(10.0)  # a full bucket again
        answers = [r for _ in range(60) for r in session.get(key, timeout=2.0)]
        ok = [r for r in answers if r.ok is not None]
        busy = [r.err.payload.to_bytes().decode() for r in answers if r.err is not None]
        assert len(ok) == 50 and len(busy) == 10 and all(b.startswith("busy: ") for b in busy)
        clock.advance(1.0)  # tokens again, up to the burst
        status = get_one(session, Status, key)
        assert status is not None and status.counters["queries_refused"] == 10
        assert probe.queries_refused == 10
