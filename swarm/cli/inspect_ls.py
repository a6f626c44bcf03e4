"""``swarm ls``: the daemons alive on the zenoh network, from their liveliness tokens.

Prints one line per daemon, ``ROLE ID``, sorted (``--json``: one JSON object per line).
"""

from __future__ import annotations

import argparse
import threading

import zenoh

from swarm.cli.jsonout import dumps
from swarm.core.errors import KeyExprError
from swarm.core.keys import Keys
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--json", action="store_true", help="one JSON object per line")
    p.add_argument("--timeout", type=float, default=2.0, help="seconds to wait for answers (default: 2)")
    add_zenoh_arguments(p)


def alive(session: zenoh.Session, keys: Keys, timeout: float) -> list[tuple[str, str]]:
    """(role, id) of every liveliness token under the prefix."""
    found = set()
    for r in session.liveliness().get(f"{keys.prefix}/alive/**", timeout=timeout):
        if r.ok is None:
            continue
        try:
            ids = keys.parse(str(r.ok.key_expr)).ids
        except KeyExprError:
            continue
        found.add((ids["role"], ids["id"]))
    return sorted(found)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    zopts = zenoh_options_from_args(args)
    with open_session(zopts, "tool", retry_for=2.0) as session:
        for role, id_ in alive(session, Keys(zopts.prefix), args.timeout):
            print(dumps({"role": role, "id": id_}) if args.json else f"{role:<10} {id_}")
