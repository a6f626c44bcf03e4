"""The page's zenoh edge: what the robots publish for the overlay, cached (their viz layers, symbols
and log lines, the newest of each), and the commands the page sends them.

    cache = RobotCache(session=session, keys=keys, bad_input=bad, on_class=settings.register)
    cache.start()                        # subscribes to robot/*/viz/*, robot/*/symbol/*, robot/*/log
    seen = cache.snapshot()              # copies: the overlay draws them without holding a lock
    cache.close()

A payload that does not decode, or comes on a key outside the contract, is counted in ``bad_input``
and dropped. Bounded, whatever the robots publish: at most ``max_layers`` layers and as many
symbols per robot (a new one pushes out the one updated longest ago), ``max_robots`` robots (the
same), and a layer, symbol or log not updated for ``age_out_s`` is gone from the next snapshot
(one robot publishing 3000 layers kept them all, forever). The command sender keeps a publisher for
at most ``max_robots`` robots, the least recently used undeclared.
"""

from __future__ import annotations

import threading
import time
from collections import OrderedDict, deque
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import zenoh

from swarm.core.acks import ACK_TIMEOUT_S, AckWaiter, new_command_id
from swarm.core.errors import KeyExprError, SchemaError
from swarm.core.keys import Keys
from swarm.core.messages import Command, CommandAck, Log, Symbol, Viz
from swarm.core.runtime import BadInput, msgpack_publisher
from swarm.core.schema import decode, encode

LOG_LINES = 20  # per robot: the tooltip shows the last 10
MAX_LAYERS = 32  # viz layers per robot kept (and as many symbols)
MAX_ROBOTS = 256  # robots whose layers, symbols and logs are kept; publishers the page keeps
AGE_OUT_S = 60.0  # a layer, symbol or log line not updated for this long is forgotten


@dataclass(frozen=True)
class Seen:
    """A copy of the cache: viz and symbols keyed by (robot id, layer name), logs by robot id (oldest first)."""

    viz: dict[tuple[str, str], Viz]
    symbols: dict[tuple[str, str], Symbol]
    logs: dict[str, list[Log]]


class RobotCache:
    """The newest viz layer and symbol of each (robot, name), and each robot's last log lines."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, bad_input: BadInput,
                 on_class: Callable[[str], None] | None = None, max_layers: int = MAX_LAYERS,
                 max_robots: int = MAX_ROBOTS, age_out_s: float = AGE_OUT_S,
                 monotonic: Callable[[], float] = time.monotonic) -> None:
        self.session = session
        self.keys = keys
        self.bad = bad_input
        self.on_class = on_class  # told each layer or symbol name seen (the page lists them as classes)
        self.max_layers, self.max_robots, self.age_out_s = max_layers, max_robots, age_out_s
        self.monotonic = monotonic
        self.evicted = 0  # layers, symbols and robots pushed out by the bounds
        self._lock = threading.Lock()
        # robot -> (layer -> (the newest message, when it came)), least recently updated first
        self._viz: OrderedDict[str, OrderedDict[str, tuple[Viz, float]]] = OrderedDict()
        self._symbols: OrderedDict[str, OrderedDict[str, tuple[Symbol, float]]] = OrderedDict()
        self._logs: OrderedDict[str, tuple[deque[Log], float]] = OrderedDict()
        self._declared: list[zenoh.Subscriber[Any]] = []

    def start(self) -> None:
        for kind, callback in (("robot_viz", self._on_viz), ("navigator_viz", self._on_viz),
                               ("robot_symbol", self._on_symbol), ("robot_log", self._on_log)):
            self._declared.append(self.session.declare_subscriber(self.keys.pattern(kind), callback))

    def close(self) -> None:
        for sub in reversed(self._declared):
            sub.undeclare()
        self._declared.clear()

    def snapshot(self) -> Seen:
        """What is cached and not aged out."""
        oldest = self.monotonic() - self.age_out_s
        with self._lock:
            viz = {(rid, name): msg for rid, layers in self._viz.items() for name, (msg, at) in layers.items()
                   if at >= oldest}
            symbols = {(rid, name): msg for rid, layers in self._symbols.items()
                       for name, (msg, at) in layers.items() if at >= oldest}
            logs = {rid: list(lines) for rid, (lines, at) in self._logs.items() if at >= oldest}
            self._forget_older_than(oldest)
        return Seen(viz=viz, symbols=symbols, logs=logs)

    def _forget_older_than(self, oldest: float) -> None:
        for table in (self._viz, self._symbols):
            for rid in list(table):
                layers = table[rid]
                for name in [n for n, (_, at) in layers.items() if at < oldest]:
                    del layers[name]
                if not layers:
                    del table[rid]
        for rid in [r for r, (_, at) in self._logs.items() if at < oldest]:
            del self._logs[rid]

    def _room(self, table: OrderedDict[str, Any], robot: str) -> None:
        """Make ``robot`` the most recent in ``table``, pushing out the least recent beyond max_robots."""
        if robot in table:
            table.move_to_end(robot)
            return
        while len(table) >= self.max_robots:
            table.popitem(last=False)
            self.evicted += 1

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
                    into: OrderedDict[str, OrderedDict[str, tuple[Any, float]]]) -> None:
        """Keep a viz layer or symbol as the newest of its (robot, name); its name is a class."""
        got = self._decode(what, sample, schema)
        if got is not None:
            ids, msg = got
            if self.on_class is not None:
                self.on_class(ids["layer"])
            # a navigator's layer (its beacon's area) is keyed "navigator/ID": no robot id has a slash
            robot = ids["robot"] if "robot" in ids else f"navigator/{ids['navigator']}"
            name = ids["layer"]
            with self._lock:
                self._room(into, robot)
                layers = into.setdefault(robot, OrderedDict())
                layers.pop(name, None)
                while len(layers) >= self.max_layers:
                    layers.popitem(last=False)
                    self.evicted += 1
                layers[name] = (msg, self.monotonic())

    def _on_log(self, sample: zenoh.Sample) -> None:
        got = self._decode("log", sample, Log)
        if got is not None:
            ids, msg = got
            robot = ids["robot"]
            with self._lock:
                self._room(self._logs, robot)
                lines = self._logs[robot][0] if robot in self._logs else deque(maxlen=LOG_LINES)
                lines.append(msg)
                self._logs[robot] = (lines, self.monotonic())


class CommandSender:
    """Publishes Commands on ``robot/{id}/cmd``, one blocking publisher per robot (commands must not
    be dropped under congestion), declared on first use; each with an id, and ``send`` returns the
    robot's acknowledgement (``swarm.core.acks``), or None when none came within ``ack_timeout_s``."""

    def __init__(self, *, session: zenoh.Session, keys: Keys, max_robots: int = MAX_ROBOTS,
                 ack_timeout_s: float = ACK_TIMEOUT_S) -> None:
        self.session = session
        self.keys = keys
        self.max_robots = max_robots
        self.ack_timeout_s = ack_timeout_s
        self.acks = AckWaiter(session, keys)
        self._lock = threading.Lock()
        self._pubs: OrderedDict[str, zenoh.Publisher] = OrderedDict()

    def send(self, robot: str, cmd: Command) -> CommandAck | None:
        cmd = replace(cmd, id=new_command_id("page"))
        with self._lock:
            pub = self._pubs.get(robot)
            if pub is None:
                while len(self._pubs) >= self.max_robots:
                    self._pubs.popitem(last=False)[1].undeclare()
                pub = self._pubs[robot] = msgpack_publisher(self.session, self.keys.robot_cmd(robot), block=True)
            self._pubs.move_to_end(robot)
            pub.put(encode(cmd))
        return self.acks.wait(cmd.id or "", self.ack_timeout_s)

    def close(self) -> None:
        self.acks.close()
        with self._lock:
            for pub in self._pubs.values():
                pub.undeclare()
            self._pubs.clear()
