"""Daemon lifecycle shared by every ``swarm`` daemon: signals, logging, bad-input accounting,
queryable replies, and the parent watch that keeps supervised children from outliving ``swarm up``.

zenoh facts (docs/zenoh-facts.md) this is built around: a declared callback keeps the process alive at
exit unless its session is closed, so daemons close their session in ``finally``; SIGTERM and
SIGINT only set a stop event, and every loop waits with a short timeout so it notices at once.
"""

from __future__ import annotations

import ctypes
import json
import logging
import os
import re
import signal
import socket
import sys
import threading
from collections import Counter
from collections.abc import Callable
from typing import Any

import zenoh

from swarm.core.errors import SwarmError
from swarm.core.messages import JSON, MSGPACK
from swarm.core.schema import Schema, encode, to_map

PR_SET_PDEATHSIG = 1
SUPERVISOR_ENV = "SWARM_SUPERVISOR_PID"
HOST_ENV = "SWARM_HOST"  # the deployment's name for this host, set by the supervisor for its daemons


def host_name() -> str:
    """This process's host as daemons report it: ``$SWARM_HOST`` (set by ``swarm up``), else the
    hostname made a valid id (its first label, other characters than [A-Za-z0-9_-] as '-')."""

    if os.environ.get(HOST_ENV):
        return os.environ[HOST_ENV]
    name = re.sub(r"[^A-Za-z0-9_-]", "-", socket.gethostname().split(".")[0])[:32]
    return name or "localhost"


def configure_logging(name: str, level: str = "INFO") -> logging.Logger:
    logging.basicConfig(
        level=getattr(logging, level.upper(), logging.INFO),
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        stream=sys.stderr,
    )
    return logging.getLogger(name)


def install_stop_handlers(stop: threading.Event) -> None:
    """SIGTERM and SIGINT set ``stop``; the daemon's loop then shuts down cleanly and exits 0."""

    def handler(signum: int, _frame: Any) -> None:
        # not stop.set() here: the handler runs in the main thread, which may be inside stop.wait()
        # holding the event's lock (a plain Lock): set() would then wait for it forever
        threading.Thread(target=stop.set, name="stop", daemon=True).start()

    signal.signal(signal.SIGTERM, handler)
    signal.signal(signal.SIGINT, handler)


def watch_parent() -> None:
    """When started by ``swarm up``, get SIGTERM if the supervisor dies (Linux prctl)."""
    expected = os.environ.get(SUPERVISOR_ENV)
    if not expected or not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)
    except (OSError, AttributeError):
        return
    if str(os.getppid()) != expected:  # the supervisor died before prctl took effect
        os.kill(os.getpid(), signal.SIGTERM)


def run_main(body: Callable[[threading.Event], None]) -> int:
    """Run a daemon body with stop handlers; map SwarmError to one line on stderr and exit 1."""
    stop = threading.Event()
    install_stop_handlers(stop)
    watch_parent()
    try:
        body(stop)
    except SwarmError as exc:
        print(f"{type(exc).__name__}: {exc}", file=sys.stderr)
        return 1
    return 0


class BadInput:
    """Counts and logs rejected input, one line per case, without flooding the log.

    The first ``burst`` occurrences of each reason are logged, then one in every ``every``.
    """

    def __init__(self, log: logging.Logger, *, burst: int = 5, every: int = 100) -> None:
        self.log = log
        self.burst = burst
        self.every = every
        self.counts: Counter[str] = Counter()
        self._lock = threading.Lock()

    def record(self, what: str, exc: Exception) -> None:
        with self._lock:
            self.counts[what] += 1
            n = self.counts[what]
        if n <= self.burst or n % self.every == 0:
            self.log.warning("dropped %s (%d so far): %s", what, n, exc)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def snapshot(self) -> dict[str, int]:
        with self._lock:
            return dict(self.counts)


def wants_json(query: zenoh.Query) -> bool:
    """True when the selector asks ``format=json``."""
    return query.parameters.get("format") == "json"


def flag(value: str | None) -> bool:
    """A selector's yes/no parameter (``force=true``): true, 1 or yes in any case; absent is no."""
    return (value or "").lower() in ("true", "1", "yes")


def reply(query: zenoh.Query, key: str, msg: Schema) -> None:
    """Reply with ``msg`` as msgpack, or as JSON when the query asked ``format=json``."""
    if wants_json(query):
        query.reply(key, json.dumps(to_map(msg), separators=(",", ":")), encoding=zenoh.Encoding(JSON))
    else:
        query.reply(key, encode(msg), encoding=zenoh.Encoding(MSGPACK))


def msgpack_publisher(session: zenoh.Session, key: str, *, block: bool = False) -> zenoh.Publisher:
    """A publisher of msgpack values. Streams (poses, frames) drop samples when the link is congested,
    zenoh's default, so the newest gets through; ``block`` is for what must not be lost (commands)."""
    if block:
        return session.declare_publisher(key, encoding=zenoh.Encoding(MSGPACK),
                                         congestion_control=zenoh.CongestionControl.BLOCK)
    return session.declare_publisher(key, encoding=zenoh.Encoding(MSGPACK))
