"""``swarm robot --id ID``: one robot's daemon."""

from __future__ import annotations

import argparse
import threading
from typing import TYPE_CHECKING, get_args

from robot.cameras import open_camera
from robot.config import Behaviour, RobotConfig
from robot.daemon import RobotDaemon
from robot.serial_motors import SerialMotorController
from robot.sim_hardware import SimCamera, SimMotorController
from swarm.core.camera import load_camera
from swarm.core.config import layer_config
from swarm.core.daemon import run_daemon
from swarm.core.errors import ConfigError
from swarm.core.keys import Keys, check_id
from swarm.core.runtime import BadInput, configure_logging
from swarm.core.session import add_zenoh_arguments, resolve, zenoh_options_from_args

if TYPE_CHECKING:  # the daemon's modules (OpenCV, numpy) load only when the daemon runs
    import zenoh

    from robot.hardware import Camera, MotorController
    from swarm.core.camera import CameraInfo


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--id", required=True, help="robot id, [A-Za-z0-9_-]{1,32}")
    p.add_argument("--config", metavar="FILE.yaml", help="robot config file (keys of robot.config.RobotConfig)")
    p.add_argument("--camera-file", metavar="CAMERA.yaml", help="camera_info YAML (default: the packaged "
                   "reference camera, 640x480)")
    p.add_argument("--camera", help="camera source: sim (default: the simulator's frames), a device index or "
                   "path, a URL, a video file, folder:DIR")
    p.add_argument("--motors", help="motor controller: sim (default: the simulator's wheels over zenoh) or a "
                   "serial URL: /dev/ttyUSB0, socket://127.0.0.1:PORT, loop://")
    p.add_argument("--behaviour", choices=get_args(Behaviour),
                   help="what the robot does on its own (default: wander; tour: visits tour.stops)")
    p.add_argument("--log-level", default="INFO", help="DEBUG, INFO, WARNING, ERROR (default: INFO)")
    p.add_argument("overrides", nargs="*", metavar="KEY=VALUE",
                   help="config overrides applied last, e.g. drive.v_max=0.1 wander.radius=0.6")
    add_zenoh_arguments(p)


def make_hardware(
    config: RobotConfig, session: zenoh.Session, keys: Keys, bad: BadInput, camera_info: CameraInfo
) -> tuple[Camera, MotorController]:
    """The camera and motor controller the config names.

    camera: ``sim`` (the simulator's frames) or an OpenCV source (robot.cameras.open_camera: a
    device index or path, a URL, a video file, ``folder:DIR``); motors: ``sim`` (the simulator's
    wheels over zenoh) or a serial port URL for the motor controller protocol (``/dev/ttyUSB0``,
    ``socket://HOST:PORT`` such as the simulator's controllers, ``loop://``).
    """

    camera: Camera
    motors: MotorController
    if config.camera == "sim":
        camera = SimCamera(session=session, keys=keys, robot_id=config.id, bad_input=bad)
    else:
        camera = open_camera(config.camera, width=camera_info.width, height=camera_info.height)
    if config.motors == "sim":
        motors = SimMotorController(session=session, keys=keys, robot_id=config.id, bad_input=bad)
    else:
        try:
            motors = SerialMotorController(config.motors, command_timeout=config.drive.cmd_timeout)
        except BaseException:
            camera.close()
            raise
    return camera, motors


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    check_id(args.id, "robot id")
    config = layer_config(
        RobotConfig(),
        file=args.config,
        flags={"id": args.id, "camera_file": args.camera_file, "camera": args.camera,
               "motors": args.motors, "behaviour": args.behaviour},
        overrides=args.overrides,
    )
    camera_info = load_camera(config.camera_file)
    h_cam = config.h_cam if config.h_cam is not None else (camera_info.h_cam if camera_info.h_cam is not None else 0.07)
    if not config.beacon.ceiling > h_cam:
        raise ConfigError(f"beacon.ceiling {config.beacon.ceiling} m must be above the camera (h_cam {h_cam} m)")
    zopts = zenoh_options_from_args(args)
    keys = Keys(zopts.prefix)
    log = configure_logging(f"robot.{config.id}", args.log_level)
    bad = BadInput(log)

    def make(session: zenoh.Session) -> RobotDaemon:
        camera, motors = make_hardware(config, session, keys, bad, camera_info)
        client = resolve(zopts, "robot")[0] == "client"  # a client reaches the swarm through its router only
        return RobotDaemon(session=session, config=config, camera_info=camera_info, camera=camera, motors=motors,
                           keys=keys, bad_input=bad, log=log,
                           router_link=(lambda: bool(session.info.routers_zid())) if client else None)

    run_daemon(stop, role="robot", zopts=zopts, log=log, make=make,
               running=f"robot {config.id} running (camera {config.camera}, motors {config.motors})")
