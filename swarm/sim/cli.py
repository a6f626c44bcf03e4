"""``swarm sim``: the simulated world."""

from __future__ import annotations

import argparse
import threading
from typing import TYPE_CHECKING

from swarm.core.camera import load_camera
from swarm.core.daemon import run_daemon
from swarm.core.keys import Keys
from swarm.core.runtime import BadInput, configure_logging
from swarm.core.session import add_zenoh_arguments, zenoh_options_from_args
from swarm.sim.daemon import SimDaemon
from swarm.sim.profiles import layer_sim_config

if TYPE_CHECKING:
    import zenoh


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", default=None, help="simulator id (default: sim)")
    p.add_argument("--config", metavar="FILE.yaml", help="sim config file (keys of swarm.sim.config.SimConfig)")
    p.add_argument("--robots", type=int, metavar="N", help="simulate robots r1..rN (default: 4)")
    p.add_argument("--seed", type=int, help="seed of start poses, ceiling texture and noise (default: 0)")
    p.add_argument("--camera-file", metavar="CAMERA.yaml", help="the robots' camera (default: reference 640x480)")
    p.add_argument("--profile", choices=["realistic", "ideal"], default=None,
                   help="realistic (default): LEDs on their own clocks, jitter, dropped frames, lens distortion, "
                        "JPEG, moving glare...; ideal: all of that off, for debugging (swarm.sim.profiles)")
    p.add_argument("--log-level", default="INFO")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="config overrides, e.g. camera_hz=5 beacon.pose=[1.5,1.5,0] arena=[0,0,4,4]")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    robots = None if args.robots is None else tuple(f"r{i}" for i in range(1, args.robots + 1))
    config = layer_sim_config(
        file=args.config,
        flags={"id": args.id, "robots": robots, "seed": args.seed, "camera_file": args.camera_file,
               "profile": args.profile},
        overrides=args.overrides,
    )
    camera_info = load_camera(config.camera_file)
    zopts = zenoh_options_from_args(args)
    log = configure_logging("sim", args.log_level)

    def make(session: zenoh.Session) -> SimDaemon:
        return SimDaemon(session=session, config=config, camera_info=camera_info, keys=Keys(zopts.prefix),
                         bad_input=BadInput(log), log=log)

    run_daemon(stop, role="sim", zopts=zopts, log=log, make=make,
               running=f"sim {config.id} running ({config.profile} world): robots {', '.join(config.robots)}, "
                       f"arena {config.arena}, beacon at {config.beacon.pose}")
