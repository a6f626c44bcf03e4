"""The effective localization area of one beacon: where a robot can see and verify the whole beacon.

A robot position p (in the beacon frame B, metres) is *covered* when the whole beacon is in view:
every one of the three disks N, J, Q (radius r), sampled as ``RIM_POINTS`` points on its rim,
projects (through ``UpwardCamera.ceiling_to_pixels``: distortion and mount included) inside
``[margin, width-1-margin] x [margin, height-1-margin]`` pixels, in front of the camera. Two
criteria say for which headings:

- ``full-turn`` (default): for every one of ``headings`` evenly spaced headings of a full turn.
  Wherever the robot turns, it can localize: the area a swarm can rely on.
- ``any-heading``: for at least one of them. The robot can localize there if it faces the right
  way; the paper's Fig. 7 test (the robot turns in place and the position counts if the beacon
  "can be fully observed and successfully verified during the robot's rotation") reads this way.

How this relates to the paper (Duan et al. 2023, section 4.2 and Fig. 7: "ellipse-like, with a
short axis of around 2.4 m and a long axis of around 3.0 m" with the beacon at 2.7 m, i.e. about
5.7 m²). With the reference camera (fx = 2000 px on 2592 x 1944, or binned to 640 x 480: the
same field of view), Z = 2.63 m, the image covers 3.41 x 2.56 m of ceiling. At the default beacon
and 72 headings, 2 cm grid:

- full-turn: 3.30 m², 2.02 m along B's x by 2.14 m along y (3.34 m² with the full sensor). A turn
  sweeps every beacon point round a circle about the robot, which fits only inside the image's
  inscribed circle (radius 1.27 m): the area is the intersection of three disks of radius
  1.27 m - r about N, J and Q;
- any-heading: 9.92 m², 3.48 x 3.50 m (10.0 m² with the full sensor): out to the image's
  half-diagonal (2.13 m) less the beacon's size. Sampling headings matters here: 360 give 10.2 m².

The paper's area lies between the two, and neither reproduces it. Its own text explains the
any-heading side: it calls its measured area smaller than the theoretical one because
verification (MN perpendicular to QJ within +-10 degrees) fails on distorted images at the edge
of the view, which a geometric model does not reproduce. ``margin_px`` can stand in for that
lost edge band: with 60 px at 640 x 480 (a tenth of the width), any-heading gives 5.8 m², the
paper's size. But it stays round (2.6 x 2.7 m). The paper's 3.0 : 2.4 elongation cannot come
from the camera for a turning robot: turning makes every criterion depend on the camera only
through rotation-invariant quantities, so a point-sized beacon always gives a disk. Only the
beacon's own extent breaks the symmetry, and 0.45 x 0.30 m is too small for that ratio. A robot
that does not turn (``headings=1``, facing B's x) sees a 2.86 x 2.18 m rectangle (6.2 m²), close
to the paper's numbers. But the paper says its robot turned in place. The full sensor changes
the areas by about 1 % only: binning keeps the field of view, and only the 1-pixel margin gets
smaller in metres.

The computation is exact for the sampled rim points and headings (no rasterised view): a position
is decided without projecting when the distances from it to the rim points (which do not depend
on the heading) are all inside the view's inscribed circle about the robot (covered for every
heading) or one is beyond the view's farthest reach (never covered); the rest are projected
heading by heading, dropping positions as soon as they are decided.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2

Criterion = Literal["full-turn", "any-heading"]
CRITERIA: tuple[Criterion, ...] = ("full-turn", "any-heading")
BoolArray = npt.NDArray[np.bool_]

DEFAULT_STEP = 0.02  # m, grid spacing
DEFAULT_HEADINGS = 72  # headings of a full turn (every 5 degrees)
DEFAULT_MARGIN_PX = 1.0  # a disk's rim must stay this far inside the image border
# 16 points per rim: between two of them the true rim bulges out by r (1 - cos(pi/16)) ~ 0.02 r,
# a fraction of a pixel for any disk that fits the image, well inside the margin.
RIM_POINTS = 16
MAX_GRID_CELLS = 4_000_000  # about 60 MB of work arrays at most; a finer grid is refused


@dataclass(frozen=True)
class CoverageResult:
    """The covered positions on a grid in B, and the area's size and shape.

    ``covered[i, j]`` is position (xs[j], ys[i]) in B (metres), shape (len(ys), len(xs)).
    ``area_m2``: covered cells times step². ``centre``: centroid (x, y) in B. ``x_extent_m``,
    ``y_extent_m``: full length of the covered span along B's x through the centroid's row and
    along B's y through its column. ``ellipse_axes_m``: full (major, minor) axis lengths of the
    ellipse with the area's second moments (a uniform ellipse of those axes has the same
    centroid and covariance), ``ellipse_angle``: its major axis from B's x (rad, in (-pi/2, pi/2]).
    All zero (centre NaN) when nothing is covered.
    """

    covered: BoolArray
    xs: FloatArray
    ys: FloatArray
    step: float
    headings: int
    criterion: Criterion
    area_m2: float
    centre: tuple[float, float]
    x_extent_m: float
    y_extent_m: float
    ellipse_axes_m: tuple[float, float]
    ellipse_angle: float


def rim_points_in_beacon(geometry: BeaconGeometry, n: int = RIM_POINTS) -> FloatArray:
    """``n`` points on the rim of each disk N, J, Q, in B, shape (3 * n, 2), disk by disk."""
    phi = 2.0 * math.pi * np.arange(n) / n
    ring = geometry.r * np.column_stack((np.cos(phi), np.sin(phi)))
    pts: FloatArray = (geometry.points_in_beacon()[:, None, :] + ring[None, :, :]).reshape(-1, 2)
    return pts


def in_view(camera: UpwardCamera, xy_robot: FloatArray, ceiling_height: float, margin_px: float) -> BoolArray:
    """Whether ceiling points given in R's x-y (N, 2) appear inside the image's margins."""
    uv = camera.ceiling_to_pixels(xy_robot, ceiling_height)
    # depth along the optical axis: points behind the camera would project to plausible pixels
    rel = np.column_stack((xy_robot, np.full(len(xy_robot), ceiling_height))) - camera.camera_in_robot
    z = rel @ camera.R_robot_camera[:, 2]
    w, h = camera.info.width, camera.info.height
    with np.errstate(invalid="ignore"):
        ok: BoolArray = (
            (z > 0)
            & (uv[:, 0] >= margin_px) & (uv[:, 0] <= w - 1 - margin_px)
            & (uv[:, 1] >= margin_px) & (uv[:, 1] <= h - 1 - margin_px)
        )
    return ok


def view_radii(camera: UpwardCamera, ceiling_height: float, margin_px: float) -> tuple[float, float]:
    """(inner, outer) distances from R's origin on the ceiling, in metres: every ceiling point
    closer than ``inner`` is in view, none farther than ``outer`` is (conservative bounds, from
    the margin rectangle's border mapped to the ceiling). ``inner`` is 0 if the point straight
    above the robot is out of view. ConfigError if the view reaches the horizon (no bound)."""
    w, h = camera.info.width, camera.info.height
    lo_u, hi_u, lo_v, hi_v = margin_px, w - 1 - margin_px, margin_px, h - 1 - margin_px
    if hi_u <= lo_u or hi_v <= lo_v:
        raise ConfigError(f"a {margin_px} px margin leaves nothing of a {w} x {h} image")
    nu, nv = 2 * w, 2 * h  # half-pixel spacing along the border
    us, vs = np.linspace(lo_u, hi_u, nu), np.linspace(lo_v, hi_v, nv)
    border = np.concatenate((
        np.column_stack((us, np.full(nu, lo_v))), np.column_stack((np.full(nv, hi_u), vs)),
        np.column_stack((us[::-1], np.full(nu, hi_v))), np.column_stack((np.full(nv, lo_u), vs[::-1])),
    ))
    pts = camera.pixels_to_ceiling(border, ceiling_height)
    if not np.all(np.isfinite(pts)):
        raise ConfigError("the camera's view reaches above the horizon (a tilt too large for its field of "
                          "view), so the area has no bound; check the mount_* values of the camera file")
    dist = np.hypot(pts[:, 0], pts[:, 1])
    gap = float(np.max(np.hypot(*np.diff(np.vstack((pts, pts[:1])), axis=0).T)))  # between border samples
    outer = float(np.max(dist)) + gap
    inner = max(0.0, float(np.min(dist)) - gap)
    if not in_view(camera, np.zeros((1, 2)), ceiling_height, margin_px)[0]:
        inner = 0.0
    return inner, outer


def heading_order(n: int) -> list[int]:
    """0..n-1 in a well spread order (bit-reversed), so that most positions are decided early."""
    bits = max(1, (n - 1).bit_length())
    return sorted(range(n), key=lambda j: int(format(j, f"0{bits}b")[::-1], 2))


def compute_coverage(
    camera: UpwardCamera,
    geometry: BeaconGeometry,
    ceiling_height: float,
    *,
    step: float = DEFAULT_STEP,
    headings: int = DEFAULT_HEADINGS,
    criterion: Criterion = "full-turn",
    margin_px: float = DEFAULT_MARGIN_PX,
) -> CoverageResult:
    """The effective localization area of ``geometry`` at ``ceiling_height`` (m) seen by ``camera``.

    Robot positions on a grid of spacing ``step`` (m) in B, robot headings 2 pi k / ``headings``;
    see the module docstring for the criteria. ConfigError on a non-positive step, a heading count
    outside 1..3600, an unknown criterion, a ceiling not above the camera or a grid too fine.
    """
    if not (math.isfinite(step) and step > 0):
        raise ConfigError(f"grid step must be a positive number of metres, got {step!r}")
    if isinstance(headings, bool) or not isinstance(headings, int) or not 1 <= headings <= 3600:
        raise ConfigError(f"heading count must be an integer in 1..3600, got {headings!r}")
    if criterion not in CRITERIA:
        raise ConfigError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if not (math.isfinite(ceiling_height) and ceiling_height > camera.h_cam):
        raise ConfigError(f"ceiling height must exceed the camera's height {camera.h_cam} m, got {ceiling_height!r}")
    if not (math.isfinite(margin_px) and margin_px >= 0):
        raise ConfigError(f"margin must be a non-negative number of pixels, got {margin_px!r}")

    rim = rim_points_in_beacon(geometry)
    inner, outer = view_radii(camera, ceiling_height, margin_px)
    # a covered position is within `outer` of every rim point: inside this box (plus a border of cells)
    lo = np.max(rim, axis=0) - outer
    hi = np.min(rim, axis=0) + outer
    if np.any(hi < lo):
        lo = hi = np.zeros(2)
    i_lo, i_hi = np.floor(lo / step).astype(int) - 2, np.ceil(hi / step).astype(int) + 2
    xs = step * np.arange(i_lo[0], i_hi[0] + 1, dtype=np.float64)
    ys = step * np.arange(i_lo[1], i_hi[1] + 1, dtype=np.float64)
    if len(xs) * len(ys) > MAX_GRID_CELLS:
        raise ConfigError(f"a {step} m step makes a {len(xs)} x {len(ys)} grid (at most {MAX_GRID_CELLS:,} cells); "
                          "use a coarser --step")
    gx, gy = np.meshgrid(xs, ys)
    positions = np.column_stack((gx.ravel(), gy.ravel()))

    # distances to the rim points do not depend on the heading: decide what they can
    far = np.max(np.hypot(rim[None, :, 0] - positions[:, None, 0], rim[None, :, 1] - positions[:, None, 1]), axis=1)
    covered = far <= inner
    open_idx = np.flatnonzero(~covered & (far <= outer))
    full_turn = criterion == "full-turn"
    probe = np.arange(0, len(rim), RIM_POINTS // 4)  # 4 points per rim, a subset: the result is the same
    if full_turn:
        covered[open_idx] = True  # until a heading fails
    for k in heading_order(headings):
        if len(open_idx) == 0:
            break
        theta = 2.0 * math.pi * k / headings
        # robot at p with heading theta: a point q of B is at R(-theta) (q - p) in R
        robot_to_beacon = Pose2(0.0, 0.0, -theta)
        # a few rim points first: most (position, heading) pairs fail on them already
        seen = _all_in_view(camera, robot_to_beacon, rim[probe], positions[open_idx], ceiling_height, margin_px)
        sure = np.flatnonzero(seen)
        seen[sure] = _all_in_view(camera, robot_to_beacon, rim, positions[open_idx[sure]], ceiling_height, margin_px)
        if full_turn:
            covered[open_idx[~seen]] = False
            open_idx = open_idx[seen]
        else:
            covered[open_idx[seen]] = True
            open_idx = open_idx[~seen]
    grid = covered.reshape(len(ys), len(xs))
    return _measure(grid, xs, ys, step, headings, criterion)


def _all_in_view(
    camera: UpwardCamera, robot_to_beacon: Pose2, points_in_beacon: FloatArray, positions: FloatArray,
    ceiling_height: float, margin_px: float,
) -> BoolArray:
    """For each robot position (M, 2) in B, whether all points (K, 2) of B are in view, shape (M,).

    ``robot_to_beacon`` is the rotation by minus the robot's heading: a point q of B is at
    R(-theta) (q - p) in R for a robot at p with heading theta.
    """
    rel = points_in_beacon[None, :, :] - positions[:, None, :]
    xy_robot = robot_to_beacon.apply(rel.reshape(-1, 2))
    ok = in_view(camera, xy_robot, ceiling_height, margin_px).reshape(len(positions), len(points_in_beacon))
    seen: BoolArray = np.all(ok, axis=1)
    return seen


def _measure(
    grid: BoolArray, xs: FloatArray, ys: FloatArray, step: float, headings: int, criterion: Criterion
) -> CoverageResult:
    count = int(grid.sum())
    if count == 0:
        return CoverageResult(grid, xs, ys, step, headings, criterion, 0.0, (math.nan, math.nan),
                              0.0, 0.0, (0.0, 0.0), 0.0)
    rows, cols = np.nonzero(grid)
    px, py = xs[cols], ys[rows]
    cx, cy = float(px.mean()), float(py.mean())
    row = grid[int(np.argmin(np.abs(ys - cy)))]
    col = grid[:, int(np.argmin(np.abs(xs - cx)))]

    def span(line: BoolArray) -> float:
        idx = np.flatnonzero(line)
        return float((idx[-1] - idx[0] + 1) * step) if len(idx) else 0.0

    # covariance of the covered region: of the cell centres, plus each cell's own (step² / 12)
    cov = np.cov(np.vstack((px, py)), bias=True) + np.eye(2) * step * step / 12.0
    evals, evecs = np.linalg.eigh(cov)  # ascending
    major, minor = (4.0 * math.sqrt(max(float(e), 0.0)) for e in evals[::-1])
    angle = math.atan2(float(evecs[1, 1]), float(evecs[0, 1]))
    if angle <= -math.pi / 2:
        angle += math.pi
    elif angle > math.pi / 2:
        angle -= math.pi
    return CoverageResult(
        covered=grid, xs=xs, ys=ys, step=step, headings=headings, criterion=criterion,
        area_m2=count * step * step, centre=(cx, cy), x_extent_m=span(row), y_extent_m=span(col),
        ellipse_axes_m=(major, minor), ellipse_angle=angle,
    )
