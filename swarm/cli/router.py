"""``swarm router``: a zenoh router embedded in this process (no zenohd binary is needed).

Listens on tcp/127.0.0.1:7447 by default; every other daemon connects to it as a client.
Holds the liveliness token ``alive/router/{id}`` and answers ``router/{id}/status``.
"""

from __future__ import annotations

import argparse
import os
import threading
import time

import zenoh

from swarm.keys import Keys, check_id
from swarm.messages import Status
from swarm.runtime import configure_logging, host_name, reply
from swarm.session import add_zenoh_arguments, open_session, resolve, zenoh_options_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", default="main", help="router id (default: main)")
    p.add_argument("--log-level", default="INFO")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    check_id(args.id, "router id")
    zopts = zenoh_options_from_args(args)
    log = configure_logging("router", args.log_level)
    _, connect, listen = resolve(zopts, "router")
    keys = Keys(zopts.prefix)
    started = time.monotonic()

    def on_status(query: zenoh.Query) -> None:
        reply(query, keys.router_status(args.id), Status(
            t=time.time_ns(), id=args.id, role="router", uptime=time.monotonic() - started,
            config={"listen": listen, "connect": connect}, mode="routing", host=host_name(), pid=os.getpid()))

    with open_session(zopts, "router") as session:
        status = session.declare_queryable(keys.router_status(args.id), on_status)
        token = session.liveliness().declare_token(keys.alive("router", args.id))
        try:
            log.info("router %s listening on %s%s", args.id, ", ".join(listen) or "(config)",
                     f", connected to {', '.join(connect)}" if connect else "")
            while not stop.wait(0.2):
                pass
        finally:
            token.undeclare()
            status.undeclare()
            log.info("router %s stopped", args.id)
