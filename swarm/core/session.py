"""The one zenoh session factory, and the flags every daemon and inspection command shares.

Defaults keep traffic on loopback with multicast scouting off (docs/zenoh-facts.md):
the router listens on ``tcp/127.0.0.1:7447`` and everything else connects there as a client
(behind a router, peers would not see each other without gossip). Layering: a zenoh JSON5 file
(``--zenoh-config``), then flags (``--mode``, ``--connect``, ``--listen``).
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import zenoh

from swarm.core.errors import ConfigError, ConnectError

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"
RECONNECT = {"period_init_ms": 100, "period_max_ms": 400, "period_increase_factor": 2}
DEFAULT_LEASE_MS = 3000  # zenoh's is 10 s; keep-alives every lease / 4 (they run on zenoh's own threads)
Mode = Literal["peer", "client", "router"]


@dataclass(frozen=True)
class ZenohOptions:
    """Where a process's zenoh session goes. Empty tuples mean "the default for the role"."""

    mode: Mode | None = None
    connect: tuple[str, ...] = ()
    listen: tuple[str, ...] = ()
    config_file: str | None = None
    prefix: str = "swarm"

    def as_args(self) -> list[str]:
        """These options as command-line flags (for starting child daemons)."""
        out: list[str] = []
        if self.mode:
            out += ["--mode", self.mode]
        for e in self.connect:
            out += ["--connect", e]
        for e in self.listen:
            out += ["--listen", e]
        if self.config_file:
            out += ["--zenoh-config", self.config_file]
        if self.prefix != "swarm":
            out += ["--prefix", self.prefix]
        return out


def add_zenoh_arguments(parser: argparse.ArgumentParser) -> None:
    """Add --connect, --listen, --mode, --zenoh-config and --prefix to ``parser``."""
    g = parser.add_argument_group("zenoh")
    g.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help=f"zenoh endpoint to connect to, repeatable (default: {DEFAULT_ENDPOINT})")
    g.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="zenoh endpoint to listen on, repeatable (default: none; the router: "
                        f"{DEFAULT_ENDPOINT})")
    g.add_argument("--mode", choices=["peer", "client", "router"], default=None,
                   help="zenoh mode (default: client behind a router; peer if --listen is given)")
    g.add_argument("--zenoh-config", metavar="FILE.json5", default=None,
                   help="a zenoh JSON5 config file; flags given here override it")
    g.add_argument("--prefix", default="swarm", help="key prefix of this swarm (default: swarm)")


def zenoh_options_from_args(args: argparse.Namespace) -> ZenohOptions:
    if args.zenoh_config is not None and not Path(args.zenoh_config).is_file():
        raise ConfigError(f"--zenoh-config {args.zenoh_config}: no such file")
    return ZenohOptions(
        mode=args.mode, connect=tuple(args.connect), listen=tuple(args.listen),
        config_file=args.zenoh_config, prefix=args.prefix,
    )


def resolve(opts: ZenohOptions, role: str) -> tuple[Mode, list[str], list[str]]:
    """The mode, connect and listen endpoints a process of ``role`` will use."""
    if role == "router":
        mode: Mode = opts.mode or "router"
        listen = list(opts.listen) or ([] if opts.config_file else [DEFAULT_ENDPOINT])
        connect = list(opts.connect)
    else:
        mode = opts.mode or ("peer" if opts.listen and not opts.connect else "client")
        listen = list(opts.listen)
        connect = list(opts.connect) or ([] if opts.config_file or opts.listen else [DEFAULT_ENDPOINT])
    return mode, connect, listen


def make_config(opts: ZenohOptions, role: str) -> zenoh.Config:
    """The zenoh.Config for a process of ``role`` ("router" or a daemon/tool role)."""
    mode, connect, listen = resolve(opts, role)
    if opts.config_file:
        try:
            conf = zenoh.Config.from_file(opts.config_file)
        except Exception as exc:  # zenoh raises ZError with the parser's message
            raise ConfigError(f"--zenoh-config {opts.config_file}: {str(exc).splitlines()[0]}") from None
        if opts.mode or role == "router":
            conf.insert_json5("mode", json.dumps(mode))
        if opts.connect:
            conf.insert_json5("connect/endpoints", json.dumps(connect))
        if opts.listen:
            conf.insert_json5("listen/endpoints", json.dumps(listen))
        return conf
    doc = {
        "mode": mode,
        # after a router restart, clients are back within ~0.5 s (zenoh's default retries after 1, 2, 4 s)
        "connect": {"endpoints": connect, "retry": RECONNECT},
        "listen": {"endpoints": listen},
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        # a frozen process (SIGSTOP, hung) loses its session and liveliness tokens after this lease;
        # a message larger than what the role ever receives is dropped on arrival (zenoh's default: 1 GiB)
        "transport": {"link": {"tx": {"lease": DEFAULT_LEASE_MS, "keep_alive": 4},
                               "rx": {"max_message_size": max_message_bytes(role)}}},
    }
    try:
        return zenoh.Config.from_json5(json.dumps(doc))
    except Exception as exc:
        raise ConfigError(f"zenoh config for {role}: {str(exc).splitlines()[0]}") from None


# The largest message each role receives, with room: a camera frame (the overhead camera's 640x480
# BGR is 0.9 MB) for the sim's consumers and the routers that carry it, 1 MiB for the rest (swarm/state
# of 1024 robots is about 0.2 MB). A larger message is dropped by the receiving link, which stays up
# (measured: a 64 MiB put through a router capped at 1 MiB reached no one; the next put did).
MAX_MESSAGE_BYTES: dict[str, int] = {"router": 8 << 20, "sim": 8 << 20, "robot": 8 << 20, "observer": 8 << 20}
DEFAULT_MAX_MESSAGE_BYTES = 1 << 20


def max_message_bytes(role: str) -> int:
    """The largest message a ``role`` (router, sim, robot, observer, navigator, operator, tool) accepts."""
    return MAX_MESSAGE_BYTES.get(role, DEFAULT_MAX_MESSAGE_BYTES)


def open_session(opts: ZenohOptions, role: str, *, retry_for: float = 10.0) -> zenoh.Session:
    """Open a zenoh session; a client retries for ``retry_for`` s while no router answers.

    Raises ConnectError with the endpoints tried. Close the session (``with`` or ``finally``):
    a declared callback keeps the process alive at exit otherwise (zenoh-python#434).
    """
    conf = make_config(opts, role)
    mode, connect, _ = resolve(opts, role)
    if opts.config_file and not opts.mode and role != "router":
        try:  # the file decides the mode when no flag does
            mode = json.loads(conf.get_json("mode"))
        except Exception:
            mode = "peer"
    deadline = time.monotonic() + retry_for
    while True:
        try:
            return zenoh.open(conf)
        except Exception as exc:
            if mode != "client" or time.monotonic() >= deadline:
                where = ", ".join(connect) or "(configured endpoints)"
                reason = str(exc).splitlines()[0].split("  at ")[0].rstrip("!. ")  # drop zenoh's source location
                hint = " (is `swarm router` running?)" if mode == "client" else ""
                raise ConnectError(f"cannot open a zenoh {mode} session to {where}: {reason}{hint}") from None
            time.sleep(0.2)
            conf = make_config(opts, role)  # a Config is consumed by a failed open
