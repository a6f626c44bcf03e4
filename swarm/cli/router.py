"""``swarm router``: a zenoh router embedded in this process (no zenohd binary is needed).

Listens on tcp/127.0.0.1:7447 by default; every other daemon connects to it as a client.
Holds the liveliness token ``alive/router/{id}`` and answers ``router/{id}/status``.
"""

from __future__ import annotations

import argparse
import threading
from typing import Any

import zenoh

from swarm.core.daemon import Daemon, run_daemon
from swarm.core.keys import Keys, check_id
from swarm.core.runtime import BadInput, configure_logging
from swarm.core.session import add_zenoh_arguments, resolve, zenoh_options_from_args


class RouterDaemon(Daemon):
    """The router's shell: routing is zenoh's own work; this holds the token and answers status."""

    role = "router"

    def __init__(self, *, connect: list[str], listen: list[str], **parts: Any) -> None:
        super().__init__(**parts)
        self.connect = connect
        self.listen = listen

    def step(self) -> None:
        """Nothing to do between zenoh's own threads."""

    def run(self, stop: threading.Event) -> None:
        while not stop.wait(0.2):
            pass

    def status_fields(self) -> dict[str, Any]:
        return {"config": {"listen": self.listen, "connect": self.connect}, "mode": "routing"}


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", default="main", help="router id (default: main)")
    p.add_argument("--log-level", default="INFO")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    check_id(args.id, "router id")
    zopts = zenoh_options_from_args(args)
    log = configure_logging("router", args.log_level)
    _, connect, listen = resolve(zopts, "router")

    def make(session: zenoh.Session) -> RouterDaemon:
        return RouterDaemon(session=session, keys=Keys(zopts.prefix), id=args.id, bad_input=BadInput(log), log=log,
                            connect=connect, listen=listen)

    run_daemon(stop, role="router", zopts=zopts, log=log, make=make,
               running=f"router {args.id} listening on {', '.join(listen) or '(config)'}"
                       + (f", connected to {', '.join(connect)}" if connect else ""))
