"""``swarm echo KEYEXPR``: print every sample on a key expression as one JSON line.

Each line is ``{"key": ..., "value": ...}`` (msgpack decoded; ``"kind": "delete"`` for deletions).
Stops after ``--count`` samples, ``--duration`` seconds, or on Ctrl-C.
Example: ``swarm echo 'swarm/robot/*/pose/global'``.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

import zenoh

from swarm.cli.jsonout import decode_payload, dumps
from swarm.core.mailbox import Mailbox
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("keyexpr", metavar="KEYEXPR", help="zenoh key expression, e.g. 'swarm/robot/*/odom'")
    p.add_argument("--count", type=int, default=0, help="stop after N samples (default: no limit)")
    p.add_argument("--duration", type=float, default=0.0, help="stop after S seconds (default: no limit)")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    zopts = zenoh_options_from_args(args)
    box: Mailbox[zenoh.Sample] = Mailbox(10000)
    deadline = time.monotonic() + args.duration if args.duration > 0 else float("inf")
    printed = 0
    with open_session(zopts, "tool", retry_for=2.0) as session:
        sub = session.declare_subscriber(args.keyexpr, box.put)
        try:
            while not stop.is_set() and time.monotonic() < deadline:
                sample = box.get(0.1)
                if sample is None:
                    continue
                line: dict[str, object] = {"key": str(sample.key_expr)}
                if sample.kind == zenoh.SampleKind.DELETE:
                    line["kind"] = "delete"
                else:
                    try:
                        line["value"] = decode_payload(sample.payload.to_bytes(), str(sample.encoding))
                    except ValueError as exc:
                        print(f"undecodable sample on {sample.key_expr}: {exc}", file=sys.stderr)
                        continue
                print(dumps(line), flush=True)
                printed += 1
                if args.count and printed >= args.count:
                    break
        finally:
            sub.undeclare()
