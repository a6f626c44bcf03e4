"""``swarm observer``: fixed-camera LED tracking and overlay.

Not available in this build: the observer is planned (LED blink identification, Kalman tracking,
web overlay). The command exists so scripts get a clear answer instead of an unknown command.
"""

from __future__ import annotations

import argparse
import threading

from swarm.errors import SwarmError


class NotAvailable(SwarmError):
    pass


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    raise NotAvailable("swarm observer is not available in this build yet (the observer is planned work)")
