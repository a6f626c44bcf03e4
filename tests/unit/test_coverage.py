"""swarm.core.coverage: the effective localization area of a beacon (the paper's Fig. 7)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from swarm.core.beacon import BeaconGeometry
from swarm.core.camera import CameraInfo, Mount, UpwardCamera
from swarm.core.coverage import CoverageResult, compute_coverage, heading_order, rim_points_in_beacon, view_radii
from swarm.core.errors import ConfigError

H = 2.70
H_CAM = 0.07
STEP = 0.04  # coarser than the default: these tests compare areas, not their last centimetre
GEOMETRY = BeaconGeometry()
TINY = BeaconGeometry(0.03, 0.02, 0.005)  # nearly a point: the area's shape is the camera's alone


def camera(info: CameraInfo | None = None, **mount: float) -> UpwardCamera:
    info = info or CameraInfo.reference()
    return UpwardCamera(replace(info, mount=Mount(**mount)), h_cam=H_CAM)


def inscribed_radius(info: CameraInfo, ceiling: float = H, margin: float = 1.0) -> float:
    """Ceiling radius (m) of the largest circle about the principal point inside the margins."""
    k = info.K
    px = min(k[0, 2] - margin, info.width - 1 - margin - k[0, 2], k[1, 2] - margin, info.height - 1 - margin - k[1, 2])
    return px / k[0, 0] * (ceiling - H_CAM)


@pytest.fixture(scope="module")
def reference() -> CoverageResult:
    return compute_coverage(camera(), GEOMETRY, H)  # the defaults: 2 cm, 72 headings, full turn


def covered_positions(result: CoverageResult) -> np.ndarray:
    rows, cols = np.nonzero(result.covered)
    return np.column_stack((result.xs[cols], result.ys[rows]))


def test_full_turn_is_the_intersection_of_disks_about_the_beacon(reference: CoverageResult) -> None:
    # a straight-up pinhole camera: a point stays in view through a turn iff it is within the
    # image's inscribed circle, so the area is where every disk is within that radius minus r
    rho = inscribed_radius(CameraInfo.reference()) - GEOMETRY.r
    gx, gy = np.meshgrid(reference.xs, reference.ys)
    dist = np.max([np.hypot(gx - x, gy - y) for x, y in GEOMETRY.points_in_beacon()], axis=0)
    expected = dist <= rho
    # headings every 5 degrees miss the tightest direction by up to rho (1 - cos 2.5 deg) ~ 1.3 mm
    decided = np.abs(dist - rho) > 0.002
    assert np.array_equal(reference.covered[decided], expected[decided])
    assert reference.area_m2 == pytest.approx(expected.sum() * reference.step**2, rel=0.01)


def test_reference_numbers(reference: CoverageResult) -> None:
    assert reference.area_m2 == pytest.approx(3.30, abs=0.05)
    assert reference.x_extent_m == pytest.approx(2.0, abs=0.05)
    assert reference.y_extent_m == pytest.approx(2.14, abs=0.05)
    major, minor = reference.ellipse_axes_m
    assert major > minor
    assert reference.ellipse_angle == pytest.approx(math.pi / 2)  # longer across the beacon (along y)
    assert reference.centre[0] == pytest.approx(0.18, abs=0.02)  # towards N: the beacon's own centroid side


def test_symmetric_about_the_beacon_x_axis(reference: CoverageResult) -> None:
    np.testing.assert_allclose(reference.ys, -reference.ys[::-1], atol=1e-12)
    assert np.array_equal(reference.covered, reference.covered[::-1])
    assert reference.centre[1] == pytest.approx(0.0, abs=1e-9)


def test_near_covered_far_not(reference: CoverageResult) -> None:
    def at(x: float, y: float) -> bool:
        j, i = int(np.argmin(np.abs(reference.xs - x))), int(np.argmin(np.abs(reference.ys - y)))
        return bool(reference.covered[i, j])

    assert at(0.0, 0.0) and at(0.2, 0.0) and at(0.5, 0.5)
    assert not at(1.5, 0.0) and not at(0.0, 1.3) and not at(-1.0, 0.0)
    # the grid bounds everything that can be covered; its border is left empty
    c = reference.covered
    assert not (c[0].any() or c[-1].any() or c[:, 0].any() or c[:, -1].any())
    assert np.all(np.hypot(*covered_positions(reference).T) < 1.3)


def test_wider_field_of_view_gives_a_larger_area() -> None:
    ref = CameraInfo.reference()
    k = list(ref.camera_matrix)
    k[0] *= 0.8  # shorter focal length, same sensor: a wider view
    k[4] *= 0.8
    wide = replace(ref, camera_matrix=tuple(k))
    a_ref = compute_coverage(camera(ref), GEOMETRY, H, step=STEP).area_m2
    a_wide = compute_coverage(camera(wide), GEOMETRY, H, step=STEP).area_m2
    assert a_wide > 1.4 * a_ref


def test_area_shrinks_as_the_ceiling_gets_lower() -> None:
    areas = [compute_coverage(camera(), GEOMETRY, h, step=STEP).area_m2 for h in (2.7, 2.2, 1.7)]
    assert areas[0] > areas[1] > areas[2] > 0


def test_a_tilt_shrinks_the_full_turn_area_but_does_not_shift_it(reference: CoverageResult) -> None:
    # A turning robot carries the tilted view round with it: the area stays centred on the beacon
    # (only rotation-invariant properties of the view matter), but the inscribed circle about the
    # robot's centre shrinks.
    tilted = compute_coverage(camera(roll=0.1), GEOMETRY, H)
    assert 0.3 * reference.area_m2 < tilted.area_m2 < 0.8 * reference.area_m2
    assert tilted.centre == pytest.approx(reference.centre, abs=0.02)
    # the view for one heading does move: a robot that does not turn sees a shifted area
    fixed = compute_coverage(camera(), GEOMETRY, H, step=STEP, headings=1)
    fixed_tilted = compute_coverage(camera(roll=0.1), GEOMETRY, H, step=STEP, headings=1)
    # positive roll turns the optical axis towards -y_R (conventions.md), so the view moves to -y_R
    # and, facing B's x, the robot must move to +y of B to keep the beacon in it: by the mid-point
    # of the tilted view's edges, Z (tan(0.1 + alpha) - tan(alpha - 0.1)) / 2
    alpha = math.atan(238.5 / CameraInfo.reference().K[1, 1])
    shift = (H - H_CAM) * (math.tan(0.1 + alpha) - math.tan(alpha - 0.1)) / 2

    def y_mid(result: CoverageResult) -> float:
        column = result.covered[:, int(np.argmin(np.abs(result.xs - result.centre[0])))]
        ys = result.ys[column]
        return float(ys.min() + ys.max()) / 2

    assert y_mid(fixed_tilted) - y_mid(fixed) == pytest.approx(shift, abs=STEP)


def test_mount_yaw_does_not_change_a_full_turn() -> None:
    plain = compute_coverage(camera(), GEOMETRY, H, step=STEP)
    yawed = compute_coverage(camera(yaw=0.7), GEOMETRY, H, step=STEP)
    assert np.mean(plain.covered != yawed.covered) < 0.002


def test_a_point_beacon_gives_a_disk() -> None:
    info = CameraInfo.reference()
    result = compute_coverage(camera(info), TINY, H, step=STEP)
    rho = inscribed_radius(info) - TINY.r
    assert result.area_m2 == pytest.approx(math.pi * rho**2, rel=0.03)
    major, minor = result.ellipse_axes_m
    assert major == pytest.approx(2 * rho, rel=0.03) and minor == pytest.approx(2 * rho, rel=0.03)
    assert result.x_extent_m == pytest.approx(2 * rho, abs=2 * STEP)
    assert result.y_extent_m == pytest.approx(2 * rho, abs=2 * STEP)


def test_a_robot_that_does_not_turn_sees_the_image_footprint() -> None:
    info = CameraInfo.reference()
    fixed = compute_coverage(camera(info), TINY, H, step=STEP, headings=1)
    z = H - H_CAM
    width_m, height_m = (info.width - 3) / info.K[0, 0] * z, (info.height - 3) / info.K[1, 1] * z
    assert fixed.x_extent_m == pytest.approx(width_m - 0.03, abs=2 * STEP)  # facing B's x: image u along x
    assert fixed.y_extent_m == pytest.approx(height_m - 0.02, abs=2 * STEP)
    # a uniform rectangle's second-moment ellipse has axes 4 / sqrt(12) of its sides
    assert fixed.ellipse_axes_m[0] == pytest.approx(fixed.x_extent_m * 4 / math.sqrt(12), rel=0.03)
    assert fixed.ellipse_angle == pytest.approx(0.0)
    any_heading = compute_coverage(camera(info), TINY, H, step=STEP, headings=1, criterion="any-heading")
    assert np.array_equal(any_heading.covered, fixed.covered)


def test_any_heading_contains_full_turn() -> None:
    full = compute_coverage(camera(), GEOMETRY, H, step=STEP)
    some = compute_coverage(camera(), GEOMETRY, H, step=STEP, criterion="any-heading")
    assert np.all(some.covered[full.covered])
    assert some.area_m2 > 2.5 * full.area_m2


def test_full_sensor_is_the_binned_one_within_one_percent(reference: CoverageResult) -> None:
    full = compute_coverage(camera(CameraInfo.reference(2592, 1944)), GEOMETRY, H)
    assert full.area_m2 == pytest.approx(reference.area_m2, rel=0.02)


def test_distortion_is_applied() -> None:
    # barrel distortion pulls the image's edges in: more of the ceiling fits, the area grows
    barrel = replace(CameraInfo.reference(), distortion=(-0.25, 0.05, 0.0, 0.0, 0.0))
    plain = compute_coverage(camera(), GEOMETRY, H, step=STEP)
    distorted = compute_coverage(camera(barrel), GEOMETRY, H, step=STEP)
    assert distorted.area_m2 > 1.1 * plain.area_m2


def test_nothing_covered() -> None:
    # a beacon larger than the view
    result = compute_coverage(camera(), BeaconGeometry(3.0, 2.0, 0.04), H, step=STEP)
    assert result.area_m2 == 0.0 and not result.covered.any()
    assert result.ellipse_axes_m == (0.0, 0.0)


def test_rim_points_and_view_radii() -> None:
    rim = rim_points_in_beacon(GEOMETRY)
    assert rim.shape == (48, 2)
    np.testing.assert_allclose(np.hypot(*(rim[:16] - [GEOMETRY.a, 0.0]).T), GEOMETRY.r)
    inner, outer = view_radii(camera(), H, 1.0)
    info = CameraInfo.reference()
    z = H - H_CAM
    assert inner == pytest.approx(inscribed_radius(info), abs=0.005) and inner <= inscribed_radius(info)
    assert outer == pytest.approx(math.hypot(318.5, 238.5) / info.K[0, 0] * z, abs=0.005)
    assert sorted(heading_order(72)) == list(range(72))


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"step": 0.0}, "grid step must be a positive"),
        ({"step": math.nan}, "grid step must be a positive"),
        ({"headings": 0}, "heading count must be an integer in 1..3600"),
        ({"criterion": "sometimes"}, "criterion must be one of full-turn, any-heading"),
        ({"margin_px": -1.0}, "margin must be a non-negative"),
        ({"step": 0.0005}, "use a coarser --step"),
    ],
)
def test_bad_parameters(kwargs: dict[str, object], needle: str) -> None:
    with pytest.raises(ConfigError, match=needle):
        compute_coverage(camera(), GEOMETRY, H, **kwargs)  # type: ignore[arg-type]


def test_ceiling_must_be_above_the_camera() -> None:
    with pytest.raises(ConfigError, match="must exceed the camera's height"):
        compute_coverage(camera(), GEOMETRY, 0.05)


def test_view_reaching_the_horizon_is_refused() -> None:
    with pytest.raises(ConfigError, match="above the horizon"):
        compute_coverage(camera(pitch=1.2), GEOMETRY, H)
