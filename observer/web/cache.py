"""The page's zenoh edge: what the robots publish for the overlay, cached (their viz layers, symbols
and log lines, the newest of each), and the commands the page sends them.

    cache = RobotCache(session=session, keys=keys, bad_input=bad, on_class=settings.register)
    cache.start()                        # subscribes to robot/*/viz/*, robot/*/symbol/*, robot/*/log
    seen = cache.snapshot()              # copies: the overlay draws them without holding a lock
    cache.close()

A payload that does not decode, or comes on a key outside the contract, is counted in ``bad_input``
and dropped.
"""

from __future__ import annotations

import threading
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import zenoh

from swarm.core.errors import KeyExprError, SchemaError
from swarm.core.keys import Keys
from swarm.core.messages import Command, Log, Symbol, Viz
from swarm.core.runtime import BadInput, msgpack_publisher
from swarm.core.schema import decode, encode

LOG_LINES = 20  # per robot: the tooltip shows the last 10


@dataclass(frozen=True)
class Seen:
    """A copy of the cache: viz and symbols keyed by (robot id, layer name), logs by robot id (oldest first)."""

    viz: dict[tuple[str, str], Viz]
    symbols: dict[tuple[str, str], Symbol]
    logs: dict[str, list[Log]]


class RobotCache:
    """The newest viz layer and symbol of each (robot, name), and each robot's last log lines."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, bad_input: BadInput,
                 on_class: Callable[[str], None] | None = None) -> None:
        self.session = session
        self.keys = keys
        self.bad = bad_input
        self.on_class = on_class  # told each layer or symbol name seen (the page lists them as classes)
        self._lock = threading.Lock()
        self._viz: dict[tuple[str, str], Viz] = {}
        self._symbols: dict[tuple[str, str], Symbol] = {}
        self._logs: dict[str, deque[Log]] = {}
        self._declared: list[zenoh.Subscriber[Any]] = []

    def start(self) -> None:
        for kind, callback in (("robot_viz", self._on_viz), ("robot_symbol", self._on_symbol),
                               ("robot_log", self._on_log)):
            self._declared.append(self.session.declare_subscriber(self.keys.pattern(kind), callback))

    def close(self) -> None:
        for sub in reversed(self._declared):
            sub.undeclare()
        self._declared.clear()

    def snapshot(self) -> Seen:
        with self._lock:
            return Seen(viz=dict(self._viz), symbols=dict(self._symbols),
                        logs={rid: list(lines) for rid, lines in self._logs.items()})

    def _decode(self, what: str, sample: zenoh.Sample, schema: type[Any]) -> tuple[dict[str, str], Any] | None:
        key = str(sample.key_expr)
        try:
            return self.keys.parse(key).ids, decode(schema, sample.payload.to_bytes(), key)
        except (SchemaError, KeyExprError) as exc:
            self.bad.record(what, exc)
            return None

    def _on_viz(self, sample: zenoh.Sample) -> None:
        self._keep_layer("viz", sample, Viz, self._viz)

    def _on_symbol(self, sample: zenoh.Sample) -> None:
        self._keep_layer("symbol", sample, Symbol, self._symbols)

    def _keep_layer(self, what: str, sample: zenoh.Sample, schema: type[Any],
                    into: dict[tuple[str, str], Any]) -> None:
        """Keep a viz layer or symbol as the newest of its (robot, name); its name is a class."""
        got = self._decode(what, sample, schema)
        if got is not None:
            ids, msg = got
            if self.on_class is not None:
                self.on_class(ids["layer"])
            with self._lock:
                into[(ids["robot"], ids["layer"])] = msg

    def _on_log(self, sample: zenoh.Sample) -> None:
        got = self._decode("log", sample, Log)
        if got is not None:
            ids, msg = got
            with self._lock:
                self._logs.setdefault(ids["robot"], deque(maxlen=LOG_LINES)).append(msg)


class CommandSender:
    """Publishes Commands on ``robot/{id}/cmd``, one blocking publisher per robot (commands must not
    be dropped under congestion), declared on first use."""

    def __init__(self, *, session: zenoh.Session, keys: Keys) -> None:
        self.session = session
        self.keys = keys
        self._lock = threading.Lock()
        self._pubs: dict[str, zenoh.Publisher] = {}

    def send(self, robot: str, cmd: Command) -> None:
        with self._lock:
            pub = self._pubs.get(robot)
            if pub is None:
                pub = self._pubs[robot] = msgpack_publisher(self.session, self.keys.robot_cmd(robot), block=True)
            pub.put(encode(cmd))

    def close(self) -> None:
        with self._lock:
            for pub in self._pubs.values():
                pub.undeclare()
            self._pubs.clear()
