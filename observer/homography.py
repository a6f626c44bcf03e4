"""H_image_to_world: the observer camera's homography from image pixels to the LED plane (metres, G).

File format (conventions.md)::

    H_image_to_world: [[h11, h12, h13], [h21, h22, h23], [h31, h32, h33]]

``calibrate_homography`` fits it from four or more image points and their world points (the
paper: clicking four points of known relative position on the floor). ``adjust_world_frame`` is
the paper's isometric adjustment: a clicked image point becomes the world origin and the
direction towards a second clicked point the world x axis (distances are kept, the frame stays
right-handed).

Points are arrays (N, 2): pixels (u, v) in the image, metres (x, y) in the world.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any

import numpy as np
import numpy.typing as npt
import yaml

from swarm.core.config import read_yaml_map
from swarm.core.errors import CameraFileError, ConfigError, FieldError
from swarm.core.fields import FINITE, convert
from swarm.core.files import write_file

FloatArray = npt.NDArray[np.float64]


def check_homography(H: npt.ArrayLike, where: str = "homography") -> FloatArray:
    """``H`` as a (3, 3) float64 array normalised to H[2, 2] = 1; ConfigError if not a usable homography."""
    try:
        m = np.array(H, dtype=np.float64)
    except (TypeError, ValueError):
        raise ConfigError(f"{where}: a homography must be a 3x3 matrix of numbers") from None
    if m.shape != (3, 3):
        raise ConfigError(f"{where}: a homography must be 3x3, got shape {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ConfigError(f"{where}: the homography holds NaN or infinity")
    scale = float(np.abs(m).max())
    if scale == 0.0 or abs(np.linalg.det(m / scale)) < 1e-12:
        raise ConfigError(f"{where}: the homography is singular (it maps the image onto a line)")
    if abs(m[2, 2]) > 1e-12 * scale:
        m = m / m[2, 2]
    return m


def apply_homography(H: npt.ArrayLike, points: npt.ArrayLike) -> FloatArray:
    """Map points (N, 2) through H (homogeneous division included); returns (N, 2)."""
    m = np.asarray(H, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    hom = p @ m[:, :2].T + m[:, 2]  # (N, 3)
    return np.asarray(hom[:, :2] / hom[:, 2:3], dtype=np.float64)


def homography_jacobian(H: npt.ArrayLike, points: npt.ArrayLike) -> FloatArray:
    """d(output)/d(input) of the map at each point: (N, 2, 2). Turns image velocities into world ones."""
    m = np.asarray(H, dtype=np.float64)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    ones = np.ones((len(p), 1))
    hom = np.hstack([p, ones]) @ m.T  # (N, 3)
    w = hom[:, 2:3]
    out = hom[:, :2] / w  # (N, 2)
    # d(out_i)/d(p_j) = (m[i, j] - out_i * m[2, j]) / w
    jac = (m[None, :2, :2] - out[:, :, None] * m[None, 2:3, :2]) / w[:, :, None]
    return np.asarray(jac, dtype=np.float64)


def pixels_per_metre(H_image_to_world: npt.ArrayLike, uv: tuple[float, float]) -> float:
    """The image scale at pixel ``uv``: pixels per metre on the plane (geometric mean of the axes)."""
    jac = homography_jacobian(H_image_to_world, np.array([uv]))[0]
    return 1.0 / math.sqrt(abs(float(np.linalg.det(jac))))


def calibrate_homography(image_points: npt.ArrayLike, world_points: npt.ArrayLike) -> FloatArray:
    """H_image_to_world from N >= 4 pixel points (N, 2) and their world points (N, 2), least squares.

    Raises ConfigError for fewer than 4 points, mismatched shapes or a degenerate layout (three
    of four points on a line).
    """
    img = np.asarray(image_points, dtype=np.float64).reshape(-1, 2) if np.size(image_points) else np.zeros((0, 2))
    wld = np.asarray(world_points, dtype=np.float64).reshape(-1, 2) if np.size(world_points) else np.zeros((0, 2))
    if len(img) != len(wld):
        raise ConfigError(f"calibrate: {len(img)} image points but {len(wld)} world points")
    if len(img) < 4:
        raise ConfigError(f"calibrate: at least 4 points are needed, got {len(img)}")
    if not (np.all(np.isfinite(img)) and np.all(np.isfinite(wld))):
        raise ConfigError("calibrate: points must be finite numbers")
    for pts, what in ((img, "image"), (wld, "world")):
        spread = np.linalg.svd(pts - pts.mean(axis=0), compute_uv=False)
        if spread[-1] < 1e-9 * max(spread[0], 1e-12):
            raise ConfigError(f"calibrate: the {what} points are on one line")
    H = _dlt(img, wld)
    try:
        return check_homography(H, "calibrate")
    except ConfigError:
        raise ConfigError("calibrate: the points give a singular homography (degenerate layout)") from None


def _normaliser(pts: FloatArray) -> FloatArray:
    """Hartley's conditioning: centroid to the origin, mean distance sqrt(2)."""
    c = pts.mean(axis=0)
    d = float(np.mean(np.linalg.norm(pts - c, axis=1)))
    s = math.sqrt(2.0) / d
    return np.array([[s, 0.0, -s * c[0]], [0.0, s, -s * c[1]], [0.0, 0.0, 1.0]])


def _dlt(src: FloatArray, dst: FloatArray) -> FloatArray:
    """The normalised direct linear transform: H with dst ~ H src, least squares on the algebraic error."""
    Ts, Td = _normaliser(src), _normaliser(dst)
    a = apply_homography(Ts, src)
    b = apply_homography(Td, dst)
    n = len(a)
    A = np.zeros((2 * n, 9))
    A[0::2, 0:2], A[0::2, 2] = a, 1.0
    A[0::2, 6:8], A[0::2, 8] = -b[:, :1] * a, -b[:, 0]
    A[1::2, 3:5], A[1::2, 5] = a, 1.0
    A[1::2, 6:8], A[1::2, 8] = -b[:, 1:2] * a, -b[:, 1]
    _, _, vt = np.linalg.svd(A)
    Hn = vt[-1].reshape(3, 3)
    return np.asarray(np.linalg.inv(Td) @ Hn @ Ts)


def reprojection_errors(H_image_to_world: npt.ArrayLike, image_points: npt.ArrayLike,
                        world_points: npt.ArrayLike) -> FloatArray:
    """World distance (m) between each image point mapped through H and its world point: (N,)."""
    mapped = apply_homography(H_image_to_world, image_points)
    return np.asarray(np.linalg.norm(mapped - np.asarray(world_points, dtype=np.float64).reshape(-1, 2), axis=1))


def calibration_errors(H_image_to_world: npt.ArrayLike, image_points: npt.ArrayLike,
                       world_points: npt.ArrayLike) -> tuple[FloatArray, FloatArray]:
    """Per point: world error (m) of image -> world through H, and pixel error of world -> image."""
    img = np.asarray(image_points, dtype=np.float64).reshape(-1, 2)
    err_m = reprojection_errors(H_image_to_world, img, world_points)
    back = apply_homography(np.linalg.inv(np.asarray(H_image_to_world, dtype=np.float64)), world_points)
    return err_m, np.asarray(np.linalg.norm(back - img, axis=1))


def adjust_world_frame(H_image_to_world: npt.ArrayLike, origin_px: tuple[float, float],
                       direction_px: tuple[float, float] | None = None) -> FloatArray:
    """Re-express H so that image point ``origin_px`` is the world origin and, when given, the
    direction from it towards image point ``direction_px`` is the world +x axis.

    A rigid change of the world frame (rotation and translation, no scaling or reflection), as
    the paper's click (origin) and drag (orientation) adjustment.
    """
    H = check_homography(H_image_to_world)
    origin = apply_homography(H, np.array([origin_px]))[0]
    phi = 0.0
    if direction_px is not None:
        towards = apply_homography(H, np.array([direction_px]))[0] - origin
        if float(np.hypot(*towards)) < 1e-9:
            raise ConfigError("adjust: the direction point is the origin point; drag away from it")
        phi = math.atan2(float(towards[1]), float(towards[0]))
    c, s = math.cos(phi), math.sin(phi)
    # new = R(-phi) (old - origin)
    world_in_new = np.array([[c, s, -(c * origin[0] + s * origin[1])],
                             [-s, c, s * origin[0] - c * origin[1]],
                             [0.0, 0.0, 1.0]])
    return check_homography(world_in_new @ H)


def dump_homography(H_image_to_world: npt.ArrayLike) -> str:
    """The YAML text of conventions.md for H."""
    H = check_homography(H_image_to_world)
    rows = [[float(f"{v:.12g}") for v in row] for row in H.tolist()]
    return yaml.safe_dump({"H_image_to_world": rows}, default_flow_style=None, sort_keys=False)


def save_homography(path: str | Path, H_image_to_world: npt.ArrayLike, *, keep_previous: bool = False) -> None:
    """Write H's YAML to ``path`` whole (``swarm.core.files``: a reader sees the old file or the new
    one, flushed to disk, no temporary left on a full disk); ``keep_previous``: the file as it was
    is kept as ``PATH.bak``, and as ``PATH.orig`` the first time (never overwritten after: a
    second calibration from the page replaced the only backup)."""
    path = Path(path)
    text = dump_homography(H_image_to_world)
    if keep_previous and path.exists():
        try:
            previous = path.read_bytes()
        except OSError as exc:
            raise ConfigError(f"{path}: cannot read the homography file to keep it ({exc.strerror})") from None
        original = path.with_name(f"{path.name}.orig")
        if not original.exists():
            write_file(original, previous, secret=False)
        write_file(path.with_name(f"{path.name}.bak"), previous, secret=False)
    write_file(path, text, secret=False)


Row = tuple[Annotated[float, FINITE], Annotated[float, FINITE], Annotated[float, FINITE]]


@dataclass(frozen=True)
class HomographyFile:
    """A homography file (conventions.md): H_image_to_world, 3 rows of 3 numbers."""

    H_image_to_world: tuple[Row, Row, Row]


def parse_homography(doc: Any, where: str = "homography") -> FloatArray:
    """H from a homography file's decoded YAML map; CameraFileError naming ``where`` and the field."""
    if not isinstance(doc, dict) or "H_image_to_world" not in doc:
        raise CameraFileError(f"{where}: a homography file is a map with H_image_to_world: [[...], [...], [...]]")
    try:
        read: HomographyFile = convert(doc, HomographyFile)
        return check_homography(read.H_image_to_world, where)
    except FieldError as exc:
        raise CameraFileError(exc.problem.message(where)) from None
    except ConfigError as exc:
        raise CameraFileError(str(exc)) from None


def load_homography(path: str | Path) -> FloatArray:
    """Read an H_image_to_world YAML file; CameraFileError naming the file if it is unreadable or invalid."""
    path = Path(path)
    doc = read_yaml_map(path, "homography file", error=CameraFileError)
    return parse_homography(doc, str(path))
