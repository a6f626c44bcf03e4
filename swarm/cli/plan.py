"""``swarm plan ID PLAN.yaml``: give a mobile navigator new stops, driven from where it stands.

    swarm plan n1 plan.yaml          # plan: [[X, Y, PHI, DWELL], ...] (B in G, seconds there); loop: false

The plan file holds the keys of ``swarm up --navigator-plan``'s (``plan``, ``loop``, ``wait_tasks``:
leave each stop once the robots served there report their tasks done; ``leave_empty``: seconds after
the robots served there have all gone to other beacons, 0 never; docs/navigator.md).
The navigator takes the plan once it serves (at once, or after the move under way) and answers with
its status, printed as one JSON line; an error reply (not a mobile navigator, a bad plan, busy) is
one line on stderr and exit 1.
"""

from __future__ import annotations

import argparse
import threading
import time
from pathlib import Path

from swarm.cli.jsonout import dumps
from swarm.core.config import load_config_file
from swarm.core.errors import ConfigError, SwarmError
from swarm.core.keys import Keys, check_id
from swarm.core.messages import NavigatorPlan, Status
from swarm.core.schema import decode, encode, to_map
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("id", metavar="ID", help="navigator id (a mobile one: motion.kind=sim)")
    p.add_argument("plan", type=Path, metavar="PLAN.yaml",
                   help="'plan: [[X, Y, PHI, DWELL], ...]', 'loop' and 'wait_tasks' (true or false), "
                        "'leave_empty' (s)")
    p.add_argument("--timeout", type=float, default=5.0, help="seconds to wait for the navigator's answer")
    add_zenoh_arguments(p)


def read_plan(path: Path) -> NavigatorPlan:
    """The plan file as a message; ConfigError saying what is wrong with it."""
    doc = load_config_file(path)
    unknown = set(doc) - {"plan", "loop", "wait_tasks", "leave_empty"}
    if unknown:
        raise ConfigError(f"{path}: unknown key(s) {', '.join(sorted(unknown))} "
                          "(a plan has 'plan', 'loop', 'wait_tasks' and 'leave_empty')")
    stops = doc.get("plan")
    if not isinstance(stops, list) or not stops or not all(
            isinstance(s, list) and len(s) == 4 and all(isinstance(v, int | float) for v in s) for s in stops):
        raise ConfigError(f"{path}: 'plan' must be a list of [X, Y, PHI, DWELL] numbers, got {stops!r}")
    flags = {name: doc.get(name, False) for name in ("loop", "wait_tasks")}
    for name, value in flags.items():
        if not isinstance(value, bool):
            raise ConfigError(f"{path}: '{name}' must be true or false, got {value!r}")
    leave = doc.get("leave_empty", 0.0)
    if isinstance(leave, bool) or not isinstance(leave, int | float) or not 0.0 <= leave <= 3600.0:
        raise ConfigError(f"{path}: 'leave_empty' must be seconds within [0, 3600], got {leave!r}")
    return NavigatorPlan(t=time.time_ns(), stops=[[float(v) for v in s] for s in stops], **flags,
                         leave_empty=float(leave))


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    del stop
    check_id(args.id, "navigator id")
    plan = read_plan(args.plan)
    zopts = zenoh_options_from_args(args)
    key = Keys(zopts.prefix).navigator_plan(args.id)
    with open_session(zopts, "plan") as session:
        for r in session.get(key, payload=encode(plan), timeout=args.timeout):
            if r.ok is not None:
                status = to_map(decode(Status, r.ok.payload.to_bytes(), key))
                print(dumps({"navigator": args.id, "stops": len(plan.stops), "mode": status.get("mode"),
                             "beacon": status.get("beacon")}))
                return
            why = r.err.payload.to_string() if r.err is not None else "an empty reply"
            raise SwarmError(f"navigator {args.id}: {why}")
    raise SwarmError(f"navigator {args.id}: no answer on {key} within {args.timeout:g} s (is it a mobile navigator, "
                     "and running?)")

