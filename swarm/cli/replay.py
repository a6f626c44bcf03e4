"""``swarm replay run.mcap``: a recorded run put back on zenoh, with its original timing.

    swarm replay run.mcap                                     # everything, in real time
    swarm replay run.mcap --rate 2 --keys 'swarm/sim/camera/*' --loop

Every sample goes back on its key with its encoding and the very bytes recorded, at its receive
time relative to the first (``--rate 2``: twice as fast; ``--rate 0``: as fast as possible).
Replaying a run's camera frames into `swarm robot --camera zenoh` reproduces its poses. A file
cut by a killed recorder replays up to its last complete chunk (and says so).
"""

from __future__ import annotations

import argparse
import math
import sys
import threading

from swarm.core.errors import ConfigError
from swarm.core.progress import StatusLine
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args
from swarm.recording.replayer import replay
from swarm.recording.run_reader import RunReader


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("recording", metavar="RUN.mcap", help="a file written by `swarm record`")
    p.add_argument("--rate", type=float, default=1.0, metavar="R",
                   help="playback speed: 1 real time (default), 2 twice as fast, 0 as fast as possible")
    p.add_argument("--keys", action="append", default=[], metavar="KEYEXPR",
                   help="replay only the keys intersecting this key expression (repeatable; default: all)")
    p.add_argument("--loop", action="store_true", help="start again at the end, until Ctrl-C")
    p.add_argument("--quiet", action="store_true", help="no progress line, only the summary")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    if not (math.isfinite(args.rate) and args.rate >= 0):
        raise ConfigError(f"--rate must be a number >= 0, got {args.rate}")
    reader = RunReader(args.recording)
    zopts = zenoh_options_from_args(args)
    status = StatusLine(args.quiet)

    with open_session(zopts, "tool", retry_for=2.0) as session:
        stats = replay(session, reader, stop, rate=args.rate, keyexprs=args.keys, loop=args.loop,
                       progress=lambda s: status.show(s.line()))
    status.close()
    print(f"{args.recording}: {stats.line()}", file=sys.stderr)
