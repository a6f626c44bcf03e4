"""``swarm locate IMAGE...``: the robot's beacon-frame pose from upward-camera images, offline.

    swarm locate f001.png f002.png --camera CAMERA.yaml --ceiling 2.70 [--cam-height 0.07]
                 [--beacon 0.45,0.30,0.04] [--method disks|paper]

Prints one JSON object per image, in input order:
{"image": ..., "ok": true, "x": ..., "y": ..., "theta": ..., "points": {"N": [u, v], ...}, "ms": ...}
or {"image": ..., "ok": false, "reason": "no beacon: ..."}. ``ms`` is the locator's time for that
image, decoding excluded. Exit 0 when every image was read; an unreadable image gets a line with
"reason": "unreadable image" and one line on stderr, and the exit code is then 1.
An image of another resolution than the camera file's, with the same aspect ratio, is taken as
the same camera binned (K scaled); one of another aspect ratio gets "ok": false and the reason.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from typing import TYPE_CHECKING

import cv2
import numpy as np

from robot.beacon_locator import BeaconFix
from robot.locators import make_locator, synthetic_frame
from swarm.cli.jsonout import dumps
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera, load_camera_info
from swarm.core.errors import CameraFileError, ConfigError, UnreadableImages
from swarm.core.progress import Progress

if TYPE_CHECKING:
    from robot.locators import Locator


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("images", nargs="+", metavar="IMAGE", help="upward-camera images (any format OpenCV reads)")
    p.add_argument("--camera", required=True, metavar="CAMERA.yaml", help="camera_info YAML of the camera")
    p.add_argument("--ceiling", required=True, type=float, metavar="H", help="ceiling height above the floor (m)")
    p.add_argument("--cam-height", type=float, metavar="h",
                   help="camera height above the floor (m; default: h_cam in the camera file, else 0.07)")
    p.add_argument("--beacon", default="0.45,0.30,0.04", metavar="A,B,R",
                   help="beacon altitude, base and disk radius in metres (default: 0.45,0.30,0.04)")
    p.add_argument("--method", default="disks", choices=["disks", "paper"],
                   help="disks: this project's locator (default); paper: Duan et al. 2023 as written")


def main(args: argparse.Namespace, stop: threading.Event) -> None:


    geometry = BeaconGeometry.parse(args.beacon)
    info = load_camera_info(args.camera)
    if not (math.isfinite(args.ceiling) and args.ceiling > 0):
        raise ConfigError(f"--ceiling must be a positive height in metres, got {args.ceiling}")
    if args.cam_height is not None and not (math.isfinite(args.cam_height) and 0 <= args.cam_height < args.ceiling):
        raise ConfigError(f"--cam-height must be in [0, ceiling), got {args.cam_height}")
    locators: dict[tuple[int, int], Locator] = {}

    def locator_for(width: int, height: int) -> Locator:
        if (width, height) not in locators:
            if abs(width / height - info.width / info.height) > 0.01:
                raise CameraFileError(
                    f"{args.camera}: images are {width}x{height} but the camera is {info.width}x{info.height}"
                    " (another aspect ratio: not the same camera)")
            camera = UpwardCamera(info if (width, height) == (info.width, info.height) else info.scaled(width, height),
                                  h_cam=args.cam_height)
            if not args.ceiling > camera.h_cam:
                raise ConfigError(f"--ceiling {args.ceiling} must be above the camera ({camera.h_cam} m)")
            locator = make_locator(args.method, camera=camera, geometry=geometry, ceiling_height=args.ceiling)
            locator.locate(synthetic_frame(camera, geometry, args.ceiling))  # one-time costs stay out of `ms`
            locators[(width, height)] = locator
        return locators[(width, height)]

    unreadable = 0
    progress = Progress(len(args.images), "locate")
    for path in args.images:
        if stop.is_set():
            break
        image = cv2.imread(path, cv2.IMREAD_GRAYSCALE)
        name = path  # as given, so lines match the command line
        if image is None:
            unreadable += 1
            print(f"swarm locate: cannot read image {path}", file=sys.stderr)
            print(dumps({"image": name, "ok": False, "reason": "unreadable image"}), flush=True)
            progress.step()
            continue
        try:
            locator = locator_for(image.shape[1], image.shape[0])
        except CameraFileError as exc:  # another camera: this image has no answer, the others may
            print(dumps({"image": name, "ok": False, "reason": str(exc).split(": ", 1)[-1]}), flush=True)
            progress.step()
            continue
        grey = np.asarray(image, dtype=np.uint8)
        start = time.perf_counter()
        result = locator.locate(grey)
        ms = (time.perf_counter() - start) * 1e3
        if isinstance(result, BeaconFix):
            p = result.robot_in_beacon
            line = {"image": name, "ok": True, "x": round(p.x, 6), "y": round(p.y, 6), "theta": round(p.theta, 6),
                    "points": {k: [round(u, 3), round(v, 3)] for k, (u, v) in result.points_px.items()},
                    "q": round(result.quality, 4), "ms": round(ms, 3)}
        else:
            line = {"image": name, "ok": False, "reason": result.reason, "ms": round(ms, 3)}
        print(dumps(line), flush=True)
        progress.step()
    progress.close()
    if unreadable:
        raise UnreadableImages(f"{unreadable} of {len(args.images)} image(s) could not be read")
