"""The shell every ``swarm`` daemon shares: declared zenoh entities, status, liveliness, lifecycle.

    with RobotDaemon(session=..., ...) as daemon:   # start(): declare(), status queryable, token
        daemon.run(stop)                            # step() until stop is set
                                                    # close(): everything undeclared in reverse

A daemon declares its entities through ``declare_*`` in its ``declare()`` hook; each goes on one
``contextlib.ExitStack``, so ``close()`` undeclares them in reverse order, whatever failed on the
way (a callback left declared keeps the process alive at exit: zenoh-python#434). The shell then
declares ``{role}/{id}/status`` (answered with ``status()``: the common ``host``, ``pid``, ``uptime``
and the daemon's own ``status_fields()``) and, last, the liveliness token ``alive/{role}/{id}``:
when the token shows, the daemon is ready. Time comes from the injected ``clock`` (ns since the
Unix epoch, for ``t`` on the wire) and ``monotonic`` (s, for periods and time-outs).

While ``run`` loops, a watch thread checks that steps still complete: a main loop stalled for
``stall_s`` (2 s; a disk that blocks its log calls, a deadlock, a step stuck in I/O) withdraws the
token, so ``swarm ls``, ``swarm ps`` and the navigator see the daemon gone within 3 s instead of a
process that exists but does nothing; the token comes back with the next completed step. The
watch reads real time: a step is expected to return within ``stall_s`` whatever the clocks say.

``run_daemon`` is the main of every daemon CLI: open the session, build, start, run until stopped.
"""

from __future__ import annotations

import contextlib
import logging
import os
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import ExitStack
from types import TracebackType
from typing import Any, ClassVar, TypeVar

import zenoh

from swarm.core.keys import Keys
from swarm.core.messages import Status
from swarm.core.rate_limit import TokenBucket
from swarm.core.runtime import BadInput, host_name, msgpack_publisher, reply
from swarm.core.session import ZenohOptions, open_session

WallClock = Callable[[], int]  # ns since the Unix epoch
Monotonic = Callable[[], float]  # s, only differences matter
D = TypeVar("D", bound="Daemon")
QUERY_RATE = (200.0, 50)  # a queryable's answers: queries/s on average, and at once (swarm.core.rate_limit)


class Daemon:
    """Base of the daemons: keyword-only parts, ``start``/``close`` (or ``with``), ``step``, ``run``."""

    role: ClassVar[str] = ""  # robot, navigator, observer, sim, router
    stall_s: ClassVar[float] = 2.0  # a step not completed for this long withdraws the liveliness token

    def __init__(self, *, session: zenoh.Session, keys: Keys, id: str, bad_input: BadInput,
                 log: logging.Logger, clock: WallClock = time.time_ns, monotonic: Monotonic = time.monotonic) -> None:
        self.session = session
        self.keys = keys
        self.id = id
        self.bad = bad_input
        self._buckets: list[TokenBucket] = []  # the queryables' rate limits
        self.log = log
        self.clock = clock
        self.monotonic = monotonic
        self.started = monotonic()
        self._stack = ExitStack()
        self._closed = False
        self._token: zenoh.LivelinessToken | None = None
        self._token_lock = threading.Lock()
        self._beat = time.monotonic()  # real time of the latest completed step (run's watch reads it)
        self.stalls = 0  # times the main loop stalled and the token was withdrawn

    # --- lifecycle --------------------------------------------------------------------------------

    def start(self) -> None:
        """Declare the daemon's entities, then its status queryable, then its liveliness token."""
        try:
            self.declare()
            self.declare_queryable(self.keys.status(self.role, self.id), self._on_status)
            self._show_token()
            self.on_close(self._withdraw_token)
        except BaseException:
            self.close()
            raise
        self.on_started()

    def declare(self) -> None:
        """Hook: declare the daemon's publishers, subscribers and queryables (``declare_*``)."""

    def on_started(self) -> None:
        """Hook: the first work once everything is declared and the token shows."""

    def close(self) -> None:
        """Undeclare everything and run every ``on_close`` callback, in reverse order; idempotent."""
        self._closed = True
        self._stack.close()

    def __enter__(self: D) -> D:
        self.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def step(self) -> object:
        """One round of work (tests call it); waits a short while at most."""
        raise NotImplementedError

    def run(self, stop: threading.Event) -> None:
        """Step until ``stop`` is set (SIGTERM, SIGINT), the liveliness token following the loop."""
        with self.watching(stop):
            while not stop.is_set():
                self.step()
                self.beat()

    def beat(self) -> None:
        """A step completed: the loop runs (a daemon with its own ``run`` calls this after each step)."""
        self._beat = time.monotonic()
        if self._token is None and not self._stack_closed:
            self.log.warning("%s %s: the main loop runs again; liveliness back", self.role, self.id)
            self._show_token()

    @contextlib.contextmanager
    def watching(self, stop: threading.Event) -> Iterator[None]:
        """A thread that withdraws the token while no step completes for ``stall_s``."""
        done = threading.Event()

        def watch() -> None:
            while not done.wait(min(0.25, self.stall_s / 4)) and not stop.is_set():
                stalled = time.monotonic() - self._beat
                if stalled > self.stall_s and self._token is not None:
                    self.stalls += 1
                    self.log.warning("%s %s: the main loop has not completed a step for %.1f s: liveliness "
                                     "withdrawn until it does", self.role, self.id, stalled)
                    self._withdraw_token()

        self._beat = time.monotonic()
        thread = threading.Thread(target=watch, name=f"{self.role}-{self.id}-watch", daemon=True)
        thread.start()
        try:
            yield
        finally:
            done.set()
            thread.join(1.0)

    def _show_token(self) -> None:
        with self._token_lock:
            if self._token is None:
                self._token = self.session.liveliness().declare_token(self.keys.alive(self.role, self.id))

    def _withdraw_token(self) -> None:
        with self._token_lock:
            token, self._token = self._token, None
        if token is not None:
            token.undeclare()

    @property
    def _stack_closed(self) -> bool:
        return self._closed

    # --- declaring: each entity is undeclared by close(), in reverse ------------------------------

    def on_close(self, callback: Callable[[], object]) -> None:
        """Run ``callback`` at ``close()``, before whatever was registered earlier."""
        self._stack.callback(callback)

    def declare_publisher(self, key: str, *, block: bool = False) -> zenoh.Publisher:
        pub = msgpack_publisher(self.session, key, block=block)
        self.on_close(pub.undeclare)
        return pub

    def declare_subscriber(self, key: str, handler: Callable[[zenoh.Sample], Any], *,
                           remote_only: bool = False) -> zenoh.Subscriber:
        """``remote_only``: not the samples this daemon's own session puts (zenoh delivers those too)."""
        sub = self.session.declare_subscriber(key, handler,
                                              allowed_origin=zenoh.Locality.REMOTE if remote_only else None)
        self.on_close(sub.undeclare)
        return sub

    def declare_liveliness_subscriber(self, key: str, handler: Callable[[zenoh.Sample], Any], *,
                                      history: bool = False) -> zenoh.Subscriber:
        sub = self.session.liveliness().declare_subscriber(key, handler, history=history)
        self.on_close(sub.undeclare)
        return sub

    def declare_queryable(self, key: str, handler: Callable[[zenoh.Query], Any], *,
                          rate: tuple[float, int] | None = QUERY_RATE, complete: bool = False) -> zenoh.Queryable:
        """A queryable undeclared at close; it answers at most ``rate`` = (queries/s, burst), the rest
        an error reply ``busy`` at once (counted as ``queries_refused``); None: no limit. ``complete``:
        its answer is whole for every key it is declared on, so a get of zenoh's default target (best
        matching) asks only the nearest such queryable, not every one."""
        if rate is not None:
            bucket = TokenBucket(rate=rate[0], burst=rate[1], clock=self.monotonic)
            self._buckets.append(bucket)
            lock = threading.Lock()
            inner = handler

            def handler(query: zenoh.Query) -> Any:
                with lock:
                    ok = bucket.take()
                if not ok:
                    query.reply_err(f"busy: {key} answers at most {rate[0]:g} queries/s; ask again later")
                    return None
                return inner(query)

        queryable = self.session.declare_queryable(key, handler, complete=complete)
        self.on_close(queryable.undeclare)
        return queryable

    @property
    def queries_refused(self) -> int:
        """Queries answered "busy" by the queryables' rate limits (each bucket counts its own)."""
        return sum(b.refused for b in self._buckets)

    # --- status -----------------------------------------------------------------------------------

    def _on_status(self, query: zenoh.Query) -> None:
        reply(query, self.keys.status(self.role, self.id), self.status())

    def status(self) -> Status:
        """``{role}/{id}/status``: the common fields and the daemon's own (``status_fields``)."""
        fields = self.status_fields()
        if isinstance(fields.get("counters"), dict):
            fields["counters"]["queries_refused"] = self.queries_refused
        return Status(t=self.clock(), id=self.id, role=self.role, uptime=self.monotonic() - self.started,
                      host=host_name(), pid=os.getpid(), **fields)

    def status_fields(self) -> dict[str, Any]:
        """Hook: the daemon's ``config``, ``counters``, ``mode`` (and the robot's ``last_fix``)."""
        return {}

    def farewell(self) -> str:
        """The line logged when the daemon has stopped."""
        return f"{self.role} {self.id} stopped"


def run_daemon(stop: threading.Event, *, role: str, zopts: ZenohOptions, log: logging.Logger,
               make: Callable[[zenoh.Session], Daemon], running: str) -> None:
    """A daemon CLI's main: open the session, ``make`` the daemon, start it, log ``running``, run it
    until ``stop``, close it (also when starting fails) and log its farewell; then close the session."""
    with open_session(zopts, role) as session:
        daemon = make(session)
        try:
            with daemon:
                log.info("%s", running)
                daemon.run(stop)
        finally:
            log.info("%s", daemon.farewell())
