"""``swarm calibrate camera IMAGE...``: chessboard calibration to a camera_info YAML.

    swarm calibrate camera IMAGE [IMAGE ...] --board COLSxROWS --square METRES
                           --out CAMERA.yaml [--h-cam METRES] [--k3]

COLSxROWS counts inner corners (OpenCV's pattern size). Corners are found with
cv2.findChessboardCorners and refined with cv2.cornerSubPix; views where the board is not found
are skipped and counted. cv2.calibrateCamera fits K and plumb_bob distortion, with k3 fixed at 0
unless ``--k3`` (as ROS camera_calibration does). Writes the camera_info YAML of conventions.md
(projection_matrix: K with a zero fourth column; ``h_cam`` when given) and prints one JSON line:
{"rms_px": 0.16, "views_used": 14, "views_skipped": 1, "out": "CAMERA.yaml"}
where rms_px is the RMS reprojection error over every corner of the views used, in pixels.
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from swarm.cli.jsonout import dumps
from swarm.core.calibration import find_corners, parse_board
from swarm.core.camera import CameraInfo, dump_camera_info
from swarm.core.errors import CalibrationError, ConfigError
from swarm.core.progress import Progress

if TYPE_CHECKING:
    import numpy as np
    import numpy.typing as npt

MIN_VIEWS = 3  # fewer views leave the principal point and distortion poorly determined


def add_arguments(p: argparse.ArgumentParser) -> None:
    sub = p.add_subparsers(dest="target", metavar="TARGET", parser_class=type(p))
    sub.required = True
    cam = sub.add_parser("camera", help="intrinsics and distortion from chessboard images",
                         description=(__doc__ or "").strip(), formatter_class=argparse.RawDescriptionHelpFormatter)
    cam.add_argument("images", nargs="+", metavar="IMAGE", help="chessboard views (any format OpenCV reads)")
    cam.add_argument("--board", required=True, metavar="COLSxROWS",
                     help="inner corners per row and per column, e.g. 9x6")
    cam.add_argument("--square", required=True, type=float, metavar="METRES", help="side of one square (m)")
    cam.add_argument("--out", required=True, metavar="CAMERA.yaml", help="camera_info YAML to write")
    cam.add_argument("--h-cam", dest="h_cam", type=float, metavar="METRES",
                     help="camera height above the floor (m), stored as h_cam")
    cam.add_argument("--k3", action="store_true", help="also fit k3 (default: fixed at 0)")


def main(args: argparse.Namespace, stop: threading.Event) -> None:


    board = parse_board(args.board)
    if not (math.isfinite(args.square) and args.square > 0):
        raise ConfigError(f"--square must be a positive side length in metres, got {args.square}")
    if args.h_cam is not None and not (math.isfinite(args.h_cam) and args.h_cam >= 0):
        raise ConfigError(f"--h-cam must be a non-negative height in metres, got {args.h_cam}")
    out = Path(args.out)
    if not out.parent.is_dir():
        raise ConfigError(f"--out {args.out}: folder {out.parent} does not exist")

    cols, rows = board
    grid = np.zeros((rows * cols, 3), np.float32)
    grid[:, :2] = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2) * args.square
    object_points: list[npt.NDArray[np.float32]] = []
    image_points: list[npt.NDArray[np.float32]] = []
    size: tuple[int, int] | None = None
    skipped: list[str] = []
    progress = Progress(len(args.images), "calibrate")
    for path in args.images:
        if stop.is_set():
            raise CalibrationError("interrupted")
        try:
            data = np.fromfile(path, dtype=np.uint8)
        except OSError as exc:
            raise CalibrationError(f"cannot read image {path}: {exc.strerror or exc}") from None
        grey = cv2.imdecode(data, cv2.IMREAD_GRAYSCALE) if data.size else None
        if grey is None:
            raise CalibrationError(f"cannot decode image {path} (not an image format OpenCV reads)")
        here = (grey.shape[1], grey.shape[0])
        if size is None:
            size = here
        elif here != size:
            raise CalibrationError(f"image {path} is {here[0]}x{here[1]}, the first was {size[0]}x{size[1]}: "
                                   "one calibration is for one camera resolution")
        corners = find_corners(np.asarray(grey, dtype=np.uint8), board)
        if corners is None:
            skipped.append(path)
        else:
            object_points.append(grid)
            image_points.append(corners)
        progress.step()
    progress.close()
    if size is None or len(image_points) < MIN_VIEWS:
        raise CalibrationError(f"the {cols}x{rows} board was found in {len(image_points)} of {len(args.images)} "
                               f"image(s); at least {MIN_VIEWS} views are needed (is --board the inner corners?)")
    for path in skipped:
        print(f"swarm calibrate: no {cols}x{rows} board in {path}, skipped", file=sys.stderr)

    flags = 0 if args.k3 else cv2.CALIB_FIX_K3
    rms, K, D, _, _ = cv2.calibrateCamera(object_points, image_points, size, None, None, flags=flags)
    dist = [float(v) for v in np.asarray(D).ravel()[:5]]
    dist += [0.0] * (5 - len(dist))
    info = CameraInfo(width=size[0], height=size[1], camera_matrix=tuple(float(v) for v in np.asarray(K).ravel()),
                      distortion=tuple(dist), name=out.stem or "camera", h_cam=args.h_cam)
    try:
        out.write_text(dump_camera_info(info))
    except OSError as exc:
        raise ConfigError(f"--out {args.out}: cannot write: {exc.strerror or exc}") from None
    print(dumps({"rms_px": round(float(rms), 4), "views_used": len(image_points), "views_skipped": len(skipped),
                 "out": args.out}), flush=True)
