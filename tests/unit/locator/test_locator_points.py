"""robot.beacon_locator (+ robot.blobs): the robot's beacon-frame pose from one frame.

Part 1 checks the pose maths on exact synthetic points, part 2 the verification steps, part 3 the
locator's own checks (test_locator_rendered.py runs the whole pipeline on rendered frames). A wrong
pose is worse than none, so every test also checks that nothing but the true pose is ever accepted.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from robot.beacon_locator import BeaconFix, BeaconLocator, NoBeacon
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import FloatArray, Pose2, angle_diff
from swarm.sim.render import CeilingRenderer
from tests.unit.locator.scenes import (
    BEACON_IN_WORLD,
    LABELS,
    H,
    assert_pose_close,
    ceiling_in_robot,
    disk_pixels,
    fake_blob,
    random_pose,
    whole_in_view,
)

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
