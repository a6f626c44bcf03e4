"""swarm.sim.render: the default frame is unchanged by the optional scene content, and each option
(clutter, motion blur, ArUco marker, defocus) puts in the frame what it says, where it says."""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np
import pytest

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2
from swarm.sim.aruco_marker import ArucoMarker
from swarm.sim.clutter import Clutter
from swarm.sim.render import CeilingRenderer, RenderParams, exposure_poses

H = 2.70
BEACON_IN_WORLD = Pose2(1.5, 1.5, 0.5236)
EXTENT = (0.0, 0.0, 3.0, 3.0)
POSES = (Pose2(1.5, 1.5, 0.0), Pose2(1.2, 1.9, 2.0), Pose2(2.1, 1.1, -1.0))


def make(camera: UpwardCamera | None = None, *, seed: int = 3, **kwargs: object) -> CeilingRenderer:
    return CeilingRenderer(
        camera=camera or UpwardCamera(CameraInfo.reference()), ceiling_height=H, geometry=BeaconGeometry(),
        beacon_in_world=BEACON_IN_WORLD, extent=EXTENT, seed=seed, **kwargs,  # type: ignore[arg-type]
    )


def pixel_of(camera: UpwardCamera, point_in_world: tuple[float, float], robot_in_world: Pose2) -> tuple[int, int]:
    uv = camera.ceiling_to_pixels(robot_in_world.inverse().apply(np.array([point_in_world])), H)[0]
    return round(float(uv[0])), round(float(uv[1]))


# --- the default frame ---------------------------------------------------------------------------


def test_options_off_give_the_default_frames() -> None:
    far = (Clutter.disk(40.0, 40.0, 0.15),)  # clutter far out of view draws nothing
    plain, off, far_off = make(), make(clutter=(), marker=None, show_beacon=True), make(clutter=far)
    for pose in POSES:
        expected = plain.render(pose)
        assert np.array_equal(off.render(pose, velocity=(0.0, 0.0), exposure=0.0, blur_sigma=None), expected)
        assert np.array_equal(far_off.render(pose, velocity=(0.3, 0.2), exposure=0.0), expected)


def test_an_option_used_once_leaves_the_following_frames_unchanged() -> None:
    plain, mixed = make(), make()
    expected = [plain.render(p) for p in POSES]
    assert np.array_equal(mixed.render(POSES[0]), expected[0])
    blurred = mixed.render(POSES[1], velocity=(0.2, 0.5), exposure=0.05, blur_sigma=1.5)
    assert not np.array_equal(blurred, expected[1])
    assert np.array_equal(mixed.render(POSES[2]), expected[2])  # same noise stream, same frame


def test_default_params_with_a_distorted_camera_unchanged_by_options_off() -> None:
    info = replace(CameraInfo.reference(), distortion=(-0.28, 0.08, 0.0, 0.0, 0.0))
    camera = UpwardCamera(info)
    plain, off = make(camera), make(camera, clutter=(), marker=None)
    for pose in POSES:
        assert np.array_equal(off.render(pose, exposure=0.0), plain.render(pose))


# --- clutter -------------------------------------------------------------------------------------


def test_lamp_and_tube_appear_where_projected() -> None:
    camera = UpwardCamera(CameraInfo.reference())
    lamp = Clutter.disk(2.0, 0.9, 0.15, level=255.0)
    tube = Clutter.tube(0.9, 1.0, 1.2, 0.05, theta=0.4, level=250.0)
    robot = Pose2(1.5, 1.2, 0.3)
    lit, dark = make(camera, clutter=(lamp, tube)), make(camera)
    with_clutter, without = lit.render(robot), dark.render(robot)

    def on_tube(along: float, across: float) -> tuple[float, float]:
        c, s = math.cos(tube.theta), math.sin(tube.theta)
        return tube.x + c * along - s * across, tube.y + s * along + c * across

    bright = [(lamp.x, lamp.y), (lamp.x + 0.12, lamp.y), on_tube(0.0, 0.0), on_tube(-0.55, 0.0), on_tube(0.55, 0.01)]
    for point in bright:
        u, v = pixel_of(camera, point, robot)
        assert 0 <= u < 640 and 0 <= v < 480
        assert with_clutter[v, u] >= 235, (point, with_clutter[v, u])
        assert without[v, u] < 120
    for point in [(lamp.x + 0.2, lamp.y), on_tube(0.0, 0.1), on_tube(0.68, 0.0)]:
        u, v = pixel_of(camera, point, robot)
        assert with_clutter[v, u] < 120, (point, with_clutter[v, u])


def test_clutter_disk_is_drawn_like_a_beacon_disk() -> None:
    # clutter disks of the beacon's size and level where its disks are, beacon hidden: the same frame
    camera = UpwardCamera(CameraInfo.reference())
    centres = BEACON_IN_WORLD.apply(BeaconGeometry().points_in_beacon())
    twins = tuple(Clutter.disk(float(x), float(y), BeaconGeometry().r) for x, y in centres)
    beacon, clutter = make(camera), make(camera, clutter=twins, show_beacon=False)
    for pose in POSES:
        assert np.array_equal(beacon.render(pose), clutter.render(pose))


def test_bad_clutter_rejected() -> None:
    with pytest.raises(ConfigError, match="radius"):
        Clutter.disk(0.0, 0.0, -0.1)
    with pytest.raises(ConfigError, match="width"):
        Clutter.tube(0.0, 0.0, 1.2, 0.0)
    with pytest.raises(ConfigError, match="shape"):
        Clutter("star", 0.0, 0.0, radius=0.1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="level"):
        Clutter.disk(0.0, 0.0, 0.1, level=300.0)


# --- motion blur ---------------------------------------------------------------------------------


def moments(weights: np.ndarray) -> tuple[float, float, float, float]:
    """Weighted mean and variance along u and along v (pixels, pixels squared) of a window."""
    w = np.clip(weights, 0.0, None)
    vs, us = np.mgrid[0 : w.shape[0], 0 : w.shape[1]]
    total = float(w.sum())
    mu, mv = float((w * us).sum()) / total, float((w * vs).sum()) / total
    return mu, mv, float((w * (us - mu) ** 2).sum()) / total, float((w * (vs - mv) ** 2).sum()) / total


def test_motion_blur_smears_a_disk_along_the_motion() -> None:
    camera = UpwardCamera(CameraInfo.reference())
    robot = BEACON_IN_WORLD.compose(Pose2(0.0, 0.0, 0.0))  # heading along B's x: image u along M -> N
    n_in_world = BEACON_IN_WORLD.apply(BeaconGeometry().points_in_beacon())[0]
    cu, cv = pixel_of(camera, (float(n_in_world[0]), float(n_in_world[1])), robot)
    window = np.s_[cv - 30 : cv + 31, cu - 30 : cu + 31]
    exact = RenderParams(noise_sigma=0.0, blur_sigma=0.0)

    def disk_only(**motion: object) -> np.ndarray:
        """The disk N's brightness above the (equally blurred) ceiling behind it."""
        lit = make(camera, params=exact).render(robot, **motion)  # type: ignore[arg-type]
        bare = make(camera, params=exact, show_beacon=False).render(robot, **motion)  # type: ignore[arg-type]
        return (lit.astype(float) - bare.astype(float))[window]

    still, moving = disk_only(), disk_only(velocity=(0.5, 0.0), exposure=0.1, subframes=16)
    # forward (x_R = u) at 0.5 m/s for 0.1 s: the ceiling slides 5 cm, d = 9.5 px, against u
    d_px = 0.05 * camera.K[0, 0] / (H - camera.h_cam)
    mu0, mv0, var_u0, var_v0 = moments(still)
    mu1, mv1, var_u1, var_v1 = moments(moving)
    assert var_u1 - var_u0 == pytest.approx(d_px**2 / 12.0 * (1 - 1 / 16**2), rel=0.1)  # a uniform smear of d
    assert abs(var_v1 - var_v0) < 0.3  # nothing across the motion
    assert abs(mu1 - mu0) < 0.1 and abs(mv1 - mv0) < 0.1  # centred on the given pose
    # the bright area (above a fifth of the disk's contrast) is longer along u, as wide along v
    bright0, bright1 = still > 33.0, moving > 33.0
    length = [int(np.ptp(np.flatnonzero(b.any(axis=0)))) for b in (bright0, bright1)]
    width = [int(np.ptp(np.flatnonzero(b.any(axis=1)))) for b in (bright0, bright1)]
    assert length[1] - length[0] >= 0.5 * d_px, length
    assert abs(width[1] - width[0]) <= 1, width


def test_exposure_poses_are_centred_on_the_arc() -> None:
    pose = Pose2(1.0, 2.0, 0.5)
    poses = exposure_poses(pose, (0.2, 0.0), 0.1, 10)
    xs = np.array([[p.x, p.y] for p in poses])
    assert np.allclose(xs.mean(axis=0), [1.0, 2.0])
    assert math.dist(xs[0], xs[-1]) == pytest.approx(0.2 * 0.1 * 9 / 10)
    turning = exposure_poses(pose, (0.0, 1.0), 0.1, 8)
    assert all(math.hypot(p.x - 1.0, p.y - 2.0) < 1e-12 for p in turning)
    assert turning[-1].theta - turning[0].theta == pytest.approx(0.1 * 7 / 8)
    assert exposure_poses(pose, (0.2, 0.1), 0.0, 12) == [pose]
    with pytest.raises(ValueError, match="exposure"):
        exposure_poses(pose, (0.2, 0.0), -0.01, 12)


# --- ArUco marker scene --------------------------------------------------------------------------


def detect(image: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
    params = cv2.aruco.DetectorParameters()
    params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    detector = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50), params)
    corners, ids, _ = detector.detectMarkers(image)
    return (np.asarray(corners[0]).reshape(4, 2) if ids is not None else np.empty((0, 2))), ids


def expected_corners(camera: UpwardCamera, marker: ArucoMarker, robot_in_world: Pose2) -> FloatArray:
    world = marker.marker_in_world.apply(marker.corners_in_marker())
    return camera.ceiling_to_pixels(robot_in_world.inverse().apply(world), H)


@pytest.mark.parametrize("distortion", [(0.0,) * 5, (-0.28, 0.08, 0.0, 0.0, 0.0)])
def test_aruco_marker_scene_is_detected_at_its_corners(distortion: tuple[float, ...]) -> None:
    camera = UpwardCamera(replace(CameraInfo.reference(), distortion=distortion))
    marker = ArucoMarker(BEACON_IN_WORLD)
    renderer = make(camera, marker=marker, show_beacon=False)
    rng = np.random.default_rng(5)
    for _ in range(5):
        radius, bearing = 0.7 * math.sqrt(rng.uniform()), rng.uniform(-math.pi, math.pi)
        robot = BEACON_IN_WORLD.compose(Pose2(radius * math.cos(bearing), radius * math.sin(bearing),
                                              rng.uniform(-math.pi, math.pi)))
        corners, ids = detect(renderer.render(robot))
        assert ids is not None and ids.ravel().tolist() == [0]
        # ArUco's corner order (top-left first, as printed) matches the marker frame's corners
        assert np.max(np.linalg.norm(corners - expected_corners(camera, marker, robot), axis=1)) < 0.5


def test_marker_only_scene_has_no_beacon_disks() -> None:
    camera = UpwardCamera(CameraInfo.reference())
    robot = BEACON_IN_WORLD.compose(Pose2(0.0, 0.3, 0.0))
    image = make(camera, marker=ArucoMarker(Pose2(0.5, 0.5, 0.0)), show_beacon=False).render(robot)
    for p in BEACON_IN_WORLD.apply(BeaconGeometry().points_in_beacon()):
        u, v = pixel_of(camera, (float(p[0]), float(p[1])), robot)
        assert 0 <= u < 640 and 0 <= v < 480
        assert image[v, u] < 120


def test_defocus_per_frame() -> None:
    pose = POSES[0]
    sharp = make(params=RenderParams(noise_sigma=0.0, blur_sigma=0.0)).render(pose)
    default = make(params=RenderParams(noise_sigma=0.0)).render(pose, blur_sigma=0.0)
    assert np.array_equal(sharp, default)
    soft = make(params=RenderParams(noise_sigma=0.0)).render(pose, blur_sigma=3.0)
    assert soft.max() < sharp.max()
