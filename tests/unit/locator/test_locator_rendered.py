"""robot.beacon_locator end to end on frames rendered by the simulator's renderer (swarm.sim.render):
accurate fixes, and no fix when a disk is painted over, out of view, cut by the border, or when
the frame is blank; an extra disk does not move the fix."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from robot.beacon_locator import BeaconFix, BeaconLocator, NoBeacon
from robot.blobs import find_blobs
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.geometry import Pose2
from swarm.sim.render import CeilingRenderer
from tests.unit.locator.scenes import (
    BEACON_IN_WORLD,
    HEIGHT,
    LABELS,
    WIDTH,
    H,
    assert_pose_close,
    ceiling_in_robot,
    disk_pixels,
    radius_px,
    random_pose,
    whole_in_view,
)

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
