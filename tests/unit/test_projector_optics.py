"""swarm.sim.projector_optics and the renderer's projected disks: where a tilted projector puts the
disks (the keystone), what the robot's locator then reports, and that defocus, vignetting and room
light leave the fix where it was. Seeded renders of the reference camera."""

from __future__ import annotations

import math

import numpy as np
import pytest

from navigator.keystone import beacon_as_projected, landed
from robot.beacon_locator import BeaconFix
from robot.locators import make_locator
from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, UpwardCamera
from swarm.core.errors import ConfigError
from swarm.core.geometry import Pose2
from swarm.sim.projector_optics import ProjectorOptics
from swarm.sim.render import CeilingRenderer

H, H_CAM = 2.70, 0.07
GEOMETRY = BeaconGeometry(0.45, 0.30, 0.04)
BEACON = Pose2(1.5, 1.5, 0.3)
NOMINAL = BEACON.apply(GEOMETRY.points_in_beacon())


def test_an_upright_projector_puts_the_disks_where_designed() -> None:
    centres, jac, bright = ProjectorOptics().place(NOMINAL, (BEACON.x, BEACON.y), H)
    assert centres == pytest.approx(NOMINAL, abs=1e-9)
    assert jac == pytest.approx(np.repeat(np.eye(2)[None], 3, axis=0), abs=1e-6)
    assert bright == pytest.approx(np.ones(3))


def test_a_tilted_projector_moves_the_disks_by_the_depth_times_the_tilt() -> None:
    optics = ProjectorOptics(height_m=0.15, tilt_y=math.radians(1.0))
    centres, jac, _ = optics.place(NOMINAL, (BEACON.x, BEACON.y), H)
    shift = centres - NOMINAL
    assert shift[:, 0] == pytest.approx((H - 0.15) * math.tan(math.radians(1.0)), rel=0.05)  # about 44.5 mm
    assert np.abs(shift[:, 1]).max() < 1e-3
    assert not np.allclose(jac, np.eye(2), atol=1e-4)  # and the disks are ellipses


def test_vignetting_dims_the_disks_far_from_the_axis() -> None:
    _, _, bright = ProjectorOptics(vignetting=0.3, edge_m=0.6).place(NOMINAL, (BEACON.x, BEACON.y), H)
    rho = np.hypot(*(NOMINAL - np.array([BEACON.x, BEACON.y])).T)
    assert bright == pytest.approx(1.0 - 0.3 * (rho / 0.6) ** 2)


@pytest.mark.parametrize("bad", [dict(tilt_x=0.3), dict(vignetting=1.0), dict(defocus_m=-0.001),
                                 dict(ambient=float("nan"))])
def test_impossible_optics_are_refused(bad: dict[str, float]) -> None:
    with pytest.raises(ConfigError):
        ProjectorOptics(**bad)


def fix(optics: ProjectorOptics | None, truth: Pose2) -> Pose2:
    camera = UpwardCamera(CameraInfo.reference(), h_cam=H_CAM)
    renderer = CeilingRenderer(camera=camera, ceiling_height=H, geometry=GEOMETRY, beacon_in_world=BEACON,
                               extent=(0.0, 0.0, 3.0, 3.0), seed=1, projector=optics)
    result = make_locator("disks", camera=camera, geometry=GEOMETRY, ceiling_height=H).locate(
        renderer.render(BEACON.compose(truth)))
    assert isinstance(result, BeaconFix), result
    return result.robot_in_beacon


TRUTH = Pose2(0.2, -0.1, 0.7)


def test_the_robot_reports_its_pose_off_by_the_keystone_it_cannot_know() -> None:
    got = fix(ProjectorOptics(tilt_y=math.radians(0.5)), TRUTH)
    in_world = BEACON.compose(got)
    truth_in_world = BEACON.compose(TRUTH)
    # the disks moved +x in G by (H - h) tan(0.5 deg), about 22 mm: the robot, measuring against them, is
    # placed that much short of where it is
    assert in_world.x - truth_in_world.x == pytest.approx(-(H - 0.15) * math.tan(math.radians(0.5)), abs=0.002)
    assert abs(in_world.y - truth_in_world.y) < 0.002


def test_defocus_vignetting_and_room_light_leave_the_fix_in_place() -> None:
    got = fix(ProjectorOptics(defocus_m=0.005, vignetting=0.3, ambient=60.0), TRUTH)
    assert math.hypot(got.x - TRUTH.x, got.y - TRUTH.y) < 0.001
    assert abs(math.degrees(got.theta - TRUTH.theta)) < 0.1


def test_a_navigator_that_knows_its_mount_announces_where_the_beacon_lands() -> None:
    tilt = math.radians(1.0)
    where = beacon_as_projected(GEOMETRY, BEACON, H, lens_height=0.15, tilt_x=0.0, tilt_y=tilt)
    assert where.x - BEACON.x == pytest.approx((H - 0.15) * math.tan(tilt), rel=0.05)
    landed_disks = landed(NOMINAL, (BEACON.x, BEACON.y), H, lens_height=0.15, tilt_x=0.0, tilt_y=tilt)
    # the triangle itself is stretched by under a millimetre at a degree (the robots fit the nominal one)
    assert np.abs(where.apply(GEOMETRY.points_in_beacon()) - landed_disks).max() < 1.5e-3
    assert beacon_as_projected(GEOMETRY, BEACON, H, lens_height=0.15, tilt_x=0.0, tilt_y=0.0) == BEACON


def test_with_the_mount_calibrated_the_robots_pose_in_g_is_right_again() -> None:
    tilt = math.radians(0.5)
    got = fix(ProjectorOptics(tilt_y=tilt, height_m=0.15), TRUTH)
    served = beacon_as_projected(GEOMETRY, BEACON, H, lens_height=0.15, tilt_x=0.0, tilt_y=tilt).compose(got)
    truth = BEACON.compose(TRUTH)
    assert math.hypot(served.x - truth.x, served.y - truth.y) < 0.001  # 22 mm off when not calibrated
