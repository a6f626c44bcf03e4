"""A supervisor on the zenoh network: ``host/{host}/status`` and frozen-daemon detection.

    reporter = HostReporter(session=session, keys=keys, supervisor=sup, host="room1", log_dir=log_dir)
    reporter.start()      # alive/host/{host}, the status queryable, a liveliness subscriber
    reporter.poll()       # periodically, beside Supervisor.poll(): notices frozen children
    reporter.close()

A daemon that is stopped (SIGSTOP) or hung keeps its process, so the supervisor sees it running,
but it stops answering zenoh keep-alives: its router drops its session when its lease expires
(``transport/link/tx/lease``, 3 s by swarm.core.session's default) and with it its liveliness token.
A child whose token went away while its process runs is reported once as frozen, on the
console and in ``host/{host}/status``, and once more when it answers again. It is not killed:
a developer may have stopped it in a debugger on purpose; the robot's motor controller has
already stopped its wheels (its own watchdog).
"""

from __future__ import annotations

import os
import threading
import time

import zenoh

from swarm.core.errors import KeyExprError
from swarm.core.host_messages import ChildStatus, HostStatus
from swarm.core.keys import Keys
from swarm.core.runtime import reply
from swarm.core.supervisor import Child, Supervisor

FROZEN_AFTER_S = 1.0  # the token gone this long while the process runs: frozen (the lease already elapsed)
RECONNECT_GRACE_S = 2.0  # after this supervisor's own router comes back, time for the daemons to reconnect


class HostReporter:
    def __init__(self, *, session: zenoh.Session, keys: Keys, supervisor: Supervisor, host: str) -> None:
        self.session = session
        self.keys = keys
        self.sup = supervisor
        self.host = host
        self.started = time.monotonic()
        self._lock = threading.Lock()
        self._alive: set[tuple[str, str]] = set()
        self._seen: set[tuple[str, str]] = set()  # tokens seen at least once (a daemon still starting is not frozen)
        self._lost_at: dict[tuple[str, str], float] = {}
        self._frozen: dict[str, int] = {}  # child name -> pid reported frozen
        self._report_lock = threading.Lock()
        self._connected = True  # this supervisor's session has a router: only then is a missing token news
        self._connected_at = time.monotonic()
        self._declared: list[zenoh.Queryable | zenoh.Subscriber | zenoh.LivelinessToken] = []

    def start(self) -> None:
        k = self.keys
        self._declared.append(self.session.liveliness().declare_subscriber(
            f"{k.prefix}/alive/**", self._on_alive, history=True))
        self._declared.append(self.session.declare_queryable(k.host_status(self.host), self._on_status))
        self._declared.append(self.session.liveliness().declare_token(k.alive("host", self.host)))

    def close(self) -> None:
        for entity in reversed(self._declared):
            entity.undeclare()
        self._declared.clear()

    def _on_alive(self, sample: zenoh.Sample) -> None:
        try:
            ids = self.keys.parse(str(sample.key_expr)).ids
        except KeyExprError:
            return
        who = (ids["role"], ids["id"])
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(who)
                self._seen.add(who)
                self._lost_at.pop(who, None)
            else:
                self._alive.discard(who)
                self._lost_at[who] = time.monotonic()

    def _on_status(self, query: zenoh.Query) -> None:
        reply(query, self.keys.host_status(self.host), self.snapshot())

    def check_connected(self, now: float | None = None) -> bool:
        """Whether this supervisor's own session reaches a router (when its router restarts, every
        token vanishes from its view: that is not every daemon freezing)."""
        now = time.monotonic() if now is None else now
        try:
            connected = bool(list(self.session.info.routers_zid()))
        except Exception:  # a closed session
            connected = False
        with self._lock:
            if connected and not self._connected:
                self._connected_at = now
            self._connected = connected
        return connected

    def frozen(self, child: Child, now: float | None = None) -> bool:
        """True when ``child``'s process runs but its liveliness token has been gone a while, while
        this supervisor's own session is connected (and has been long enough for daemons to reconnect)."""
        if child.state != "running" or child.proc is None or child.proc.poll() is not None:
            return False
        who = child.spec.identity
        now = time.monotonic() if now is None else now
        with self._lock:
            if not self._connected or now - self._connected_at < RECONNECT_GRACE_S:
                return False
            lost = self._lost_at.get(who)
            return (who in self._seen and who not in self._alive and lost is not None
                    and lost >= child.started_at and now - max(lost, self._connected_at) >= FROZEN_AFTER_S)

    def poll(self) -> None:
        """Report children that froze (their token expired while their process runs) or came back."""
        now = time.monotonic()
        self.check_connected(now)
        with self._report_lock:  # also called by snapshot(): what a status answer shows is in the log too
            self._report(now)

    def _report(self, now: float) -> set[str]:
        """Log each child that froze or came back since the last call; the names frozen now."""
        frozen = set()
        for child in self.sup.children:
            name, pid = child.spec.name, child.proc.pid if child.proc is not None else 0
            if self.frozen(child, now):
                frozen.add(name)
                if self._frozen.get(name) != pid:
                    self._frozen[name] = pid
                    self.sup.say(f"{name} (pid {pid}) is frozen: its zenoh lease expired while its process still "
                                 f"runs (stopped or hung); not restarted (log: {child.log_path})")
            elif name in self._frozen:
                was = self._frozen.pop(name)
                if child.state == "running" and was == pid:  # the same process, not a restarted one
                    self.sup.say(f"{name} (pid {pid}) answers again")
        return frozen

    def snapshot(self) -> HostStatus:
        now = time.monotonic()
        with self._report_lock:
            frozen = self._report(now)
        children = []
        for c in self.sup.children:
            role, id_ = c.spec.identity
            running = c.state == "running" and c.proc is not None and c.proc.poll() is None
            with self._lock:
                alive = (role, id_) in self._alive
            children.append(ChildStatus(
                name=c.spec.name, role=role, id=id_, state=c.state, pid=c.proc.pid if running and c.proc else 0,
                uptime=now - c.started_at if running else 0.0, restarts=c.restarts, last_exit=c.last_exit,
                alive=alive, frozen=c.spec.name in frozen, log=str(c.log_path), log_dropped=c.log_dropped,
            ))
        return HostStatus(t=time.time_ns(), host=self.host, pid=os.getpid(), uptime=now - self.started,
                          children=children)
