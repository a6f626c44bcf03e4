"""robot.beacon_locator (+ robot.blobs, swarm.sim.render): the robot's beacon-frame pose from one frame.

Part 1 checks the pose maths on exact synthetic points, part 2 the verification steps, part 3 the
whole pipeline on frames rendered by the simulator's renderer. A wrong pose is worse than none, so
every test also checks that nothing but the true pose is ever accepted.
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
import pytest

from robot.beacon_locator import BeaconFix, BeaconLocator, NoBeacon
from robot.blobs import Blob, find_blobs
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2, angle_diff
from swarm.sim.render import CeilingRenderer

H = 2.70
WIDTH, HEIGHT = 640, 480
LABELS = ("N", "J", "Q")
BEACON_IN_WORLD = Pose2(1.5, 1.5, 0.5236)


@pytest.fixture(scope="module")
def camera() -> UpwardCamera:
    return UpwardCamera(CameraInfo.reference())


@pytest.fixture(scope="module")
def geometry() -> BeaconGeometry:
    return BeaconGeometry()


@pytest.fixture(scope="module")
def locator(camera: UpwardCamera, geometry: BeaconGeometry) -> BeaconLocator:
    return BeaconLocator(camera=camera, geometry=geometry, ceiling_height=H)


@pytest.fixture
def renderer(camera: UpwardCamera, geometry: BeaconGeometry) -> CeilingRenderer:
    return CeilingRenderer(
        camera=camera, ceiling_height=H, geometry=geometry, beacon_in_world=BEACON_IN_WORLD,
        extent=(0.0, 0.0, 3.0, 3.0), seed=1,
    )


def random_pose(rng: np.random.Generator, max_radius: float) -> Pose2:
    radius = max_radius * math.sqrt(rng.uniform())
    bearing = rng.uniform(-math.pi, math.pi)
    return Pose2(radius * math.cos(bearing), radius * math.sin(bearing), rng.uniform(-math.pi, math.pi))


def assert_pose_close(got: Pose2, truth: Pose2, tol_m: float, tol_rad: float) -> None:
    err_m = math.hypot(got.x - truth.x, got.y - truth.y)
    err_rad = abs(angle_diff(got.theta, truth.theta))
    assert err_m < tol_m and err_rad < tol_rad, (
        f"pose {got} vs truth {truth}: {1000 * err_m:.3f} mm, {math.degrees(err_rad):.4f} deg"
    )


def ceiling_in_robot(points_in_beacon: FloatArray, robot_in_beacon: Pose2) -> FloatArray:
    return robot_in_beacon.inverse().apply(points_in_beacon)


def disk_pixels(camera: UpwardCamera, geometry: BeaconGeometry, robot_in_beacon: Pose2) -> FloatArray:
    """Pixel centres of N, J, Q, shape (3, 2)."""
    return camera.ceiling_to_pixels(ceiling_in_robot(geometry.points_in_beacon(), robot_in_beacon), H)


def radius_px(camera: UpwardCamera, geometry: BeaconGeometry) -> float:
    return geometry.r * camera.K[0, 0] / (H - camera.h_cam)


def whole_in_view(px: FloatArray, margin: float) -> bool:
    return bool(np.all((px[:, 0] >= margin) & (px[:, 0] <= WIDTH - 1 - margin)
                       & (px[:, 1] >= margin) & (px[:, 1] <= HEIGHT - 1 - margin)))


def fake_blob(u: float, v: float) -> Blob:
    return Blob(u=u, v=v, area=177, radius=7.5, peak=235.0, touches_border=False, fill=0.78, aspect=1.0)


# --- 1. pose maths on exact points ----------------------------------------------------------------


@pytest.mark.parametrize("seed", range(5))
def test_from_points_every_order_recovers_pose(
    seed: int, camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    rng = np.random.default_rng(seed)
    for _ in range(6):
        truth = random_pose(rng, 0.8)
        ceiling = ceiling_in_robot(geometry.points_in_beacon(), truth)
        uv = camera.ceiling_to_pixels(ceiling, H)
        for order in itertools.permutations(range(3)):  # includes every J <-> Q swap
            idx = list(order)
            fix = locator.from_points(uv[idx], ceiling[idx])
            assert isinstance(fix, BeaconFix), (order, fix)
            assert_pose_close(fix.robot_in_beacon, truth, 1e-6, 1e-6)
            for k, label in enumerate(LABELS):
                assert fix.points_px[label] == pytest.approx(tuple(uv[k]), abs=1e-9), (order, label)
            assert fix.angle_deg == pytest.approx(90.0, abs=1e-6)
            assert fix.residual_m < 1e-9
            assert fix.quality == pytest.approx(1.0, abs=1e-6)


def test_from_points_through_back_projection(
    camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    rng = np.random.default_rng(10)
    for _ in range(10):
        truth = random_pose(rng, 0.8)
        uv = disk_pixels(camera, geometry, truth)[[2, 0, 1]]
        fix = locator.from_points(uv, camera.pixels_to_ceiling(uv, H))
        assert isinstance(fix, BeaconFix)
        assert_pose_close(fix.robot_in_beacon, truth, 1e-6, 1e-6)


def test_from_blobs_picks_the_beacon_among_decoys(
    camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    rng = np.random.default_rng(11)
    for _ in range(10):
        truth = random_pose(rng, 0.5)
        uv = disk_pixels(camera, geometry, truth)
        decoys = rng.uniform([50, 50], [590, 430], (4, 2))
        # keep decoys clear of the beacon's disks so they cannot pass for one of them
        decoys = np.array([d for d in decoys if np.min(np.hypot(*(uv - d).T)) > 60.0])
        pts = np.vstack((decoys, uv)) if len(decoys) else uv
        blobs = [fake_blob(float(u), float(v)) for u, v in rng.permutation(pts)]
        fix = locator.from_blobs(blobs)
        if isinstance(fix, BeaconFix):
            assert_pose_close(fix.robot_in_beacon, truth, 1e-6, 1e-6)
        else:
            # a decoy triple can only win if it fits the geometry better than the exact beacon: never
            pytest.fail(f"beacon not found among decoys: {fix}")


# --- 2. a mirrored (left-handed) beacon ---------------------------------------------------------


@pytest.mark.parametrize("seed", range(3))
def test_mirrored_triangle_does_not_yield_the_true_pose(
    seed: int, camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    """What the camera would see if J and Q traded places, i.e. the beacon were left-handed.

    The three disks are identical and the triangle is isosceles, so a mirror image of the beacon is
    the same triangle seen from another pose: handedness must then give that other pose, not the
    robot's true one.
    """
    rng = np.random.default_rng(100 + seed)
    checked = 0
    while checked < 8:
        truth = random_pose(rng, 0.8)
        if abs(truth.y) < 0.05:
            continue  # the mirror of a pose on B's x axis heading along it is the same pose
        mirror = np.array([1.0, -1.0])
        ceiling = ceiling_in_robot(geometry.points_in_beacon(), truth) * mirror
        uv = camera.ceiling_to_pixels(ceiling, H)
        for order in itertools.permutations(range(3)):
            idx = list(order)
            result = locator.from_points(uv[idx], ceiling[idx])
            if isinstance(result, BeaconFix):
                p = result.robot_in_beacon
                far = math.hypot(p.x - truth.x, p.y - truth.y) > 0.05 or abs(angle_diff(p.theta, truth.theta)) > 0.05
                assert far, f"mirrored beacon accepted as the true pose {truth}"
            else:
                assert result.reason
        checked += 1


def test_mirrored_triangle_swaps_j_and_q_labels(
    camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    truth = Pose2(0.2, 0.3, 0.4)
    ceiling = ceiling_in_robot(geometry.points_in_beacon(), truth)
    uv = camera.ceiling_to_pixels(ceiling, H)
    fix = locator.from_points(uv, ceiling)
    assert isinstance(fix, BeaconFix)
    mirrored = ceiling * np.array([1.0, -1.0])
    uv_m = camera.ceiling_to_pixels(mirrored, H)
    fix_m = locator.from_points(uv_m, mirrored)
    assert isinstance(fix_m, BeaconFix)
    # the disk that sat where J would be is now labelled Q, and vice versa
    assert fix_m.points_px["J"] == pytest.approx(tuple(uv_m[2]))
    assert fix_m.points_px["Q"] == pytest.approx(tuple(uv_m[1]))


# --- 3. verification ----------------------------------------------------------------------------


def displaced_apex(geometry: BeaconGeometry, angle_deg: float) -> FloatArray:
    """N, J, Q in B with N moved on its circle around M so that MN makes ``angle_deg`` with QJ."""
    phi = math.radians(90.0 - angle_deg)
    n = geometry.a * np.array([math.cos(phi), math.sin(phi)])
    return np.array([n, [0.0, geometry.b / 2], [0.0, -geometry.b / 2]])


@pytest.mark.parametrize("angle", [75.0, 105.0, 79.0, 101.0])
def test_wrong_apex_angle_gives_no_beacon(
    angle: float, camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    rng = np.random.default_rng(int(angle))
    for _ in range(5):
        truth = random_pose(rng, 0.8)
        ceiling = ceiling_in_robot(displaced_apex(geometry, angle), truth)
        uv = camera.ceiling_to_pixels(ceiling, H)
        for order in itertools.permutations(range(3)):
            result = locator.from_points(uv[list(order)], ceiling[list(order)])
            assert isinstance(result, NoBeacon), result
            assert "outside (80, 100)" in result.reason
            assert f"{angle:.1f} deg" in result.reason


def test_apex_angle_inside_range_accepted(
    camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    truth = Pose2(0.1, -0.2, 1.0)
    ceiling = ceiling_in_robot(displaced_apex(geometry, 85.0), truth)
    fix = locator.from_points(camera.ceiling_to_pixels(ceiling, H), ceiling)
    assert isinstance(fix, BeaconFix)
    assert fix.angle_deg == pytest.approx(85.0, abs=1e-6)
    assert fix.quality < 0.6  # penalised for the angle


def test_equilateral_triangle_apex_ambiguous(camera: UpwardCamera, locator: BeaconLocator) -> None:
    side = 0.4
    tri = np.array([[0.0, 0.0], [side, 0.0], [side / 2, side * math.sqrt(3) / 2]])
    result = locator.from_points(camera.ceiling_to_pixels(tri, H), tri)
    assert isinstance(result, NoBeacon)
    assert "ambiguous" in result.reason


def test_scaled_triangle_rejected_by_from_blobs(
    camera: UpwardCamera, geometry: BeaconGeometry, locator: BeaconLocator
) -> None:
    rng = np.random.default_rng(3)
    for _ in range(10):
        truth = random_pose(rng, 0.5)
        uv = camera.ceiling_to_pixels(ceiling_in_robot(1.5 * geometry.points_in_beacon(), truth), H)
        result = locator.from_blobs([fake_blob(float(u), float(v)) for u, v in uv])
        assert isinstance(result, NoBeacon), result
        assert "inconsistent" in result.reason


def test_scaled_triangle_rejected_by_locate(camera: UpwardCamera, locator: BeaconLocator) -> None:
    big = BeaconGeometry(a=0.45 * 1.5, b=0.30 * 1.5, r=0.04)
    render = CeilingRenderer(
        camera=camera, ceiling_height=H, geometry=big, beacon_in_world=BEACON_IN_WORLD,
        extent=(0.0, 0.0, 3.0, 3.0), seed=2,
    )
    rng = np.random.default_rng(4)
    for _ in range(5):
        robot_in_beacon = random_pose(rng, 0.3)
        px = disk_pixels(camera, big, robot_in_beacon)
        assert whole_in_view(px, 15.0)
        result = locator.locate(render.render(BEACON_IN_WORLD.compose(robot_in_beacon)))
        assert isinstance(result, NoBeacon), result
        assert "inconsistent" in result.reason


def test_locator_rejects_ceiling_below_camera(camera: UpwardCamera, geometry: BeaconGeometry) -> None:
    with pytest.raises(ConfigError, match="above the camera"):
        BeaconLocator(camera=camera, geometry=geometry, ceiling_height=0.05)


# --- 4. end to end on rendered frames -------------------------------------------------------------


def truth_in_beacon(robot_in_world: Pose2) -> Pose2:
    return BEACON_IN_WORLD.inverse().compose(robot_in_world)


def test_rendered_frames_give_accurate_fixes(
    renderer: CeilingRenderer, locator: BeaconLocator, camera: UpwardCamera, geometry: BeaconGeometry
) -> None:
    rng = np.random.default_rng(2024)
    margin = radius_px(camera, geometry) + 3.0
    in_view = 0
    for i in range(100):
        robot_in_world = BEACON_IN_WORLD.compose(random_pose(rng, 0.8))
        truth = truth_in_beacon(robot_in_world)
        image = renderer.render(robot_in_world)
        assert image.shape == (HEIGHT, WIDTH) and image.dtype == np.uint8
        result = locator.locate(image)
        px = disk_pixels(camera, geometry, truth)
        if whole_in_view(px, margin):
            in_view += 1
            assert isinstance(result, BeaconFix), f"frame {i} at {truth}: {result}"
        if isinstance(result, BeaconFix):  # a fix must be right, whether or not the beacon was fully in view
            assert_pose_close(result.robot_in_beacon, truth, 0.005, math.radians(0.2))
            for k, label in enumerate(LABELS):
                assert math.dist(result.points_px[label], px[k]) < 0.5, (i, label)
            assert 0.0 <= result.quality <= 1.0
    assert in_view >= 90  # the test is about fixes: most frames must see the whole beacon


@pytest.mark.parametrize("painted", range(3))
def test_one_disk_painted_over_gives_no_beacon(
    painted: int, renderer: CeilingRenderer, locator: BeaconLocator, camera: UpwardCamera, geometry: BeaconGeometry
) -> None:
    rng = np.random.default_rng(50 + painted)
    cover = round(2 * radius_px(camera, geometry)) + 3
    for _ in range(5):
        robot_in_world = BEACON_IN_WORLD.compose(random_pose(rng, 0.6))
        image = renderer.render(robot_in_world)
        assert isinstance(locator.locate(image), BeaconFix)  # before painting, the frame is good
        u, v = disk_pixels(camera, geometry, truth_in_beacon(robot_in_world))[painted]
        cv2.circle(image, (round(u), round(v)), cover, int(np.median(image)), thickness=-1)
        result = locator.locate(image)
        assert isinstance(result, NoBeacon), result
        assert "2 candidate disks" in result.reason


@pytest.mark.parametrize("bearing_deg", [0, 60, 135, 200, 290])
def test_beacon_out_of_view_gives_no_beacon(
    bearing_deg: float, renderer: CeilingRenderer, locator: BeaconLocator
) -> None:
    b = math.radians(bearing_deg)
    robot_in_world = BEACON_IN_WORLD.compose(Pose2(2.5 * math.cos(b), 2.5 * math.sin(b), 0.3 * bearing_deg))
    result = locator.locate(renderer.render(robot_in_world))
    assert isinstance(result, NoBeacon), result
    assert result.reason.startswith("no beacon")


def test_blank_frame_gives_no_bright_spot(locator: BeaconLocator) -> None:
    flat = np.full((HEIGHT, WIDTH), 70, dtype=np.uint8)
    result = locator.locate(flat)
    assert isinstance(result, NoBeacon)
    assert "no bright spot" in result.reason
    rng = np.random.default_rng(0)
    noisy = np.clip(rng.normal(70.0, 2.0, (HEIGHT, WIDTH)), 0, 255).astype(np.uint8)
    result = locator.locate(noisy)
    assert isinstance(result, NoBeacon)
    assert "no bright spot" in result.reason
    blobs, note = find_blobs(noisy)
    assert blobs == [] and "no bright spot" in note


def test_colour_frame_accepted(renderer: CeilingRenderer, locator: BeaconLocator) -> None:
    robot_in_world = BEACON_IN_WORLD.compose(Pose2(0.1, 0.2, 0.3))
    bgr = np.asarray(cv2.cvtColor(renderer.render(robot_in_world), cv2.COLOR_GRAY2BGR), dtype=np.uint8)
    assert bgr.shape == (HEIGHT, WIDTH, 3)
    fix = locator.locate(bgr)
    assert isinstance(fix, BeaconFix)
    assert_pose_close(fix.robot_in_beacon, truth_in_beacon(robot_in_world), 0.005, math.radians(0.2))


def test_extra_disk_one_metre_away_still_gives_true_pose(
    renderer: CeilingRenderer, locator: BeaconLocator, camera: UpwardCamera, geometry: BeaconGeometry
) -> None:
    rng = np.random.default_rng(77)
    r_px = radius_px(camera, geometry)
    tried = 0
    while tried < 8:
        robot_in_beacon = random_pose(rng, 0.3)
        bearing = rng.uniform(-math.pi, math.pi)
        extra_in_beacon = np.array([[math.cos(bearing), math.sin(bearing)]])  # 1 m from M
        extra_px = camera.ceiling_to_pixels(ceiling_in_robot(extra_in_beacon, robot_in_beacon), H)
        if not whole_in_view(extra_px, r_px + 3):
            continue
        tried += 1
        robot_in_world = BEACON_IN_WORLD.compose(robot_in_beacon)
        image = renderer.render(robot_in_world)
        (u, v), = extra_px
        shift = 4  # sub-pixel centre for cv2.circle
        centre = (round(u * 2**shift), round(v * 2**shift))
        cv2.circle(image, centre, round(r_px * 2**shift), 235, thickness=-1, lineType=cv2.LINE_AA, shift=shift)
        blobs, _ = find_blobs(image)
        assert len(blobs) >= 4
        result = locator.locate(image)
        assert isinstance(result, BeaconFix), result
        assert_pose_close(result.robot_in_beacon, truth_in_beacon(robot_in_world), 0.005, math.radians(0.2))


def robot_with_disk_at_pixel(
    camera: UpwardCamera, geometry: BeaconGeometry, disk: int, uv: tuple[float, float], theta: float
) -> Pose2:
    """The robot pose in B at heading ``theta`` that puts disk ``disk`` (0 N, 1 J, 2 Q) at pixel ``uv``."""
    p_robot = camera.pixels_to_ceiling([uv], H)[0]
    c, s = math.cos(theta), math.sin(theta)
    target = geometry.points_in_beacon()[disk]
    return Pose2(target[0] - (c * p_robot[0] - s * p_robot[1]), target[1] - (s * p_robot[0] + c * p_robot[1]), theta)


def test_beacon_partly_outside_the_image_gives_no_beacon(
    renderer: CeilingRenderer, locator: BeaconLocator, camera: UpwardCamera, geometry: BeaconGeometry
) -> None:
    """One disk cut by the image border, the other two whole: never a fix."""
    rng = np.random.default_rng(31)
    r_px = radius_px(camera, geometry)
    frames = 0
    while frames < 20:
        disk = int(rng.integers(0, 3))
        side = int(rng.integers(0, 4))
        offset = rng.uniform(-0.8, 0.8) * r_px  # centre within 0.8 r of the edge: the disk is cut
        along = rng.uniform(0.2, 0.8)
        edges = {
            0: (-0.5 + offset, along * HEIGHT),
            1: (WIDTH - 0.5 + offset, along * HEIGHT),
            2: (along * WIDTH, -0.5 + offset),
            3: (along * WIDTH, HEIGHT - 0.5 + offset),
        }
        truth = robot_with_disk_at_pixel(camera, geometry, disk, edges[side], rng.uniform(-math.pi, math.pi))
        px = disk_pixels(camera, geometry, truth)
        assert math.dist(px[disk], edges[side]) < 1e-6
        others = [k for k in range(3) if k != disk]
        if not whole_in_view(px[others], r_px + 3):
            continue
        frames += 1
        result = locator.locate(renderer.render(BEACON_IN_WORLD.compose(truth)))
        assert isinstance(result, NoBeacon), f"false accept with disk {LABELS[disk]} cut: {result}"
        assert "border" in result.reason or "candidate" in result.reason, result.reason
