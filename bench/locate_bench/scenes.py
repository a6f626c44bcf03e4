"""The scenes of bench/locate.py: the sim's beacon and ceiling, the cameras, and the robots' true poses per case.

Every case's frames are rendered from the sim's defaults (``swarm.sim.config.SimConfig``) with a
fixed seed; ``build_cases`` draws the poses and makes the cameras (the tilted one through a
camera file, as a user would give it).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, Mount, UpwardCamera, dump_camera_info, load_camera_info
from swarm.core.geometry import FloatArray, Pose2
from swarm.sim.aruco_marker import ArucoMarker
from swarm.sim.clutter import Clutter
from swarm.sim.config import SimConfig
from swarm.sim.render import RenderParams

SIM = SimConfig()
BEACON_IN_WORLD = Pose2(*SIM.beacon.pose)
GEOMETRY = BeaconGeometry(SIM.beacon.a, SIM.beacon.b, SIM.beacon.r)
H = SIM.ceiling  # 2.70 m
H_CAM = 0.07
NOISE_SIGMA = 2.0
BLUR_640 = 0.8  # defocus sigma at 640 px wide; scaled with the width
DISC_RADIUS = 0.8
ANNULUS = (1.2, 2.0)
DISTORTION = (-0.28, 0.08, 0.0, 0.0, 0.0)
TILT = Mount(roll=math.radians(1.5), pitch=math.radians(1.0))
MOTION_EXPOSURE = 0.030
BEACON_METHODS = ("disks", "paper")


@dataclass(frozen=True)
class Case:
    """One scene and the methods measured on it; ``truths`` are the robots' poses in B (= marker frame)."""

    name: str
    info: CameraInfo  # the camera the frames are rendered with
    truths: tuple[Pose2, ...]
    methods: tuple[str, ...]
    locator_info: CameraInfo | None = None  # the camera the locators are given (None: the same)
    clutter: tuple[Clutter, ...] = ()
    velocity: tuple[float, float] = (0.0, 0.0)
    exposure: float = 0.0


def random_truths(rng: np.random.Generator, n: int, r_min: float, r_max: float) -> list[Pose2]:
    """Robot poses in B: positions uniform in the annulus r_min..r_max around M, headings uniform."""
    out = []
    for _ in range(n):
        radius = math.sqrt(rng.uniform(r_min**2, r_max**2))
        bearing = rng.uniform(-math.pi, math.pi)
        out.append(Pose2(radius * math.cos(bearing), radius * math.sin(bearing), rng.uniform(-math.pi, math.pi)))
    return out


def clutter_layout() -> tuple[Clutter, ...]:
    """A lit office ceiling around the beacon, placed in B and given in G."""
    b = BEACON_IN_WORLD

    def at(x: float, y: float) -> tuple[float, float]:
        p = b.apply(np.array([x, y]))
        return float(p[0]), float(p[1])

    items = [Clutter.disk(*at(x, y), radius=0.15, level=255.0) for x, y in ((1.0, 0.9), (-0.9, -0.8),
                                                                            (1.1, -1.0), (-0.8, 1.0))]
    items += [Clutter.tube(*at(x, y), length=1.2, width=0.05, theta=b.theta + t, level=250.0)
              for x, y, t in ((0.2, -0.75, 0.0), (-0.75, 0.1, math.pi / 2), (1.0, -0.1, math.pi / 2))]
    items += [Clutter.disk(*at(x, y), radius=0.07) for x, y in ((0.5, 0.45), (-0.4, -0.35))]
    items += [Clutter.disk(*at(x, y), radius=0.02) for x, y in ((0.25, -0.3), (-0.25, 0.4), (0.75, -0.3))]
    items.append(Clutter.disk(*at(0.45, 0.6), radius=GEOMETRY.r))  # a fourth disk of the beacon's size
    return tuple(items)


def nearest_wrong_triangle(clutter: Sequence[Clutter]) -> float:
    """Smallest relative side error (the disks locator's shape test) of any wrong disk triple."""
    pts = [BEACON_IN_WORLD.apply(GEOMETRY.points_in_beacon())[i] for i in range(3)]
    pts += [np.array([c.x, c.y]) for c in clutter if c.shape == "disk" and 0.4 <= c.radius / GEOMETRY.r <= 2.5]
    leg, base = GEOMETRY.leg, GEOMETRY.b
    best = math.inf
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            for k in range(j + 1, len(pts)):
                if (i, j, k) == (0, 1, 2):
                    continue
                p = (pts[i], pts[j], pts[k])
                s = [float(np.linalg.norm(p[(m + 1) % 3] - p[(m + 2) % 3])) for m in range(3)]
                err = min(max(abs(s[(a + 1) % 3] - leg) / leg, abs(s[(a + 2) % 3] - leg) / leg, abs(s[a] - base) / base)
                          for a in range(3))
                best = min(best, err)
    return best


def outline_in_view(camera: UpwardCamera, points_in_world: FloatArray, robot_in_world: Pose2) -> bool:
    px = camera.ceiling_to_pixels(robot_in_world.inverse().apply(points_in_world), H)
    w, h = camera.info.width, camera.info.height
    inside = np.all(px >= 1.0) and np.all(px[:, 0] <= w - 2) and np.all(px[:, 1] <= h - 2)
    return bool(np.all(np.isfinite(px)) and inside)


def beacon_outline() -> FloatArray:
    a = np.linspace(0.0, 2.0 * math.pi, 24, endpoint=False)
    ring = GEOMETRY.r * np.column_stack((np.cos(a), np.sin(a)))
    return np.vstack([BEACON_IN_WORLD.apply(c + ring) for c in GEOMETRY.points_in_beacon()])


def marker_outline(marker: ArucoMarker) -> FloatArray:
    h = (marker.modules / 2.0 + marker.quiet_modules) * marker.module_m
    s = np.linspace(-h, h, 9)
    local = np.vstack([np.column_stack((s, np.full(9, e))) for e in (-h, h)]
                      + [np.column_stack((np.full(9, e), s)) for e in (-h, h)])
    return marker.marker_in_world.apply(local)


def render_params(info: CameraInfo) -> RenderParams:
    return RenderParams(noise_sigma=NOISE_SIGMA, blur_sigma=BLUR_640 * info.width / 640.0)


def build_cases(frames: int, frames_full: int, seed: int, tmp: Path) -> list[Case]:
    rng = np.random.default_rng(seed)
    disc = tuple(random_truths(rng, frames, 0.0, DISC_RADIUS))
    vga = CameraInfo.reference(640, 480, h_cam=H_CAM)
    full = CameraInfo.reference(2592, 1944, h_cam=H_CAM)
    # the tilt goes through a camera file, as a user would give it
    path = tmp / "tilted.yaml"
    path.write_text(dump_camera_info(replace(vga, mount=TILT)))
    tilted = load_camera_info(path)
    # partial views: robots 1.2-2.0 m away, kept only if a beacon disk is cut or out of view
    cam = UpwardCamera(vga, h_cam=H_CAM)
    outline = beacon_outline()
    partial: list[Pose2] = []
    while len(partial) < frames:
        truth = random_truths(rng, 1, *ANNULUS)[0]
        if not outline_in_view(cam, outline, BEACON_IN_WORLD.compose(truth)):
            partial.append(truth)
    clutter = clutter_layout()
    every = (*BEACON_METHODS, "aruco")
    return [
        Case("clean 640x480", vga, disc, (*BEACON_METHODS, "aruco", "aruco-pnp")),
        Case("clean 2592x1944", full, disc[:frames_full], (*BEACON_METHODS, "aruco", "aruco-pnp", "aruco-w15")),
        Case("distortion k1 -0.28 k2 0.08", replace(vga, distortion=DISTORTION), disc, every),
        Case("tilt 1.5/1.0 deg, in camera file", tilted, disc, every),
        Case("tilt 1.5/1.0 deg, not in file", tilted, disc, ("disks", "aruco"), locator_info=vga),
        Case("clutter", vga, disc, every, clutter=clutter),
        Case("partial view (1.2-2.0 m)", vga, tuple(partial), every),
        Case("partial view + clutter", vga, tuple(partial), every, clutter=clutter),
        Case("motion 0.12 m/s, 30 ms", vga, disc, every, velocity=(0.12, 0.0), exposure=MOTION_EXPOSURE),
        Case("motion 0.12 m/s + 0.5 rad/s", vga, disc, every, velocity=(0.12, 0.5), exposure=MOTION_EXPOSURE),
    ]
