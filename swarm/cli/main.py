"""``swarm``: entry point and subcommand dispatch.

Every subcommand module offers ``add_arguments(parser)`` and ``main(args, stop)``; ``stop`` is
set by SIGTERM or SIGINT. Only the subcommand asked for is imported (``swarm --help`` and each
``swarm CMD`` stay fast: the roles, OpenCV and zenoh load only where they are used), so a
subcommand module imports what it needs at its top. A SwarmError becomes one line on stderr and exit 1; a bad flag one
line and exit 2.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from typing import NoReturn

from swarm import __version__
from swarm.core.runtime import run_main

# name -> (module, one-line help)
COMMANDS: dict[str, tuple[str, str]] = {
    "up": ("swarm.cli.up", "start and supervise a deployment's daemons on this host, or the simulated swarm"),
    "deploy": ("swarm.cli.deploy", "check a deployment file and render the zenoh configs of a host's processes"),
    "certs": ("swarm.cli.certs", "a CA and a certificate per principal of a deployment (mutual TLS)"),
    "router": ("swarm.cli.router", "a zenoh router, embedded in this process"),
    "sim": ("swarm.sim.cli", "the simulated world: robots' kinematics, beacon, rendered camera frames"),
    "robot": ("robot.cli", "one robot's daemon: camera, beacon localization, drive, publishing"),
    "navigator": ("navigator.cli", "the navigator's daemon: beacon, global poses, swarm state"),
    "observer": ("observer.cli", "fixed-camera LED tracking: run (the daemon), calibrate, calibrate-colors"),
    "ls": ("swarm.cli.inspect_ls", "list the daemons alive on the zenoh network"),
    "ps": ("swarm.cli.ps", "what runs where: every daemon's host, pid, uptime, restarts and health"),
    "get": ("swarm.cli.inspect_get", "query a key (e.g. swarm/state) and print the replies as JSON"),
    "echo": ("swarm.cli.inspect_echo", "print every sample on a key expression, one JSON line each"),
    "send": ("swarm.cli.send", "command a robot: stop, resume, velocity V W, waypoint X Y"),
    "plan": ("swarm.cli.plan", "give a mobile navigator new stops: swarm plan n1 PLAN.yaml"),
    "coverage": ("swarm.cli.coverage", "the effective localization area of a beacon, as numbers and a plot"),
    "locate": ("swarm.cli.locate", "offline: beacon-frame pose from upward-camera images, one JSON line each"),
    "sites": ("swarm.cli.sites", "offline: place recognition from ceiling images (learn, recognize)"),
    "observe": ("swarm.cli.observe", "offline: LED tracking and identification over a video file"),
    "record": ("swarm.cli.record", "record samples on key expressions into an MCAP file (Foxglove opens it)"),
    "replay": ("swarm.cli.replay", "put a recorded MCAP run back on zenoh, with its original timing"),
    "foxglove": ("swarm.cli.foxglove", "the running swarm live in the Foxglove app, over its WebSocket"),
    "eval": ("swarm.cli.eval", "a recorded run's localization errors, in the paper's tables and figures"),
    "calibrate": ("swarm.cli.calibrate", "chessboard camera calibration to a camera_info YAML"),
}


class OneLineErrorParser(argparse.ArgumentParser):
    """argparse that reports a bad flag on one line (and where to look), exit 2."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The parser, with the full flags of ``command`` only (its module imported); every other
    subcommand is listed with its one-line help. ``None``: all of them in full (docs, tests)."""
    parser = OneLineErrorParser(
        prog="swarm",
        description="Indoor swarm-robot runtime over zenoh: ceiling-beacon localization, navigator, "
                    "simulation and inspection tools. `swarm up` starts the simulated demo.",
    )
    parser.add_argument("--version", action="version", version=f"swarm {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=OneLineErrorParser)
    sub.required = True
    for name, (module_name, help_text) in COMMANDS.items():
        if command is not None and name != command:
            sub.add_parser(name, help=help_text, description=help_text)
            continue
        module = importlib.import_module(module_name)
        sp = sub.add_parser(name, help=help_text, description=(module.__doc__ or help_text).strip(),
                            formatter_class=argparse.RawDescriptionHelpFormatter)
        module.add_arguments(sp)
        sp.set_defaults(_main=module.main)
    return parser


def chosen_command(argv: list[str]) -> str:
    """The subcommand ``argv`` names (its first word that is not a flag), or "" for none known."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in COMMANDS else ""
    return ""


def main(argv: list[str] | None = None) -> int:
    words = sys.argv[1:] if argv is None else argv
    args = build_parser(chosen_command(words)).parse_args(words)
    code = run_main(lambda stop: args._main(args, stop))
    sys.stdout.flush()
    return code
