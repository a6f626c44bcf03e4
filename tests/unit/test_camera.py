"""swarm.core.camera: camera_info files and the upward camera's pixel <-> ceiling model (conventions.md)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from swarm.core.camera import (
    CameraInfo,
    Mount,
    UpwardCamera,
    default_camera_file,
    dump_camera_info,
    load_camera,
    load_camera_info,
)
from swarm.core.errors import CameraFileError, ConfigError

H = 2.70
FX_REF = 2000.0 * 640 / 2592


def test_default_camera_file_loads() -> None:
    info = load_camera_info(default_camera_file())
    assert (info.width, info.height) == (640, 480)
    assert info.K[0, 0] == pytest.approx(FX_REF)
    assert info.K[1, 1] == pytest.approx(2000.0 * 480 / 1944)
    assert (info.K[0, 2], info.K[1, 2]) == (319.5, 239.5)
    assert info.h_cam == pytest.approx(0.07)
    assert not info.has_distortion
    assert info.mount == Mount()
    assert load_camera(None) == info
    assert load_camera("") == info


def test_reference_camera() -> None:
    ref = CameraInfo.reference()
    assert (ref.width, ref.height) == (640, 480)
    assert ref.K[0, 0] == pytest.approx(2000.0 * 640 / 2592)
    assert ref.K[1, 1] == pytest.approx(2000.0 * 480 / 1944)
    assert ref.K[0, 2] == pytest.approx(319.5)
    assert ref.K[1, 2] == pytest.approx(239.5)
    assert ref.h_cam == pytest.approx(0.07)
    np.testing.assert_allclose(ref.K, load_camera_info(default_camera_file()).K, rtol=1e-12)
    full = CameraInfo.reference(2592, 1944)
    assert full.K[0, 0] == pytest.approx(2000.0)
    assert full.K[0, 2] == pytest.approx(1295.5)


def test_dump_load_round_trip(tmp_path: Path) -> None:
    info = CameraInfo(
        width=800,
        height=600,
        camera_matrix=(610.5, 0.0, 401.25, 0.0, 612.0, 298.75, 0.0, 0.0, 1.0),
        distortion=(-0.2, 0.05, 0.001, -0.001, 0.003),
        name="robot_cam_r1",
        h_cam=0.085,
        mount=Mount(yaw=0.3, pitch=-0.01, roll=0.02, dx=0.01, dy=-0.004),
    )
    path = tmp_path / "cam.yaml"
    path.write_text(dump_camera_info(info))
    assert load_camera_info(path) == info
    doc = yaml.safe_load(path.read_text())
    assert doc["projection_matrix"]["data"][3] == 0.0  # monocular: K with a zero fourth column
    assert doc["mount_yaw"] == 0.3
    assert doc["h_cam"] == 0.085


def test_round_trip_without_h_cam_and_mount(tmp_path: Path) -> None:
    info = CameraInfo(width=320, height=240, camera_matrix=(250.0, 0.0, 160.0, 0.0, 250.0, 120.0, 0.0, 0.0, 1.0))
    path = tmp_path / "cam.yaml"
    path.write_text(dump_camera_info(info))
    doc = yaml.safe_load(path.read_text())
    assert "h_cam" not in doc
    assert not any(k.startswith("mount_") for k in doc)
    assert load_camera_info(path) == info


def reference_doc() -> dict[str, Any]:
    doc = yaml.safe_load(default_camera_file().read_text())
    assert isinstance(doc, dict)
    return doc


def write(tmp_path: Path, text: str) -> Path:
    path = tmp_path / "camera.yaml"
    path.write_text(text)
    return path


def expect_camera_error(path: Path, match: str) -> CameraFileError:
    with pytest.raises(CameraFileError, match=match) as info:
        load_camera_info(path)
    assert str(path) in str(info.value)
    assert isinstance(info.value, ConfigError)  # one hierarchy: entry points catch ConfigError too
    return info.value


def test_missing_file(tmp_path: Path) -> None:
    expect_camera_error(tmp_path / "nope.yaml", "cannot read")


def test_not_yaml(tmp_path: Path) -> None:
    expect_camera_error(write(tmp_path, "image_width: [640\ncamera_matrix: {"), "not valid YAML")


def test_yaml_list(tmp_path: Path) -> None:
    expect_camera_error(write(tmp_path, "- 1\n- 2\n"), "must be a YAML map")


def test_missing_camera_matrix(tmp_path: Path) -> None:
    doc = reference_doc()
    del doc["camera_matrix"]
    expect_camera_error(write(tmp_path, yaml.safe_dump(doc)), "camera_matrix")


def test_wrong_data_length(tmp_path: Path) -> None:
    doc = reference_doc()
    doc["camera_matrix"]["data"] = doc["camera_matrix"]["data"][:8]
    expect_camera_error(write(tmp_path, yaml.safe_dump(doc)), "9 numbers, has 8")


def test_nan_in_data(tmp_path: Path) -> None:
    doc = reference_doc()
    doc["camera_matrix"]["data"][2] = float("nan")
    text = yaml.safe_dump(doc)
    assert ".nan" in text
    expect_camera_error(write(tmp_path, text), r"camera_matrix\.data\[2\]: expected a finite number, got nan")


def test_rows_and_cols_must_agree_with_the_data(tmp_path: Path) -> None:
    doc = reference_doc()
    doc["distortion_coefficients"]["cols"] = 4
    expect_camera_error(write(tmp_path, yaml.safe_dump(doc)), r"rows x cols is 1 x 4 but data has 5 numbers")


def test_a_misspelt_matrix_key_is_named(tmp_path: Path) -> None:
    doc = reference_doc()
    doc["camera_matrix"]["dat"] = doc["camera_matrix"].pop("data")
    expect_camera_error(write(tmp_path, yaml.safe_dump(doc)), r"camera_matrix\.dat: unknown field")


def test_unknown_top_level_keys_are_allowed(tmp_path: Path) -> None:
    """conventions.md: extra top-level keys (a calibration tool's own) are allowed and ignored."""
    doc = reference_doc()
    doc["calibration_date"] = "2026-12-21"
    assert load_camera_info(write(tmp_path, yaml.safe_dump(doc))) == load_camera_info(default_camera_file())


def test_negative_fx(tmp_path: Path) -> None:
    doc = reference_doc()
    doc["camera_matrix"]["data"][0] = -493.8
    expect_camera_error(write(tmp_path, yaml.safe_dump(doc)), "positive fx")


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("image_width", 0, "image_width"),
        ("image_height", "480", "image_height"),
        ("distortion_model", "fisheye", "not supported"),
        ("mount_roll", "a lot", "mount_roll"),
        ("mount_yaw", float("inf"), "mount_yaw"),
        ("h_cam", -0.1, "h_cam"),
    ],
)
def test_other_invalid_values(tmp_path: Path, key: str, value: Any, match: str) -> None:
    doc = reference_doc()
    doc[key] = value
    expect_camera_error(write(tmp_path, yaml.safe_dump(doc)), match)


def test_four_distortion_coefficients_get_k3_zero(tmp_path: Path) -> None:
    doc = reference_doc()
    doc["distortion_coefficients"] = {"rows": 1, "cols": 4, "data": [-0.1, 0.01, 0.0, 0.0]}
    info = load_camera_info(write(tmp_path, yaml.safe_dump(doc)))
    assert info.distortion == (-0.1, 0.01, 0.0, 0.0, 0.0)


def distorted_mounted_camera() -> UpwardCamera:
    info = replace(
        CameraInfo.reference(),
        distortion=(-0.2, 0.05, 0.001, -0.001, 0.0),
        mount=Mount(yaw=0.3, roll=0.02, pitch=-0.01, dx=0.01),
    )
    return UpwardCamera(info)


def pixel_grid(width: int = 640, height: int = 480, nu: int = 17, nv: int = 13) -> np.ndarray:
    us, vs = np.meshgrid(np.linspace(0.0, width - 1.0, nu), np.linspace(0.0, height - 1.0, nv))
    return np.column_stack((us.ravel(), vs.ravel()))


def test_pixels_to_ceiling_and_back_are_inverses() -> None:
    cam = distorted_mounted_camera()
    uv = pixel_grid()  # the whole image, corners included
    ceiling = cam.pixels_to_ceiling(uv, H)
    assert np.all(np.isfinite(ceiling))
    back = cam.ceiling_to_pixels(ceiling, H)
    err = np.hypot(*(back - uv).T)
    worst = int(np.argmax(err))
    assert err[worst] < 1e-3, f"round trip off by {err[worst]:.4f} px at pixel {uv[worst]}"


def test_ceiling_to_pixels_and_back_are_inverses() -> None:
    cam = distorted_mounted_camera()
    rng = np.random.default_rng(5)
    xy = rng.uniform([-1.2, -0.9], [1.2, 0.9], (200, 2))  # well inside the view
    back = cam.pixels_to_ceiling(cam.ceiling_to_pixels(xy, H), H)
    # 1e-3 px on the ceiling is about 5e-6 m at this height
    np.testing.assert_allclose(back, xy, atol=5e-6)


def test_default_mount_image_centre_sees_straight_up() -> None:
    cam = UpwardCamera(CameraInfo.reference())
    np.testing.assert_allclose(cam.pixels_to_ceiling([[319.5, 239.5]], H), [[0.0, 0.0]], atol=1e-12)
    np.testing.assert_allclose(cam.ceiling_to_pixels([[0.0, 0.0]], H), [[319.5, 239.5]], atol=1e-9)


def test_image_axes_point_to_robot_front_and_left() -> None:
    cam = UpwardCamera(CameraInfo.reference())
    z = H - 0.07
    (u, v), = cam.ceiling_to_pixels([[0.5, 0.0]], H)  # in front of the robot
    assert u == pytest.approx(FX_REF * 0.5 / z + 319.5)
    assert v == pytest.approx(239.5)
    (u, v), = cam.ceiling_to_pixels([[0.0, 0.5]], H)  # to its left
    assert u == pytest.approx(319.5)
    assert v == pytest.approx(FX_REF * 0.5 / z + 239.5)


def test_positive_roll_tilts_optical_axis_towards_minus_y() -> None:
    roll = 0.05
    cam = UpwardCamera(replace(CameraInfo.reference(), mount=Mount(roll=roll)))
    (x, y), = cam.pixels_to_ceiling([[319.5, 239.5]], H)
    assert y < 0
    assert y == pytest.approx(-(H - 0.07) * math.tan(roll))
    assert x == pytest.approx(0.0, abs=1e-12)


def test_positive_pitch_tilts_optical_axis_towards_plus_x() -> None:
    # R_RC = Rz Ry Rx, right-hand rule: Ry(pitch) turns z towards +x
    pitch = 0.05
    cam = UpwardCamera(replace(CameraInfo.reference(), mount=Mount(pitch=pitch)))
    (x, y), = cam.pixels_to_ceiling([[319.5, 239.5]], H)
    assert x == pytest.approx((H - 0.07) * math.tan(pitch))
    assert y == pytest.approx(0.0, abs=1e-12)


def test_mount_yaw_and_offset() -> None:
    yaw = math.pi / 2
    cam = UpwardCamera(replace(CameraInfo.reference(), mount=Mount(yaw=yaw, dx=0.02, dy=-0.01)))
    z = H - 0.07
    # the image centre sees the point above the optical centre
    np.testing.assert_allclose(cam.pixels_to_ceiling([[319.5, 239.5]], H), [[0.02, -0.01]], atol=1e-12)
    # with the camera yawed +90 deg, its x axis (u) points to the robot's left (+y)
    (x, y), = cam.pixels_to_ceiling([[319.5 + FX_REF * 0.3 / z, 239.5]], H)
    assert (x, y) == pytest.approx((0.02, -0.01 + 0.3), abs=1e-9)


def test_h_cam_override_and_ceiling_below_camera() -> None:
    cam = UpwardCamera(CameraInfo.reference(), h_cam=0.2)
    assert cam.h_cam == 0.2
    (x, _), = cam.pixels_to_ceiling([[319.5 + FX_REF, 239.5]], H)  # normalized x = 1
    assert x == pytest.approx(H - 0.2)
    with pytest.raises(ValueError, match="exceed h_cam"):
        cam.pixels_to_ceiling([[0.0, 0.0]], 0.1)


def test_scaled_keeps_pixel_centres_consistent() -> None:
    full = CameraInfo.reference(2592, 1944)
    half = full.scaled(1296, 972)
    # pixel centre (u, v) at full resolution is at ((u + 0.5) / 2 - 0.5) in the binned image
    cam_full, cam_half = UpwardCamera(full), UpwardCamera(half)
    pt = np.array([[0.3, -0.2]])
    uv_full = cam_full.ceiling_to_pixels(pt, H)
    uv_half = cam_half.ceiling_to_pixels(pt, H)
    np.testing.assert_allclose(uv_half, (uv_full + 0.5) / 2 - 0.5, atol=1e-9)
