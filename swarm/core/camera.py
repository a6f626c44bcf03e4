"""Camera calibration files (ROS camera_info YAML) and the upward camera's projection model.

The model is conventions.md's: pinhole K with OpenCV plumb_bob distortion; the camera frame C
mounted in the robot frame R by ``R_RC = Rz(mount_yaw) Ry(mount_pitch) Rx(mount_roll)`` with its
optical centre at (mount_dx, mount_dy, h_cam) in R. Default mount: C's axes equal R's
(x forward, y left, z up), so image u grows towards the robot's front and v towards its left.

``UpwardCamera`` maps between pixels and points on the ceiling plane, expressed in R
(the ceiling at height H above the floor, R's origin on the floor):

- ``pixels_to_ceiling(uv, H)``: undistort, rotate the ray into R, intersect z_R = H;
- ``ceiling_to_pixels(xy, H)``: the inverse, with distortion (what the simulator renders).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Annotated, Any

import cv2
import numpy as np
import numpy.typing as npt
import yaml

from swarm.core.config import read_yaml_map
from swarm.core.errors import CameraFileError, FieldError
from swarm.core.fields import FINITE, at_least, convert, positive, within

FloatArray = npt.NDArray[np.float64]
DEFAULT_H_CAM = 0.07
UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 50, 1e-12)


@dataclass(frozen=True)
class Mount:
    """How the camera sits on the robot (radians, metres); all zero by default."""

    yaw: float = 0.0
    pitch: float = 0.0
    roll: float = 0.0
    dx: float = 0.0
    dy: float = 0.0

    def rotation_camera_to_robot(self) -> FloatArray:
        """R_RC: maps a direction in C's coordinates to R's (v_R = R_RC v_C)."""
        cy, sy = math.cos(self.yaw), math.sin(self.yaw)
        cp, sp = math.cos(self.pitch), math.sin(self.pitch)
        cr, sr = math.cos(self.roll), math.sin(self.roll)
        rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
        ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
        rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
        out: FloatArray = rz @ ry @ rx
        return out


@dataclass(frozen=True)
class CameraInfo:
    """Intrinsics, distortion and mounting of one camera (a camera_info file)."""

    width: int
    height: int
    camera_matrix: tuple[float, ...]  # K, row-major 3x3
    distortion: tuple[float, ...] = (0.0, 0.0, 0.0, 0.0, 0.0)  # plumb_bob k1 k2 p1 p2 k3
    name: str = "camera"
    distortion_model: str = "plumb_bob"
    h_cam: float | None = None
    mount: Mount = field(default_factory=Mount)

    @property
    def K(self) -> FloatArray:
        return np.array(self.camera_matrix, dtype=np.float64).reshape(3, 3)

    @property
    def D(self) -> FloatArray:
        return np.array(self.distortion, dtype=np.float64)

    @property
    def has_distortion(self) -> bool:
        return any(abs(c) > 0.0 for c in self.distortion)

    def scaled(self, width: int, height: int) -> CameraInfo:
        """The same camera at another resolution (binning): K scaled, distortion unchanged."""
        sx, sy = width / self.width, height / self.height
        k = self.K.copy()
        k[0, 0] *= sx
        k[0, 2] = (k[0, 2] + 0.5) * sx - 0.5
        k[1, 1] *= sy
        k[1, 2] = (k[1, 2] + 0.5) * sy - 0.5
        return replace(self, width=width, height=height, camera_matrix=tuple(float(v) for v in k.ravel()))

    @staticmethod
    def reference(width: int = 640, height: int = 480, h_cam: float = DEFAULT_H_CAM) -> CameraInfo:
        """The source paper's camera (2592x1944, fx = fy = 2000 px) binned to width x height."""
        full = CameraInfo(
            width=2592, height=1944, name="reference",
            camera_matrix=(2000.0, 0.0, 1295.5, 0.0, 2000.0, 971.5, 0.0, 0.0, 1.0), h_cam=h_cam,
        )
        return full.scaled(width, height)


@dataclass(frozen=True)
class MatrixEntry:
    """A matrix as ROS writes it: ``{rows, cols, data}``, data row-major."""

    data: list[Annotated[float, FINITE]]
    rows: Annotated[int, at_least(0, "rows")] | None = None
    cols: Annotated[int, at_least(0, "columns")] | None = None


@dataclass(frozen=True)
class CameraInfoFile:
    """The camera_info YAML's fields (conventions.md); other top-level keys are allowed and ignored."""

    image_width: Annotated[int, positive("pixels")]
    image_height: Annotated[int, positive("pixels")]
    camera_matrix: MatrixEntry
    camera_name: str = "camera"
    distortion_model: str | None = "plumb_bob"
    distortion_coefficients: MatrixEntry | None = None
    rectification_matrix: MatrixEntry | None = None
    projection_matrix: MatrixEntry | None = None
    h_cam: Annotated[float, within(0.0, 100.0, "the optical centre's height above the floor, m")] | None = None
    mount_yaw: Annotated[float, FINITE] = 0.0
    mount_pitch: Annotated[float, FINITE] = 0.0
    mount_roll: Annotated[float, FINITE] = 0.0
    mount_dx: Annotated[float, FINITE] = 0.0
    mount_dy: Annotated[float, FINITE] = 0.0


_CAMERA_FIELDS = frozenset(f.name for f in fields(CameraInfoFile))


def _values(m: MatrixEntry, name: str, sizes: tuple[int, ...], path: Path) -> tuple[float, ...]:
    """The matrix's numbers; CameraFileError unless there are as many as ``sizes`` allows and rows x cols says."""
    n = len(m.data)
    if n not in sizes:
        want = " or ".join(str(s) for s in sizes)
        raise CameraFileError(f"{path}: {name}.data must have {want} numbers, has {n}")
    if m.rows is not None and m.cols is not None and m.rows * m.cols != n:
        raise CameraFileError(f"{path}: {name}: rows x cols is {m.rows} x {m.cols} but data has {n} numbers")
    return tuple(float(v) for v in m.data)


def load_camera_info(path: str | Path) -> CameraInfo:
    """Read a ROS camera_info YAML (plus optional h_cam and mount_* keys); CameraFileError if bad."""
    path = Path(path)
    doc = read_yaml_map(path, "camera_info file", error=CameraFileError)
    try:
        read: CameraInfoFile = convert({k: v for k, v in doc.items() if k in _CAMERA_FIELDS}, CameraInfoFile)
    except FieldError as exc:
        raise CameraFileError(exc.problem.message(str(path))) from None
    k = _values(read.camera_matrix, "camera_matrix", (9,), path)
    if k[0] <= 0 or k[4] <= 0:
        raise CameraFileError(f"{path}: camera_matrix must have positive fx and fy, got {k[0]}, {k[4]}")
    model = read.distortion_model or "plumb_bob"
    if model != "plumb_bob":
        raise CameraFileError(f"{path}: distortion_model {model!r} is not supported (plumb_bob)")
    dist: tuple[float, ...] = (0.0,) * 5
    if read.distortion_coefficients is not None:
        dist = _values(read.distortion_coefficients, "distortion_coefficients", (4, 5), path)
        dist = (*dist, 0.0) if len(dist) == 4 else dist
    return CameraInfo(
        width=read.image_width, height=read.image_height, camera_matrix=k, distortion=dist,
        name=read.camera_name, distortion_model=model, h_cam=read.h_cam,
        mount=Mount(yaw=read.mount_yaw, pitch=read.mount_pitch, roll=read.mount_roll, dx=read.mount_dx,
                    dy=read.mount_dy),
    )


def undistort_pixels(info: CameraInfo, uv: npt.ArrayLike) -> FloatArray:
    """Undistorted pixels (N, 2) of image pixels ``uv`` (N, 2) of the camera ``info``: the pinhole
    pixels the same rays would hit without the lens' distortion (cv2.undistortPoints with P = K).
    The observer's H_image_to_world is defined on these (conventions.md). Pure."""
    pts = np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2)
    if not info.has_distortion or pts.shape[0] == 0:
        return np.asarray(pts.reshape(-1, 2), dtype=np.float64)
    out = cv2.undistortPoints(pts, info.K, info.D, None, None, info.K, UNDISTORT_CRITERIA)
    return np.asarray(out, dtype=np.float64).reshape(-1, 2)


def distort_pixels(info: CameraInfo, uv: npt.ArrayLike) -> FloatArray:
    """The inverse of ``undistort_pixels``: image pixels (N, 2) of undistorted pixels (N, 2), through
    the plumb_bob model. Pure."""
    pts = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    if not info.has_distortion or pts.shape[0] == 0:
        return pts.copy()
    K = info.K
    k1, k2, p1, p2, k3 = (float(c) for c in (*info.distortion, 0.0, 0.0, 0.0, 0.0, 0.0)[:5])
    x = (pts[:, 0] - K[0, 2] - K[0, 1] * (pts[:, 1] - K[1, 2]) / K[1, 1]) / K[0, 0]
    y = (pts[:, 1] - K[1, 2]) / K[1, 1]
    r2 = x * x + y * y
    radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
    xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
    yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
    return np.column_stack([K[0, 0] * xd + K[0, 1] * yd + K[0, 2], K[1, 1] * yd + K[1, 2]])


def dump_camera_info(info: CameraInfo) -> str:
    """The camera_info YAML text of ``info`` (ROS layout; extras at top level)."""
    k = list(info.camera_matrix)
    doc: dict[str, Any] = {
        "image_width": info.width,
        "image_height": info.height,
        "camera_name": info.name,
        "camera_matrix": {"rows": 3, "cols": 3, "data": k},
        "distortion_model": info.distortion_model,
        "distortion_coefficients": {"rows": 1, "cols": len(info.distortion), "data": list(info.distortion)},
        "rectification_matrix": {"rows": 3, "cols": 3, "data": [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]},
        "projection_matrix": {"rows": 3, "cols": 4, "data": [*k[0:3], 0.0, *k[3:6], 0.0, *k[6:9], 0.0]},
    }
    if info.h_cam is not None:
        doc["h_cam"] = info.h_cam
    for name in ("yaw", "pitch", "roll", "dx", "dy"):
        value = getattr(info.mount, name)
        if value:
            doc[f"mount_{name}"] = value
    return yaml.safe_dump(doc, sort_keys=False)


class UpwardCamera:
    """Pixel <-> ceiling-point mapping of a camera mounted on a robot, looking up."""

    def __init__(self, info: CameraInfo, *, h_cam: float | None = None) -> None:
        self.info = info
        self.h_cam = h_cam if h_cam is not None else (info.h_cam if info.h_cam is not None else DEFAULT_H_CAM)
        self.K = info.K
        self.D = info.D
        self.R_robot_camera = info.mount.rotation_camera_to_robot()
        self.camera_in_robot = np.array([info.mount.dx, info.mount.dy, self.h_cam])

    def normalized(self, uv: npt.ArrayLike) -> FloatArray:
        """Undistorted normalized image coordinates (x/z, y/z) of pixels (N, 2)."""
        pts = np.asarray(uv, dtype=np.float64).reshape(-1, 1, 2)
        if self.info.has_distortion:
            # more iterations than the default 5, which leave hundredths of a pixel
            # at the corners of a strongly distorted lens
            out = cv2.undistortPoints(pts, self.K, self.D, None, None, None, UNDISTORT_CRITERIA).reshape(-1, 2)
        else:
            k = self.K
            flat = pts.reshape(-1, 2)
            out = np.column_stack(((flat[:, 0] - k[0, 2]) / k[0, 0], (flat[:, 1] - k[1, 2]) / k[1, 1]))
        result: FloatArray = out.astype(np.float64)
        return result

    def pixels_to_ceiling(self, uv: npt.ArrayLike, ceiling_height: float) -> FloatArray:
        """Ceiling points (N, 2), in R's x-y, seen at pixels ``uv`` (N, 2); ceiling at height H."""
        n = self.normalized(uv)
        rays_c = np.column_stack((n, np.ones(len(n))))
        rays_r = rays_c @ self.R_robot_camera.T
        dz = ceiling_height - self.h_cam
        if dz <= 0:
            raise ValueError(f"ceiling height {ceiling_height} m must exceed h_cam {self.h_cam} m")
        with np.errstate(divide="ignore", invalid="ignore"):
            s = dz / rays_r[:, 2]
        s = np.where(rays_r[:, 2] > 1e-9, s, np.nan)  # rays not going up never meet the ceiling
        pts: FloatArray = self.camera_in_robot[:2] + rays_r[:, :2] * s[:, None]
        return pts

    def ceiling_to_pixels(self, xy_robot: npt.ArrayLike, ceiling_height: float) -> FloatArray:
        """Pixels (N, 2) where ceiling points given in R's x-y (N, 2) appear (with distortion)."""
        xy = np.asarray(xy_robot, dtype=np.float64).reshape(-1, 2)
        pts_r = np.column_stack((xy, np.full(len(xy), ceiling_height)))
        pts_c = (pts_r - self.camera_in_robot) @ self.R_robot_camera  # R_CR = R_RC^T
        z = pts_c[:, 2]
        x, y = pts_c[:, 0] / z, pts_c[:, 1] / z
        return self.distort_normalized(np.column_stack((x, y)))

    def distort_normalized(self, xy: FloatArray) -> FloatArray:
        """Pixels of normalized coordinates (N, 2), through plumb_bob distortion and K."""
        x, y = xy[:, 0], xy[:, 1]
        if self.info.has_distortion:
            k1, k2, p1, p2, k3 = self.D[:5]
            r2 = x * x + y * y
            radial = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3))
            xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x)
            yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y
        else:
            xd, yd = x, y
        k = self.K
        out: FloatArray = np.column_stack((k[0, 0] * xd + k[0, 1] * yd + k[0, 2], k[1, 1] * yd + k[1, 2]))
        return out


def default_camera_file() -> Path:
    """The packaged reference camera (640x480, the paper's optics binned 4x, h_cam 0.07 m)."""
    return Path(__file__).with_name("data") / "reference_640x480.yaml"


def load_camera(path: str | Path | None) -> CameraInfo:
    """Load ``path``, or the packaged reference camera when ``path`` is empty."""
    return load_camera_info(path if path else default_camera_file())
