"""``swarm navigator --id ID``: the navigator's daemon."""

from __future__ import annotations

import argparse
import threading
from typing import TYPE_CHECKING

from navigator.config import NavigatorConfig
from navigator.daemon import NavigatorDaemon
from swarm.core.beacon import BeaconGeometry
from swarm.core.config import layer_config
from swarm.core.daemon import run_daemon
from swarm.core.keys import Keys, check_id
from swarm.core.runtime import BadInput, configure_logging
from swarm.core.session import add_zenoh_arguments, zenoh_options_from_args

if TYPE_CHECKING:
    import zenoh


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", required=True, help="navigator id, [A-Za-z0-9_-]{1,32}")
    p.add_argument("--beacon-id", help="id of the beacon it projects (default: b1)")
    p.add_argument("--config", metavar="FILE.yaml", help="navigator config file (keys of NavigatorConfig)")
    p.add_argument("--log-level", default="INFO")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="config overrides, e.g. beacon_pose=[1.5,1.5,0.5236] ceiling=2.7")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    check_id(args.id, "navigator id")
    config = layer_config(NavigatorConfig(), file=args.config,
                          flags={"id": args.id, "beacon_id": args.beacon_id}, overrides=args.overrides)
    check_id(config.beacon_id, "beacon id")
    BeaconGeometry(config.a, config.b, config.r)  # a bad geometry fails here, before connecting
    zopts = zenoh_options_from_args(args)
    log = configure_logging(f"navigator.{config.id}", args.log_level)

    def make(session: zenoh.Session) -> NavigatorDaemon:
        return NavigatorDaemon(session=session, config=config, keys=Keys(zopts.prefix), bad_input=BadInput(log),
                               log=log)

    run_daemon(stop, role="navigator", zopts=zopts, log=log, make=make,
               running=f"navigator {config.id} running: beacon {config.beacon_id} at {config.beacon_pose} in G, "
                       f"ceiling {config.ceiling:.2f} m")
