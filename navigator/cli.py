"""``swarm navigator --id ID``: the navigator's daemon."""

from __future__ import annotations

import argparse
import threading
from typing import TYPE_CHECKING

from navigator.body import BodyParams, NavigatorBody
from navigator.config import NavigatorConfig
from navigator.daemon import NavigatorDaemon
from navigator.external_fix import SimTruthFix
from navigator.projector import ImageFileProjector, NoProjector, Projector, SimProjector
from robot.sim_hardware import SimMotorController
from swarm.core.beacon import BeaconGeometry
from swarm.core.config import layer_config
from swarm.core.daemon import run_daemon
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2
from swarm.core.keys import Keys, check_id
from swarm.core.runtime import BadInput, configure_logging
from swarm.core.session import add_zenoh_arguments, open_session, zenoh_options_from_args

if TYPE_CHECKING:
    import zenoh


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", required=True, help="navigator id, [A-Za-z0-9_-]{1,32}")
    p.add_argument("--beacon-id", help="id of the beacon it projects (default: b1)")
    p.add_argument("--config", metavar="FILE.yaml", help="navigator config file (keys of NavigatorConfig)")
    p.add_argument("--log-level", default="INFO")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="config overrides, e.g. beacon_pose=[1.5,1.5,0.5236] ceiling=2.7; a mobile navigator in the "
                        "simulator: motion.kind=sim projector.output=sim 'motion.plan=[[1.5,1.5,0,20],[2,1.5,0,20]]' "
                        "(stops: beacon X, Y, Phi in G and dwell s)")
    add_zenoh_arguments(p)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    check_id(args.id, "navigator id")
    config = layer_config(NavigatorConfig(), file=args.config,
                          flags={"id": args.id, "beacon_id": args.beacon_id}, overrides=args.overrides)
    check_id(config.beacon_id, "beacon id")
    BeaconGeometry(config.a, config.b, config.r)  # a bad geometry fails here, before connecting
    check_motion(config)
    zopts = zenoh_options_from_args(args)
    log = configure_logging(f"navigator.{config.id}", args.log_level)

    def make(session: zenoh.Session) -> NavigatorDaemon:
        keys, bad = Keys(zopts.prefix), BadInput(log)
        m = config.motion
        body = fixes = None
        if m.kind == "sim":
            motors = SimMotorController(session=session, keys=keys, robot_id=config.id, bad_input=bad)
            start = Pose2(*m.plan[0][:3]) if m.plan else Pose2(*config.beacon_pose)
            body = NavigatorBody(motors, start, BodyParams(wheel_base=m.wheel_base, speed=m.speed))
            if m.fix == "sim":
                fixes = SimTruthFix(session=session, keys=keys, navigator_id=config.id, bad_input=bad,
                                    sigma_xy=m.fix_sigma_xy, sigma_theta=m.fix_sigma_theta, period=m.fix_period,
                                    seed=m.seed)
        return NavigatorDaemon(session=session, config=config, keys=keys, bad_input=bad, log=log, body=body,
                               projector=make_projector(config, session, keys), fixes=fixes,
                               out_session=open_session(zopts, "navigator"))

    run_daemon(stop, role="navigator", zopts=zopts, log=log, make=make,
               running=f"navigator {config.id} running: beacon {config.beacon_id} at {config.beacon_pose} in G, "
                       f"ceiling {config.ceiling:.2f} m")


def check_motion(config: NavigatorConfig) -> None:
    """A mobile navigator's config is whole before it connects: a plan needs a body, a body a projector."""
    m, out = config.motion, config.projector.output
    if m.plan and m.kind == "fixed":
        raise ConfigError("motion.plan needs a body that drives: motion.kind=sim")
    if m.kind == "sim" and out == "none":
        raise ConfigError("a mobile navigator (motion.kind=sim) projects its beacon: projector.output=sim or file:PATH")
    if not (out in ("none", "sim") or out.startswith("file:")):
        raise ConfigError(f"projector.output {out!r}: none, sim or file:PATH.png")


def make_projector(config: NavigatorConfig, session: zenoh.Session, keys: Keys) -> Projector:
    p = config.projector
    if p.output == "sim":
        return SimProjector(session=session, keys=keys, navigator_id=config.id)
    if p.output.startswith("file:"):
        return ImageFileProjector(p.output.removeprefix("file:"), width=p.width, height=p.height,
                                  pixels_per_metre=p.pixels_per_metre)
    return NoProjector()
