"""``swarm send ID COMMAND``: command a robot on ``robot/{id}/cmd``.

    swarm send r1 stop                  stop and hold (until resume)
    swarm send r1 resume                back to the robot's own behaviour
    swarm send r1 velocity 0.05 0.3     v (m/s) and w (rad/s), repeated for --for seconds, then stop
    swarm send r1 waypoint 0.2 0.1 --frame beacon    drive to a point (frame: robot, beacon, global)
    swarm send r1 trajectory square --size 1.0       the paper's straight, square or semicircle, from here

A robot obeys a velocity command only for its command timeout (0.3 s by default), so this
repeats it at 10 Hz: when the sender stops, the robot stops.
"""

from __future__ import annotations

import argparse
import math
import threading
import time

from swarm.core.errors import ConfigError
from swarm.core.keys import Keys, check_id
from swarm.core.messages import Command
from swarm.core.runtime import msgpack_publisher
from swarm.core.schema import encode
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("id", metavar="ID", help="robot id")
    p.add_argument("kind", choices=["stop", "resume", "velocity", "waypoint", "trajectory"], help="what to send")
    p.add_argument("values", nargs="*", metavar="N",
                   help="velocity: V W (m/s, rad/s); waypoint: X Y (m); trajectory: straight|square|semicircle")
    p.add_argument("--size", type=float, default=1.0,
                   help="trajectory: length of a straight, side of a square, diameter of a semicircle (m; default 1)")
    p.add_argument("--direction", choices=["left", "right"], default="left", help="trajectory: turning side")
    p.add_argument("--for", dest="duration", type=float, default=1.0,
                   help="velocity: seconds to keep sending it (default: 1)")
    p.add_argument("--rate", type=float, default=10.0, help="velocity: sends per second (default: 10)")
    p.add_argument("--frame", choices=["robot", "beacon", "global"], default="beacon",
                   help="waypoint: frame of X Y; trajectory: frame it is laid out in (default: beacon)")
    add_zenoh_arguments(p)


SHAPES = ("straight", "square", "semicircle")


def build(args: argparse.Namespace, t_ns: int) -> Command:
    need = {"velocity": 2, "waypoint": 2, "trajectory": 1}.get(args.kind, 0)
    if len(args.values) != need:
        what = {"velocity": "V W", "waypoint": "X Y", "trajectory": "a shape"}.get(args.kind, "no values")
        raise ConfigError(f"swarm send {args.kind} takes {what}, got {len(args.values)} value(s)")
    if args.kind == "trajectory":
        if args.values[0] not in SHAPES:
            raise ConfigError(f"trajectory shape {args.values[0]!r} is not one of {', '.join(SHAPES)}")
        if not (math.isfinite(args.size) and 0.01 <= args.size <= 20.0):
            raise ConfigError(f"--size must be within [0.01, 20] metres, got {args.size}")
        return Command(t=t_ns, kind="trajectory", shape=args.values[0], size=args.size,
                       frame="global" if args.frame == "global" else "beacon",
                       direction=args.direction)
    try:
        values = [float(v) for v in args.values]
    except ValueError:
        raise ConfigError(f"values must be numbers, got {args.values}") from None
    if not all(math.isfinite(v) for v in values):
        raise ConfigError(f"values must be finite numbers, got {values}")
    if args.kind == "velocity":
        return Command(t=t_ns, kind="velocity", v=values[0], w=values[1])
    if args.kind == "waypoint":
        return Command(t=t_ns, kind="waypoint", x=values[0], y=values[1], frame=args.frame)
    return Command(t=t_ns, kind=args.kind)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    check_id(args.id, "robot id")
    build(args, time.time_ns())  # validate before connecting
    if not args.rate >= 5.0:
        raise ConfigError(f"--rate must be at least 5 per second (a robot holds a velocity command 0.3 s), "
                          f"got {args.rate}")
    zopts = zenoh_options_from_args(args)
    with open_session(zopts, "tool", retry_for=2.0) as session:
        pub = msgpack_publisher(session, Keys(zopts.prefix).robot_cmd(args.id), block=True)
        try:
            if args.kind != "velocity":
                pub.put(encode(build(args, time.time_ns())))
                return
            end = time.monotonic() + args.duration
            while not stop.is_set() and time.monotonic() < end:
                pub.put(encode(build(args, time.time_ns())))
                stop.wait(1.0 / args.rate)
            pub.put(encode(Command(t=time.time_ns(), kind="stop")))
        finally:
            pub.undeclare()
