"""``swarm up --experiment NAME``: the simulated swarm set up for one of the source paper's
experiments (swarm.recording.experiments), run, recorded, and stopped when it is done."""

from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path

from swarm.core.camera import CameraInfo, dump_camera_info
from swarm.core.errors import ConfigError, SwarmError
from swarm.core.keys import Keys
from swarm.core.session import ZenohOptions, open_session
from swarm.recording.experiments import EXPERIMENTS, as_built_camera, run_experiment


def set_up(args: argparse.Namespace, log_dir: Path) -> None:
    """``args`` for the experiment: its robots, idle at its start poses, their cameras as built
    (the file written into ``log_dir``; the robots keep the nominal one), no explorer, no observer."""
    exp = EXPERIMENTS.get(args.experiment)
    if exp is None:
        raise ConfigError(f"--experiment must be one of {', '.join(EXPERIMENTS)}, got {args.experiment!r}")
    args.robots = exp.robots
    args.explorer = "none"
    args.no_observer = True  # the experiments score the robots' own localization: no overhead camera needed
    args.robot_arg = [*args.robot_arg, "behaviour=idle"]
    camera = log_dir / "as_built_camera.yaml"
    camera.write_text(dump_camera_info(as_built_camera(CameraInfo.reference())))
    args.sim_arg = [*args.sim_arg, f"robot_starts={json.dumps(exp.starts_in_global())}", f"camera_file={camera}"]


def start(args: argparse.Namespace, log_dir: Path, stop: threading.Event) -> threading.Thread:
    """Run the experiment on a thread of its own; it sets ``stop`` when done (swarm up then stops)."""
    exp = EXPERIMENTS[args.experiment]
    out = Path(args.record) if args.record else log_dir / f"{exp.name}.mcap"

    def body() -> None:
        try:
            with open_session(ZenohOptions(connect=(args.listen,), prefix=args.prefix), "tool") as session:
                stats = run_experiment(session, Keys(args.prefix), exp, out, stop)
            print(f"experiment {exp.name}: {stats.line()} into {out}\n"
                  f"  evaluate: swarm eval {out} --tasks trajectory --out {out.with_suffix('')}-eval", flush=True)
        except SwarmError as exc:
            print(f"experiment {exp.name}: {type(exc).__name__}: {exc}", file=sys.stderr, flush=True)
        finally:
            stop.set()

    thread = threading.Thread(target=body, name="experiment", daemon=True)
    thread.start()
    return thread
