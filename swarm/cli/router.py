"""``swarm router``: a zenoh router embedded in this process (no zenohd binary is needed).

Listens on tcp/127.0.0.1:7447 by default; every other daemon connects to it as a client.
Holds the liveliness token ``alive/router/{id}``.
"""

from __future__ import annotations

import argparse
import threading

from swarm.keys import Keys, check_id
from swarm.runtime import configure_logging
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
    with open_session(zopts, "router") as session:
        token = session.liveliness().declare_token(Keys(zopts.prefix).alive("router", args.id))
        try:
            log.info("router %s listening on %s%s", args.id, ", ".join(listen) or "(config)",
                     f", connected to {', '.join(connect)}" if connect else "")
            while not stop.wait(0.2):
                pass
        finally:
            token.undeclare()
            log.info("router %s stopped", args.id)
