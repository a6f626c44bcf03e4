"""``swarm get KEY``: query a key or selector and print each reply as one JSON line.

msgpack replies are decoded (binary fields shown as {"bytes": n}); JSON replies printed as they
are. Exit 1 if nothing answered. Example: ``swarm get swarm/state``, ``swarm get 'swarm/robot/r1/status'``.
"""

from __future__ import annotations

import argparse
import sys
import threading

from swarm.cli.jsonout import decode_payload, dumps
from swarm.core.errors import NoReply
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("key", metavar="KEY", help="key expression or selector, e.g. swarm/state")
    p.add_argument("--timeout", type=float, default=3.0, help="seconds to wait for replies (default: 3)")
    p.add_argument("--with-key", action="store_true", help='print {"key": ..., "value": ...} per reply')
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    zopts = zenoh_options_from_args(args)
    count = 0
    with open_session(zopts, "tool", retry_for=2.0) as session:
        for r in session.get(args.key, timeout=args.timeout):
            if r.ok is None:
                err = r.err
                print(f"error reply: {err.payload.to_string() if err is not None else '?'}", file=sys.stderr)
                continue
            sample = r.ok
            try:
                value = decode_payload(sample.payload.to_bytes(), str(sample.encoding))
            except ValueError as exc:
                print(f"undecodable reply on {sample.key_expr}: {exc}", file=sys.stderr)
                continue
            print(dumps({"key": str(sample.key_expr), "value": value}) if args.with_key else dumps(value))
            count += 1
    if count == 0:
        raise NoReply(f"no reply for {args.key!r} within {args.timeout} s")
