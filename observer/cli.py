"""``swarm observer``: the fixed overhead camera's tools and daemon.

    swarm observer calibrate --points u,v,x,y --points ... --out H.yaml [--origin u,v] [--direction u,v]
    swarm observer calibrate-colors VIDEO --keys KEYS.yaml --homography H.yaml --out COLOURS.yaml [--fps FPS]
    swarm observer keys --robots N [--out KEYS.yaml] [--fps FPS] [--prefix r]
    swarm observer run ...

calibrate: H_image_to_world from four or more image points (u, v pixels) and their world points
(x, y metres, on the LED plane), least squares; --origin makes that image point the world origin
and --direction (with --origin) the direction from it towards that image point the world +x axis
(the paper's click-and-drag adjustment). Writes the YAML of conventions.md and prints one JSON
line: {"points": N, "rms_m": ..., "max_m": ..., "rms_px": ..., "out": "H.yaml"} (errors of the fit,
before any adjustment).

calibrate-colors: learns the blue/green classifier (logistic regression on B, G) from a clip of
robots with known blink codes: the robots are identified with the default classifier, and every
spot of an identified robot is labelled with the colour its code and phase say it showed. Prints one
JSON line with the sample counts and accuracies.

keys: designs blink codes for real LEDs (observer.blink_codes.generate_blink_codes: intervals of at
least two frames, no code turning into another under a one-frame slip) and writes the keys file
(to stdout without --out); prints one JSON line on stderr with the capacity: the longest period
and the frames needed to identify the slowest code.

run: the live observer daemon. Frames from the simulator's overhead camera (``--camera sim``,
the default) or an OpenCV source (a device index, a video file, a URL); every identified robot
on ``observer/{id}/track/{robot}``; robots' odometry fused into the heading; a liveliness token
and ``observer/{id}/status``.

    swarm observer run --id o1 --keys KEYS.yaml --homography H.yaml [--camera sim|0|clip.mp4]
                       [--camera-file CAMERA.yaml] [--colours COLOURS.yaml] [--http 127.0.0.1:8080]
                       [--connect ENDPOINT]

--camera-file gives the camera's lens (camera_info YAML, as `swarm calibrate camera` writes it);
H_image_to_world is then on undistorted pixels, and spots, clicks on the page and the overlay go
through the lens.

With --http: a web page with the live video augmented with what each robot publishes (viz
layers, symbols, logs), class toggles, click a robot to stop or resume it, drag from a robot to
a floor point to send it a waypoint in its own frame, and H_image_to_world calibrated from points
clicked in the page (or the world origin and +x axis set by a click and drag); a calibration is
used at once and saved to the --homography file (the previous one kept as FILE.bak).
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from observer.blink_codes import blink_code_capacity, dump_blink_codes, generate_blink_codes, load_blink_codes
from observer.colours import ColourClassifier, fit_colour_classifier, load_colours, save_colours
from observer.daemon import ObserverConfig, ObserverDaemon, SimOverheadCamera
from observer.homography import (
    adjust_world_frame,
    calibrate_homography,
    calibration_errors,
    load_homography,
    save_homography,
)
from observer.observer import Observer, ObserverParams
from observer.video import open_video
from observer.web import ObserverWeb, parse_http_address
from observer.web.auth import PageAuth, ensure_token_file
from observer.web.guard import is_loopback
from observer.web.server import tls_context
from swarm.core.camera import load_camera_info
from swarm.core.daemon import run_daemon
from swarm.core.errors import ConfigError
from swarm.core.keys import Keys, check_id
from swarm.core.progress import Progress
from swarm.core.runtime import BadInput, configure_logging
from swarm.core.session import add_zenoh_arguments, zenoh_options_from_args

if TYPE_CHECKING:
    import zenoh

    from swarm.core.camera import CameraInfo


def _pair(text: str, what: str) -> tuple[float, float]:
    try:
        a, b = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what} must be two numbers u,v, got {text!r}") from None
    return a, b


def _point(text: str) -> tuple[float, float, float, float]:
    try:
        u, v, x, y = (float(s) for s in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"a point is u,v,x,y (pixels, metres), got {text!r}") from None
    return u, v, x, y


CAMERA_FILE_HELP = ("the camera's lens (camera_info YAML, from `swarm calibrate camera`): H_image_to_world is then "
                    "on undistorted pixels (default: no distortion)")


def load_lens(path: str | None) -> CameraInfo | None:
    """The lens of ``--camera-file``, or None."""
    if not path:
        return None

    return load_camera_info(path)


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="observer_command", metavar="SUBCOMMAND")
    sub.required = True
    cal = sub.add_parser("calibrate", help="H_image_to_world from 4+ image/world point pairs",
                         description="H_image_to_world from four or more image points and their world points.")
    cal.add_argument("--points", action="append", type=_point, required=True, metavar="u,v,x,y",
                     help="an image point (pixels) and its world point (metres); give it 4 or more times")
    cal.add_argument("--out", required=True, metavar="H.yaml", help="where to write the homography")
    cal.add_argument("--origin", type=lambda s: _pair(s, "--origin"), metavar="u,v",
                     help="image point that becomes the world origin")
    cal.add_argument("--direction", type=lambda s: _pair(s, "--direction"), metavar="u,v",
                     help="image point towards which the world +x axis points from --origin")
    cal.set_defaults(_observer_main=_calibrate)
    col = sub.add_parser("calibrate-colors", aliases=["calibrate-colours"],
                         help="learn the blue/green classifier from a clip with known blink codes",
                         description="Learn the blue/green LED classifier from a clip of robots with known "
                                     "blink codes.")
    col.add_argument("video", metavar="VIDEO", help="overhead video of the robots blinking their codes")
    col.add_argument("--keys", required=True, metavar="KEYS.yaml", help="the keys file: the robots' blink codes")
    col.add_argument("--homography", required=True, metavar="H.yaml", help="H_image_to_world YAML")
    col.add_argument("--out", required=True, metavar="COLOURS.yaml", help="where to write the classifier")
    col.add_argument("--fps", type=float, metavar="FPS", help="frame rate, when the video's own is missing")
    col.add_argument("--camera-file", metavar="CAMERA.yaml", help=CAMERA_FILE_HELP)
    col.set_defaults(_observer_main=_calibrate_colours)
    design = sub.add_parser("keys", help="design blink codes for N robots and print their capacity",
                            description="Design blink codes for real LEDs (intervals >= 2 frames, distinct under a "
                                        "one-frame slip); write the keys file and print how long identification "
                                        "takes.")
    design.add_argument("--robots", type=int, required=True, metavar="N", help="how many robots")
    design.add_argument("--out", metavar="KEYS.yaml", help="where to write the keys file (default: standard output)")
    design.add_argument("--fps", type=float, metavar="FPS", help="the observer camera's nominal frame rate, written "
                        "with each code (codes count its frames)")
    design.add_argument("--prefix", default="r", help="robot ids are PREFIX1 .. PREFIXN (default: r)")
    design.set_defaults(_observer_main=_design_blink_codes)
    run = sub.add_parser("run", help="the live observer daemon: tracks on observer/{id}/track/{robot}",
                         description="The live observer daemon: identify and track every robot, publish tracks.")
    run.add_argument("--id", default="o1", help="observer id (default: o1)")
    run.add_argument("--keys", required=True, metavar="KEYS.yaml", help="the keys file: the robots' blink codes")
    run.add_argument("--homography", required=True, metavar="H.yaml", help="H_image_to_world of this camera")
    run.add_argument("--camera", default="sim",
                     help="sim (the simulator's overhead camera, default), a device index, a video file or URL")
    run.add_argument("--colours", "--colors", metavar="COLOURS.yaml", help="a trained colour classifier")
    run.add_argument("--camera-file", metavar="CAMERA.yaml", help=CAMERA_FILE_HELP)
    run.add_argument("--http", metavar="HOST:PORT",
                     help="serve the augmented live view and commands on this address (e.g. 127.0.0.1:8080)")
    run.add_argument("--http-name", dest="http_names", action="append", default=[], metavar="NAME",
                     help="a name the page is reached by besides its address (the device's DNS name; repeatable): "
                          "requests naming another Host, or sent from another site's page (Origin), are refused")
    run.add_argument("--http-commands", action="store_true",
                     help="the page may command robots (click to stop or resume, drag for a waypoint) and calibrate "
                          "H (default: it only shows)")
    run.add_argument("--http-token-file", metavar="FILE",
                     help="the page's login token (first line, at least 16 characters, a file only its owner may "
                          "read; made with a new random token if it does not exist): the page asks for it once and "
                          "keeps a session cookie, a script sends 'Authorization: Bearer TOKEN'; needed when --http "
                          "is not on loopback, and with --http-commands on loopback too")
    run.add_argument("--http-cert", metavar="PEM",
                     help="serve the page over HTTPS with this certificate (with --http-key; a deployment in mtls "
                          "mode gives the observer's own when its page listens beyond loopback)")
    run.add_argument("--http-key", metavar="KEY", help="the private key of --http-cert")
    run.add_argument("--log-level", default="INFO")
    add_zenoh_arguments(run)
    run.set_defaults(_observer_main=_run)


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    args._observer_main(args, stop)


def _run(args: argparse.Namespace, stop: threading.Event) -> None:
    check_id(args.id, "observer id")
    http = parse_http_address(args.http) if args.http else None
    auth = PageAuth(token=ensure_token_file(args.http_token_file)) if args.http_token_file else None
    if http is not None and auth is None and not is_loopback(http[0]):
        raise ConfigError(f"--http {args.http}: a page beyond loopback commands robots and shows the arena to "
                          "whoever reaches it: give it a login with --http-token-file FILE")
    if bool(args.http_cert) != bool(args.http_key):
        raise ConfigError("--http-cert and --http-key go together (the page's certificate and its key)")
    tls = tls_context(args.http_cert, args.http_key) if args.http_cert else None
    if http is not None and auth is None and args.http_commands:
        raise ConfigError("--http-commands: a page that commands robots needs a login, on loopback too (any "
                          "process of any user of this machine reaches it): add --http-token-file FILE (made if "
                          "it does not exist)")
    codes = load_blink_codes(args.keys)
    H = load_homography(args.homography)
    colours = load_colours(args.colours) if args.colours else None
    if args.camera != "sim":
        raise ConfigError(f"camera {args.camera!r}: only the simulator's overhead camera (sim) is supported live "
                          "in this build; for a video file use `swarm observe`")
    lens = load_lens(args.camera_file)
    config = ObserverConfig(id=args.id, camera=args.camera, keys_file=args.keys, homography_file=args.homography,
                            colours_file=args.colours or "", camera_file=args.camera_file or "")
    zopts = zenoh_options_from_args(args)
    log = configure_logging(f"observer.{args.id}", args.log_level)
    bad = BadInput(log)

    def make(session: zenoh.Session) -> ObserverDaemon:
        keys = Keys(zopts.prefix)
        camera = SimOverheadCamera(session=session, keys=keys, observer_id=args.id, bad_input=bad)
        web = None
        observer = Observer(codes=codes, H_image_to_world=H, colours=colours, lens=lens)
        if http is not None:
            host, port = http
            # a calibration clicked in the page is used at once and saved to the --homography file
            web = ObserverWeb(session=session, keys=keys, observer_id=args.id, H_image_to_world=H,
                              host=host, port=port, bad_input=bad, log=log, homography_file=args.homography,
                              on_homography=observer.set_homography, lens=lens, names=args.http_names,
                              auth=auth, commands=args.http_commands, tls=tls)
            web.start()
            log.info("observer %s: live view on %s", args.id, web.url)
        return ObserverDaemon(session=session, config=config, camera=camera, observer=observer,
                              keys=keys, bad_input=bad, log=log, web=web)

    run_daemon(stop, role="observer", zopts=zopts, log=log, make=make,
               running=f"observer {args.id} running: {len(codes)} blink codes, camera {args.camera}")


def _calibrate(args: argparse.Namespace, stop: threading.Event) -> None:


    pts = np.array(args.points, dtype=np.float64)
    if args.direction is not None and args.origin is None:
        raise ConfigError("--direction needs --origin (the direction is from the origin point)")
    H = calibrate_homography(pts[:, :2], pts[:, 2:])
    err, err_px = calibration_errors(H, pts[:, :2], pts[:, 2:])
    if args.origin is not None:
        H = adjust_world_frame(H, args.origin, args.direction)
    save_homography(args.out, H)
    print(json.dumps({"points": len(pts), "rms_m": round(float(np.sqrt(np.mean(err**2))), 6),
                      "max_m": round(float(err.max()), 6), "rms_px": round(float(np.sqrt(np.mean(err_px**2))), 4),
                      "adjusted": args.origin is not None, "out": args.out}), flush=True)


def _design_blink_codes(args: argparse.Namespace, stop: threading.Event) -> None:


    del stop
    if args.fps is not None and not args.fps > 0:
        raise ConfigError(f"--fps must be a positive frame rate, got {args.fps}")
    codes = generate_blink_codes(args.robots, prefix=args.prefix, fps=args.fps)
    text = dump_blink_codes(codes)
    if args.out:
        try:
            Path(args.out).write_text(text)
        except OSError as exc:
            raise ConfigError(f"{args.out}: cannot write keys file ({exc.strerror})") from None
    else:
        sys.stdout.write(text)
    cap = blink_code_capacity(args.robots)
    fps = args.fps or 30.0
    print(json.dumps({**cap, "seconds_to_identify": round(cap["frames_to_identify"] / fps, 2), "fps": fps,
                      "out": args.out or "-"}), file=sys.stderr, flush=True)


def _calibrate_colours(args: argparse.Namespace, stop: threading.Event) -> None:


    codes = load_blink_codes(args.keys)
    H = load_homography(args.homography)
    cap, video_fps, count, _ = open_video(args.video)
    fps = args.fps or video_fps
    if not fps > 0:
        cap.release()  # type: ignore[attr-defined]
        raise ConfigError(f"{args.video}: the video gives no frame rate; pass --fps")
    observer = Observer(codes=codes, H_image_to_world=H, colours=ColourClassifier(), params=ObserverParams(fps=fps),
                        lens=load_lens(args.camera_file))
    colours: list[tuple[float, float, float]] = []
    labels: list[bool] = []
    robots: set[str] = set()
    progress = Progress(count, "calibrate-colors")
    frame_no = 0
    try:
        while not stop.is_set():
            ok, frame = cap.read()  # type: ignore[attr-defined]
            if not ok:
                break
            for r in observer.process(frame, frame_no / fps):
                if r.identified and r.expected is not None:
                    colours.append(r.bgr)
                    labels.append(r.expected == "blue")
                    robots.add(str(r.id))
            frame_no += 1
            progress.step()
    finally:
        progress.close()
        cap.release()  # type: ignore[attr-defined]
    if frame_no == 0:
        raise ConfigError(f"{args.video}: cannot read video (no frame could be decoded)")
    if not colours:
        raise ConfigError(f"{args.video}: no robot was identified with the default classifier in {frame_no} "
                          "frames; check the blink codes, the exposure (LEDs must be the brightest spots) and the fps")
    model = fit_colour_classifier(colours, labels)
    default_acc = float(np.mean((ColourClassifier().classify(colours) > 0) == np.array(labels)))
    save_colours(args.out, model)
    n_blue = int(sum(labels))
    print(json.dumps({"frames": frame_no, "robots": len(robots), "samples": len(labels), "blue": n_blue,
                      "green": len(labels) - n_blue, "accuracy": round(model.accuracy or 0.0, 6),
                      "default_accuracy": round(default_acc, 6), "out": args.out}), flush=True)
    if (model.accuracy or 0.0) < 0.95:
        print(f"swarm observer calibrate-colors: warning: training accuracy {model.accuracy:.3f} is low; "
              "the LED colours overlap in (B, G)", file=sys.stderr)
