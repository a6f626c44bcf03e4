"""``swarm send ID COMMAND``: command a robot on ``robot/{id}/cmd``.

    swarm send r1 stop                  stop and hold (until resume)
    swarm send r1 resume                back to the robot's own behaviour
    swarm send r1 velocity 0.05 0.3     v (m/s) and w (rad/s), repeated for --for seconds, then stop
    swarm send r1 waypoint 0.2 0.1 --frame beacon    drive to a point (frame: robot, beacon, global)
    swarm send r1 trajectory square --size 1.0       the paper's straight, square or semicircle, from here
    swarm send r1 goto-site s8          over the sites map's edges from the site it is at, and home there

A robot obeys a velocity command only for its command timeout (0.3 s by default), so this
repeats it at 10 Hz: when the sender stops, the robot stops.

The robot acknowledges the command (the first of a velocity stream): its answer is printed as one
JSON line ({"id": ..., "kind": ..., "result": "done"}). No answer within --ack-timeout (1 s) is an
error (``AckError``, exit 1): zenoh drops a put silently when no route or no right lets it
through, so only the robot's answer says the command arrived. A refusal is an error too.
"""

from __future__ import annotations

import argparse
import math
import threading
import time
from dataclasses import replace

from robot.sites.model import check_name
from swarm.cli.jsonout import dumps
from swarm.core.acks import ACK_TIMEOUT_S, AckWaiter, new_command_id
from swarm.core.errors import AckError, ConfigError
from swarm.core.keys import Keys, check_id
from swarm.core.messages import Command
from swarm.core.runtime import msgpack_publisher
from swarm.core.schema import encode
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("id", metavar="ID", help="robot id")
    p.add_argument("kind", choices=["stop", "resume", "velocity", "waypoint", "trajectory", "goto-site"],
                   help="what to send")
    p.add_argument("values", nargs="*", metavar="N",
                   help="velocity: V W (m/s, rad/s); waypoint: X Y (m); trajectory: straight|square|semicircle; "
                        "goto-site: SITE")
    p.add_argument("--size", type=float, default=1.0,
                   help="trajectory: length of a straight, side of a square, diameter of a semicircle (m; default 1)")
    p.add_argument("--direction", choices=["left", "right"], default="left", help="trajectory: turning side")
    p.add_argument("--for", dest="duration", type=float, default=1.0,
                   help="velocity: seconds to keep sending it (default: 1)")
    p.add_argument("--rate", type=float, default=10.0, help="velocity: sends per second (default: 10)")
    p.add_argument("--frame", choices=["robot", "beacon", "global"], default="beacon",
                   help="waypoint: frame of X Y; trajectory: frame it is laid out in (default: beacon)")
    p.add_argument("--ack-timeout", type=float, default=ACK_TIMEOUT_S, metavar="S",
                   help=f"seconds to wait for the robot's acknowledgement (default: {ACK_TIMEOUT_S:g})")
    add_zenoh_arguments(p)


SHAPES = ("straight", "square", "semicircle")


def build(args: argparse.Namespace, t_ns: int) -> Command:
    need = {"velocity": 2, "waypoint": 2, "trajectory": 1, "goto-site": 1}.get(args.kind, 0)
    if len(args.values) != need:
        what = {"velocity": "V W", "waypoint": "X Y", "trajectory": "a shape", "goto-site": "a site"}.get(
            args.kind, "no values")
        raise ConfigError(f"swarm send {args.kind} takes {what}, got {len(args.values)} value(s)")
    if args.kind == "goto-site":
        return Command(t=t_ns, kind="goto-site", site=check_name(args.values[0]))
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
    if not 0.0 < args.ack_timeout <= 60.0:
        raise ConfigError(f"--ack-timeout must be in (0, 60] seconds, got {args.ack_timeout}")
    with open_session(zopts, "tool", retry_for=2.0) as session:
        keys = Keys(zopts.prefix)
        acks = AckWaiter(session, keys, robot=args.id)  # before the put: an early answer is kept
        pub = msgpack_publisher(session, keys.robot_cmd(args.id), block=True)
        try:
            first = replace(build(args, time.time_ns()), id=new_command_id("send"))
            pub.put(encode(first))
            answer = acks.wait(first.id or "", args.ack_timeout)
            if answer is None:
                raise AckError(f"robot {args.id}: {args.kind} not acknowledged in {args.ack_timeout:g} s (is it "
                                      "running, reachable, and may this principal command it?)")
            print(dumps({"id": args.id, "command": answer.id, "kind": answer.kind, "result": answer.result,
                         **({"reason": answer.reason} if answer.reason else {})}), flush=True)
            if answer.result != "done":
                raise AckError(f"robot {args.id} refused {args.kind}: {answer.reason}")
            if args.kind != "velocity":
                return
            end = time.monotonic() + args.duration
            while not stop.is_set() and time.monotonic() < end:
                pub.put(encode(build(args, time.time_ns())))
                stop.wait(1.0 / args.rate)
            pub.put(encode(Command(t=time.time_ns(), kind="stop")))
        finally:
            pub.undeclare()
            acks.close()
