"""``swarm coverage``: the effective localization area of a beacon, as numbers and a plot.

The robot positions, in the beacon frame B, from which the whole beacon (its three disks, every
rim point at least --margin pixels inside the image border) is in view: for every heading of a
full turn (--criterion full-turn, the default: a robot there can localize whichever way it
faces), or for at least one (any-heading: the paper's Fig. 7 test, where the robot turned in
place and a position counted if the beacon was seen during the turn). --headings 1 is a robot
that does not turn (heading 0, facing B's x). Prints one JSON line:

    {"area_m2": 3.297, "x_extent_m": 2.02, "y_extent_m": 2.14, "ellipse_axes_m": [2.141, 1.967],
     "centre": [0.181, 0.0], ...}

x/y_extent_m: full length of the area along B's x and y through its centroid ("centre");
ellipse_axes_m: full major and minor axis lengths of the ellipse with the area's second moments,
ellipse_angle its major axis from B's x (rad). With the reference camera at H = 2.70 m the
full-turn area is about 2.0 x 2.1 m and the any-heading one 3.5 x 3.5 m; the paper measured an
ellipse of about 3.0 x 2.4 m, in between (swarm.core.coverage's docstring says why).
"""

from __future__ import annotations

import argparse
import json
import math
import threading
from pathlib import Path
from typing import TYPE_CHECKING, Any

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera, default_camera_file, load_camera
from swarm.core.coverage import compute_coverage
from swarm.core.errors import ConfigError

if TYPE_CHECKING:  # numpy, OpenCV and matplotlib load only when the command runs
    from swarm.core.beacon import BeaconGeometry
    from swarm.core.coverage import CoverageResult

DEFAULT_CEILING = 2.70  # m, the source paper's setting
DEFAULT_BEACON = "0.45,0.30,0.04"


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--camera", metavar="CAMERA.yaml", default="",
                   help="camera_info YAML (default: the packaged reference camera, 640x480)")
    p.add_argument("--ceiling", type=float, default=DEFAULT_CEILING, metavar="H",
                   help=f"ceiling height H above the floor, metres (default: {DEFAULT_CEILING:.2f})")
    p.add_argument("--cam-height", type=float, default=None, metavar="h",
                   help="camera height h_cam above the floor, metres (default: the camera file's h_cam, else 0.07)")
    p.add_argument("--beacon", default=DEFAULT_BEACON, metavar="A,B,R",
                   help=f"beacon altitude, base and disk radius, metres (default: {DEFAULT_BEACON})")
    p.add_argument("--criterion", choices=["full-turn", "any-heading"], default="full-turn",
                   help="beacon in view for every heading of a turn, or for at least one (default: full-turn)")
    p.add_argument("--step", type=float, default=0.02, metavar="M", help="grid spacing, metres (default: 0.02)")
    p.add_argument("--headings", type=int, default=72, metavar="N",
                   help="headings per full turn, 1..3600 (default: 72, every 5 degrees)")
    p.add_argument("--margin", type=float, default=1.0, metavar="PX",
                   help="how far inside the image border every rim point must be, pixels (default: 1)")
    p.add_argument("--plot", metavar="OUT.png", help="also draw the area, the beacon and the fitted ellipse to a PNG")


def _positive(name: str, value: float) -> float:
    if not (math.isfinite(value) and value > 0):
        raise ConfigError(f"{name} must be a positive number, got {value!r}")
    return value


def main(args: argparse.Namespace, stop: threading.Event) -> None:
    ceiling = _positive("--ceiling", args.ceiling)
    step = _positive("--step", args.step)
    if args.cam_height is not None and not (math.isfinite(args.cam_height) and args.cam_height >= 0):
        raise ConfigError(f"--cam-height must be a non-negative number of metres, got {args.cam_height!r}")
    if not 1 <= args.headings <= 3600:
        raise ConfigError(f"--headings must be between 1 and 3600, got {args.headings}")
    if not (math.isfinite(args.margin) and args.margin >= 0):
        raise ConfigError(f"--margin must be a non-negative number of pixels, got {args.margin!r}")
    geometry = BeaconGeometry.parse(args.beacon)
    info = load_camera(args.camera)
    camera = UpwardCamera(info, h_cam=args.cam_height)
    result = compute_coverage(camera, geometry, ceiling, step=step, headings=args.headings,
                              criterion=args.criterion, margin_px=args.margin)
    summary = summarize(result, camera_file=str(args.camera or default_camera_file()),
                        image_size=(info.width, info.height), ceiling=ceiling, h_cam=camera.h_cam)
    if args.plot:
        write_plot(Path(args.plot), result, geometry, summary)
    print(json.dumps(summary))


def _r(value: float, digits: int = 4) -> float | None:
    return round(value, digits) + 0.0 if math.isfinite(value) else None  # + 0.0: no "-0.0"


def summarize(
    result: CoverageResult, *, camera_file: str, image_size: tuple[int, int], ceiling: float, h_cam: float
) -> dict[str, Any]:
    """The JSON line's fields (metres, m², radians), rounded to 0.1 mm."""
    return {
        "area_m2": _r(result.area_m2),
        "x_extent_m": _r(result.x_extent_m),
        "y_extent_m": _r(result.y_extent_m),
        "ellipse_axes_m": [_r(v) for v in result.ellipse_axes_m],
        "ellipse_angle": _r(result.ellipse_angle),
        "centre": [_r(v) for v in result.centre],
        "camera": camera_file,
        "image_size": list(image_size),
        "ceiling": ceiling,
        "h_cam": h_cam,
        "criterion": result.criterion,
        "headings": result.headings,
        "step": result.step,
    }


def write_plot(path: Path, result: CoverageResult, geometry: BeaconGeometry, summary: dict[str, Any]) -> None:
    """The area shaded in B, the beacon's disks, the fitted ellipse; ConfigError if not writable."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Circle, Ellipse

    s = result.step
    extent = (result.xs[0] - s / 2, result.xs[-1] + s / 2, result.ys[0] - s / 2, result.ys[-1] + s / 2)
    fig, ax = plt.subplots(figsize=(7.0, 6.6), dpi=110)
    try:
        ax.imshow(result.covered, origin="lower", extent=extent, interpolation="nearest",
                  cmap=ListedColormap(["white", "#9ecae1"]), vmin=0, vmax=1)
        label_offsets = {"N": (7, 5), "J": (-14, 5), "Q": (-14, -14)}  # outwards, clear of M
        for name, (x, y) in zip("NJQ", geometry.points_in_beacon()):
            ax.add_patch(Circle((x, y), geometry.r, color="#d62728", zorder=3))
            ax.annotate(name, (x, y), xytext=label_offsets[name], textcoords="offset points", color="#d62728",
                        zorder=3)
        ax.plot([0.0], [0.0], "k+", markersize=10, zorder=3)
        ax.annotate("M", (0.0, 0.0), xytext=(-14, -14), textcoords="offset points")
        if result.area_m2 > 0:
            major, minor = result.ellipse_axes_m
            ax.add_patch(Ellipse(result.centre, major, minor, angle=math.degrees(result.ellipse_angle),
                                 fill=False, linestyle="--", edgecolor="#08519c", linewidth=1.2, zorder=2,
                                 label=f"second-moment ellipse {major:.2f} x {minor:.2f} m"))
            ax.plot(*result.centre, "x", color="#08519c", zorder=3, label="centroid")
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, fontsize=8, frameon=False)
        ax.set_aspect("equal")
        # the area and the beacon, with some room around them
        rows, cols = result.covered.nonzero()
        xs = [*result.xs[cols], *geometry.points_in_beacon()[:, 0]]
        ys = [*result.ys[rows], *geometry.points_in_beacon()[:, 1]]
        if result.area_m2 > 0:  # and the ellipse's bounding box
            (cx, cy), (a, b), phi = result.centre, result.ellipse_axes_m, result.ellipse_angle
            hx = math.hypot(a * math.cos(phi), b * math.sin(phi)) / 2
            hy = math.hypot(a * math.sin(phi), b * math.cos(phi)) / 2
            xs += [cx - hx, cx + hx]
            ys += [cy - hy, cy + hy]
        pad = 0.2
        ax.set_xlim(min(xs) - pad, max(xs) + pad)
        ax.set_ylim(min(ys) - pad, max(ys) + pad)
        ax.set_xlabel("x in beacon frame B (m), towards N")
        ax.set_ylabel("y in beacon frame B (m), towards J")
        ax.grid(True, linewidth=0.4, alpha=0.5)
        w, h = summary["image_size"]
        turn = f"{result.criterion}, {result.headings} headings" if result.headings > 1 else "one heading, no turn"
        ax.set_title(
            f"Effective localization area ({turn}): "
            f"{result.area_m2:.2f} m²\n"
            f"extent {result.x_extent_m:.2f} m (x) x {result.y_extent_m:.2f} m (y); "
            f"camera {w}x{h}, H = {summary['ceiling']:.2f} m, h_cam = {summary['h_cam']:.2f} m",
            fontsize=9,
        )
        fig.tight_layout()
        try:
            fig.savefig(path, format="png")
        except OSError as exc:
            raise ConfigError(f"{path}: cannot write the plot ({exc.strerror or exc})") from None
    finally:
        plt.close(fig)
