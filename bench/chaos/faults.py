"""The process faults: SIGKILL of a robot, the navigator, the observer, the router; SIGSTOP of a robot.

Each measures from the fault to recovery, polling conditions with deadlines, and counts the global
poses lost against the rate measured just before it.
"""

from __future__ import annotations

import os
import signal
import time

from bench.chaos.common import POLL
from bench.chaos.swarm_up import Swarm, listening, lost
from swarm.core.testing import wait_until


class Restart:
    """When the supervisor restarted ``role id`` (a new pid running), noticed while polling."""

    def __init__(self, sw: Swarm, role: str, id_: str, old_pid: int) -> None:
        self.sw, self.role, self.id, self.old_pid = sw, role, id_, old_pid
        self.at: float | None = None  # monotonic s

    def poll(self) -> None:
        if self.at is None:
            c = self.sw.child(self.role, self.id)
            if c is not None and c[0] not in (0, self.old_pid) and c[1] == "running":
                self.at = time.monotonic()


def robot_kill(sw: Swarm, rid: str, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    old_pid = sw.pid("robot", rid)
    os.kill(old_pid, signal.SIGKILL)
    t0, t0_ns = time.monotonic(), time.time_ns()
    restart = Restart(sw, "robot", rid, old_pid)

    def back() -> bool:
        restart.poll()
        return sw.fresh(sw.state(), (rid,), after_ns=t0_ns)

    wait_until(back, 20.0, f"{rid} restarted and fresh again", POLL)
    t1 = time.monotonic()
    return {"restart_s": (restart.at or t1) - t0, "fresh_s": t1 - t0,
            "poses_lost": lost(sw, rates, (rid,), t0, t1), "rate_hz": rates[rid]}


def navigator_kill(sw: Swarm, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    pid = sw.pid("navigator", "n1")
    os.kill(pid, signal.SIGKILL)
    t0 = time.monotonic()
    wait_until(lambda: sw.state() is None, 5.0, "the navigator gone from swarm/state", POLL)
    first: list[float] = []

    def whole() -> bool:
        st = sw.state()
        if st is not None and not first:
            first.append(time.monotonic())
        return sw.fresh(st, sw.ids)

    wait_until(whole, 20.0, "the restarted navigator's state whole", POLL)
    t1 = time.monotonic()
    return {"whole_s": t1 - t0, "answer_to_whole_s": t1 - first[0], "kill_to_answer_s": first[0] - t0,
            "poses_lost": lost(sw, rates, sw.ids, t0, t1)}


def observer_kill(sw: Swarm, window: float) -> dict[str, float]:
    sw.baseline(window)
    pid = sw.pid("observer", "o1")
    os.kill(pid, signal.SIGKILL)
    t0, t0_ns = time.monotonic(), time.time_ns()
    restart = Restart(sw, "observer", "o1", pid)

    def tracked() -> bool:
        restart.poll()
        return all(any(t > t0_ns for t in sw.track_times(r)[-50:]) for r in sw.ids)

    wait_until(tracked, 60.0, "every robot tracked by the restarted observer", interval=0.05)
    t1 = time.monotonic()
    return {"restart_s": (restart.at or t1) - t0, "tracked_s": t1 - t0}


def router_kill(sw: Swarm, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    pid = sw.pid("router", "main")
    os.kill(pid, signal.SIGKILL)
    t0 = time.monotonic()
    wait_until(lambda: not listening(sw.port), 2.0, "the router gone", interval=0.005)
    wait_until(lambda: listening(sw.port), 20.0, "the router restarted", interval=0.005)
    t_listen = time.monotonic()

    def all_back() -> bool:
        return all((lambda ts: bool(ts) and ts[-1] > t_listen)(sw.pose_times(r)) for r in sw.ids)

    wait_until(all_back, 20.0, "every robot's global pose received again", POLL)
    t1 = max(min(t for t in sw.pose_times(r) if t > t_listen) for r in sw.ids)
    return {"listen_s": t_listen - t0, "clients_back_s": t1 - t_listen, "kill_to_back_s": t1 - t0,
            "poses_lost": lost(sw, rates, sw.ids, t0, t1)}


def robot_stop(sw: Swarm, rid: str, window: float) -> dict[str, float]:
    rates = sw.baseline(window)
    pid = sw.pid("robot", rid)
    os.kill(pid, signal.SIGSTOP)
    sw.stopped.add(pid)
    t0 = time.monotonic()
    try:
        wait_until(lambda: (lambda c: c is not None and c[2])(sw.child("robot", rid)), 20.0, f"{rid} reported frozen",
                   interval=0.05)
        t_frozen = time.monotonic()
    finally:
        os.kill(pid, signal.SIGCONT)
        sw.stopped.discard(pid)
    t_cont, t_cont_ns = time.monotonic(), time.time_ns()
    wait_until(lambda: sw.fresh(sw.state(), (rid,), after_ns=t_cont_ns), 20.0, f"{rid} fresh after SIGCONT",
               POLL)
    t1 = time.monotonic()
    return {"frozen_s": t_frozen - t0, "fresh_after_cont_s": t1 - t_cont,
            "poses_lost": lost(sw, rates, (rid,), t0, t1)}
